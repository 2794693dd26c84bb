"""Derivative checks: a kernel's hand-written Jacobian against central differences.

Every kernel of ``docs/kernel-contract.md`` returns its exact Jacobian ``[d/dx | d/du |
d/dp | d/dt]``; a wrong entry does not stop Ipopt, it converges to a wrong point (seen:
``Solve_Succeeded`` at 3.5 times the true optimum; only the certificate noticed). So:

* :func:`check_kernel` compares one kernel's Jacobian with central differences of its
  values at user-given points and at random points, and reports the worst entries by
  name (output row, and the state, control or parameter column); it also fails a kernel
  that reads past the end of its ``data`` (compiled code has no bounds checks: such a
  kernel silently computes with whatever lies behind the array);
* :func:`check_ocp` checks every kernel of an :class:`~shooting.ocp.Ocp` (dynamics,
  Lagrange integrands, guards, jump maps, path, point and terminal kernels) with the
  Ocp's names, at the nodes of a guess and at random perturbations of them;
* ``ShootingOptions(check_derivatives=True)``, or the environment variable
  ``SHOOTING_CHECK_DERIVATIVES=1``, runs :func:`check_ocp` at the first point a
  transcription evaluates (the initial guess), once per kernel in the process, and raises
  :class:`DerivativeError` with the table when an entry is wrong.

The kernels are called as the NLP calls them (``shooting._points.evaluate_points`` on the
kernel's compiled contract address). Ipopt's own check of the NLP's first derivatives is
its option ``derivative_test="first-order"`` (``SolverOptions(options={...})``), which
reports NLP entries (variables and constraint rows by index), not kernel entries.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from shooting._points import evaluate_points
from shooting.contract import kernel_address
from shooting.result import Result

ENV_VARIABLE = "SHOOTING_CHECK_DERIVATIVES"

HINT = ("if a kernel's hand-written Jacobian is wrong, Ipopt converges to a wrong point: "
        "check them with shooting.check_ocp / shooting.check_kernel (or "
        "ShootingOptions(check_derivatives=True)), or Ipopt's derivative_test option")
"""Appended once to the reasons of every failed certificate."""


class DerivativeError(ValueError):
    """A kernel's Jacobian disagrees with central differences of its values."""


Point = tuple[float, Any, Any, Any]
"""A point ``(t, x, u, p)`` at which a kernel is checked."""


@dataclass(frozen=True)
class Entry:
    """One Jacobian entry at one point: analytic value, central difference, error."""

    output: str
    column: str
    point: int
    analytic: float
    finite_difference: float
    error: float


def check_kernel(kernel: Any, nx: int, nu: int, npar: int, n_out: int,
                 data: np.ndarray | None = None, points: Iterable[Point] = (),
                 n_random: int = 4, seed: int = 0, scale: float = 1.0,
                 names: Sequence[str] | None = None, output_names: Sequence[str] | None = None,
                 tolerance: float = 1e-5, step: float = 1e-6, name: str = "",
                 worst: int = 8) -> Result:
    """Check a contract kernel's Jacobian against central differences.

    At every point of ``points`` (``(t, x, u, p)``) and at ``n_random`` random points
    (entries uniform in ``[-scale, scale]``, t in ``[0, scale]``), each column j of
    ``[x | u | p | t]`` is differenced with the step ``step * max(1, |z_j|)``. An entry
    fails when ``|analytic - fd| > tolerance * max(1, |fd|)``; points where the kernel
    is not finite are skipped (and counted). ``names`` names the ``nx + nu + npar``
    columns (default ``x[i]``, ``u[i]``, ``p[i]``; the last is always ``t``),
    ``output_names`` the outputs.

    Returns a :class:`~shooting.result.Result`: ``success``, ``max_error``, ``worst``
    (the largest errors, :class:`Entry` s), ``points`` (checked), ``skipped``,
    ``reads_past_data`` (and ``data_size``), ``name``
    and ``table`` (the worst entries as text).
    """
    data = np.zeros(0) if data is None else np.ascontiguousarray(data, dtype=float)
    ncol = nx + nu + npar + 1
    cols = list(names) if names is not None else \
        [f"x[{i}]" for i in range(nx)] + [f"u[{i}]" for i in range(nu)] + \
        [f"p[{i}]" for i in range(npar)]
    if len(cols) != ncol - 1:
        raise ValueError(f"names: {len(cols)} given, the kernel has nx + nu + np = "
                         f"{ncol - 1} columns")
    cols.append("t")
    rows = list(output_names) if output_names is not None else \
        [f"out[{i}]" for i in range(n_out)]
    if len(rows) != n_out:
        raise ValueError(f"output_names: {len(rows)} given, the kernel has {n_out} outputs")
    Y = [_as_row(pt, nx, nu, npar) for pt in points]
    rng = np.random.default_rng(seed)
    for _ in range(n_random):
        y = rng.uniform(-scale, scale, ncol)
        y[-1] = abs(y[-1])
        Y.append(y)
    entries: list[Entry] = []
    skipped, checked, max_error = 0, 0, 0.0
    address = kernel_address(kernel)
    values: list[tuple[np.ndarray, np.ndarray]] = []     # per point, for _reads_past
    for k, y in enumerate(Y):
        out, J = _evaluate(address, y[None, :], nx, nu, npar, n_out, data, True)
        values.append((out, J))
        h = step * np.maximum(1.0, np.abs(y))
        Yp = y + np.diag(h)
        Ym = y - np.diag(h)
        fp, _ = _evaluate(address, Yp, nx, nu, npar, n_out, data, False)
        fm, _ = _evaluate(address, Ym, nx, nu, npar, n_out, data, False)
        fd = ((fp - fm) / (2.0 * h[:, None])).T                      # (n_out, ncol)
        if not (np.all(np.isfinite(out)) and np.all(np.isfinite(J)) and
                np.all(np.isfinite(fd))):
            skipped += 1
            continue
        checked += 1
        err = np.abs(J[0] - fd) / np.maximum(1.0, np.abs(fd))
        max_error = max(max_error, float(err.max(initial=0.0)))
        for r, c in zip(*np.nonzero(err > 0.1 * tolerance), strict=True):
            entries.append(Entry(rows[r], cols[c], k, float(J[0, r, c]), float(fd[r, c]),
                                 float(err[r, c])))
    entries.sort(key=lambda e: -e.error)
    top = _distinct(entries, worst)
    past = _reads_past(address, Y, values, nx, nu, npar, n_out, data)
    res = Result(success=bool(checked > 0 and max_error <= tolerance and not past),
                 name=name or getattr(kernel, "__name__", "kernel"), max_error=max_error,
                 tolerance=tolerance, worst=top, points=checked, skipped=skipped,
                 reads_past_data=past, data_size=int(data.size))
    res.table = _table(res)
    return res


def check_ocp(ocp: Any, guess: Any = None, n_random: int = 2, seed: int = 0,
              tolerance: float = 1e-5, skip: set[int] | None = None) -> list[Result]:
    """:func:`check_kernel` on every kernel of ``ocp``, with the phases' ``data`` and the
    Ocp's control and parameter names; at the first, middle and last node of each phase
    of ``guess`` (a :class:`~shooting.guess.Guess` on the Ocp's grids; None: random points
    only) and at random perturbations of them (10 % of the state scale). A kernel whose
    ``id`` is in ``skip`` is not checked (and ids of the checked ones are added to it)."""
    rng = np.random.default_rng(seed)
    results: list[Result] = []
    unames = list(ocp.control_names) if ocp.control_names else \
        [f"u[{i}]" for i in range(ocp.nu)]
    pnames = list(ocp.parameter_names) if ocp.parameter_names else \
        [f"p[{i}]" for i in range(ocp.np)]
    for i, ph in enumerate(ocp.phases):
        points = _guess_points(ocp, guess, i, rng) if guess is not None else []
        for label, kernel, n_out, nx in _phase_kernels(ocp, i):
            if skip is not None:
                if id(kernel) in skip:
                    continue
                skip.add(id(kernel))
            names = [f"x[{j}]" for j in range(nx)] + unames + pnames
            results.append(check_kernel(kernel, nx, ocp.nu, ocp.np, n_out, ph.system.data,
                                        points, n_random=n_random, seed=seed + i,
                                        names=names, tolerance=tolerance,
                                        name=f"{ph.name}.{label}"))
    return results


_checked: set[int] = set()


def wanted(options: Any) -> bool:
    """Whether the automatic check is on: ``options.check_derivatives`` or the
    environment variable :data:`ENV_VARIABLE` set to a non-empty value other than 0."""
    env = os.environ.get(ENV_VARIABLE, "")
    return bool(getattr(options, "check_derivatives", False)) or env not in ("", "0")


def check_once(ocp: Any, guess: Any) -> None:
    """The automatic check: every kernel of ``ocp`` not yet checked in this process, at
    ``guess``; raises :class:`DerivativeError` with the tables of the failed ones."""
    failed = [r for r in check_ocp(ocp, guess, skip=_checked) if not r.success]
    if failed:
        raise DerivativeError("kernels fail their check (a Jacobian that disagrees with "
                              "central differences, or a read past the end of data):\n" +
                              "\n".join(r.table for r in failed))


def _phase_kernels(ocp: Any, i: int) -> list[tuple[str, Any, int, int]]:
    """(label, kernel, n_out, nx) of every kernel evaluated on phase i."""
    ph = ocp.phases[i]
    out = [("rhs", ph.system.rhs, ph.nx, ph.nx)]
    if ph.lagrange is not None:
        out.append(("lagrange", ph.lagrange, 1, ph.nx))
    if ph.guard is not None:
        out.append((f"guard {ph.guard.name}".strip(), ph.guard.kernel, 1, ph.nx))
    if ph.jump is not None:
        nxt = ph.nx if ph.jump.nx_plus is None else ph.jump.nx_plus
        out.append(("jump", ph.jump.kernel, nxt, ph.nx))
    out += [(f"path {c.name}".strip(), c.kernel, c.n_out, ph.nx) for c in ph.path]
    out += [(f"point {c.name}".strip(), c.kernel, c.n_out, ph.nx) for c in ocp.point
            if c.phase == ph.name]
    out += [(f"terminal {c.name}".strip(), c.kernel, 1, ph.nx)
            for c in getattr(ocp, "terminal", ()) if c.phase == ph.name]
    return out


def _guess_points(ocp: Any, guess: Any, i: int, rng: np.random.Generator) -> list[Point]:
    from shooting.ocp import row_bound

    ph = ocp.phases[i]
    X, U = guess.states[i], guess.controls[i]
    T = np.asarray(guess.durations, dtype=float)
    t0 = float(T[:i].sum())
    scale = row_bound(ph.state_scale, ph.nx, "state_scale")
    pts: list[Point] = []
    for k in sorted({0, X.shape[0] // 2, X.shape[0] - 1}):
        t = t0 + T[i] * k / (X.shape[0] - 1)
        pts.append((t, X[k], U[k], guess.parameters))
        pts.append((t, X[k] + 0.1 * scale * rng.normal(size=ph.nx), U[k], guess.parameters))
    return pts


def _as_row(pt: Point, nx: int, nu: int, npar: int) -> np.ndarray:
    t, x, u, p = pt
    parts = [np.atleast_1d(np.asarray(v, dtype=float)).ravel() for v in (x, u, p)]
    for what, v, n in zip(("x", "u", "p"), parts, (nx, nu, npar), strict=True):
        if v.size != n:
            raise ValueError(f"a point's {what} has {v.size} entries, expected {n}")
    return np.concatenate(parts + [[float(t)]])


def _evaluate(address: int, Y: np.ndarray, nx: int, nu: int, npar: int, n_out: int,
              data: np.ndarray, want: bool) -> tuple[np.ndarray, np.ndarray]:
    n, ncol = Y.shape
    out = np.empty((n, n_out))
    jac = np.empty((n, n_out, ncol) if want else (n, 1, 1))
    with np.errstate(all="ignore"):
        evaluate_points(address, np.ascontiguousarray(Y[:, -1]),
                        np.ascontiguousarray(Y[:, :nx]), np.ascontiguousarray(Y[:, nx:nx + nu]),
                        np.ascontiguousarray(Y[:, nx + nu:nx + nu + npar]), data, out, jac,
                        want)
    return out, jac


def _reads_past(address: int, Y: list[np.ndarray], values: list[tuple[np.ndarray,
                                                                     np.ndarray]],
                nx: int, nu: int, npar: int, n_out: int, data: np.ndarray) -> bool:
    """Does the kernel read past the end of ``data``? Compiled code does not check
    bounds, so such a kernel returns whatever lies behind the array. It is handed
    ``data`` as the head of a longer buffer, whose tail is NaN once and a number once:
    a kernel that reads only ``data`` returns the same values and Jacobian as it did
    from ``data`` alone at the points ``Y`` (``values``: those, per point)."""
    if not Y:
        return False
    rows = np.array(Y)
    ref = (np.concatenate([o for o, _ in values]), np.concatenate([j for _, j in values]))
    for fill in (np.nan, 7.25):
        buf = np.concatenate([data, np.full(64, fill)])
        got = _evaluate(address, rows, nx, nu, npar, n_out, buf[:data.size], True)
        if not all(np.array_equal(a, b, equal_nan=True) for a, b in zip(ref, got,
                                                                         strict=True)):
            return True
    return False


def _distinct(entries: list[Entry], k: int) -> list[Entry]:
    """The k worst entries, one per (output, column) pair (its worst point)."""
    seen: set[tuple[str, str]] = set()
    top: list[Entry] = []
    for e in entries:
        if (e.output, e.column) not in seen:
            seen.add((e.output, e.column))
            top.append(e)
            if len(top) == k:
                break
    return top


def _table(res: Result) -> str:
    head = (f"{res.name}: {'ok' if res.success else 'WRONG'} (max error {res.max_error:.2e}, "
            f"tolerance {res.tolerance:.0e}, {res.points} points, {res.skipped} skipped)")
    if res.get("reads_past_data"):
        head += (f"\n  reads past the end of its data ({res.data_size} entries): its values "
                 "change with what lies behind the array")
    if not res.worst:
        return head
    lines = [head, f"  {'output':<16} {'column':<16} {'point':>5} {'analytic':>13} "
             f"{'central diff':>13} {'error':>9}"]
    lines += [f"  {e.output:<16} {e.column:<16} {e.point:>5} {e.analytic:>13.6g} "
              f"{e.finite_difference:>13.6g} {e.error:>9.2e}" for e in res.worst]
    return "\n".join(lines)


__all__ = ["ENV_VARIABLE", "HINT", "DerivativeError", "Entry", "check_kernel", "check_ocp",
           "check_once", "wanted"]

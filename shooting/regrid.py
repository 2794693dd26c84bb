"""Where the shooting grid is too coarse for a solution, and the grid that fixes it.

Continuous piecewise-linear controls cannot follow a switch between nodes: a bang-bang
control's jump becomes a ramp across one interval, and the optimum pays for the ramp (on
the order of that interval's length squared). A finer uniform grid pays everywhere for
what one interval needs; :func:`regrid` marks the intervals of a solution that need more
nodes and splits only those, into ``pieces`` equal parts (a non-uniform grid,
:attr:`shooting.ocp.OcpPhase.grid`). Three, not two: a continuous control cannot jump at
a node, so a switch that lies at the midpoint of its interval (any symmetric problem's)
would still ramp across both halves after a bisection, as wide as before:

* ``control``: the control changes across the interval by more than ``control_change``
  of its range (the span of its bounds where both are finite, else the span it takes in
  the solution);
* ``bound``: a control bound is active at one end of the interval and not at the other
  (the control leaves or reaches it inside);
* ``extremum``: the control's slope changes sign at a node of the interval, with the
  changes on both sides above a quarter of ``control_change`` (a sharp turn; the small
  changes around a smooth extremum are left alone);
* ``path``: a path constraint is within ``active_tolerance`` of a bound at some of the
  interval's samples and not at others (its activity changes inside), or is violated
  between the nodes. The samples are taken on the certificate's re-simulation where one
  is given, else they are the interval's two nodes.

:func:`solve_refined` is the loop ``solve -> certify -> regrid -> re-solve`` that
:func:`shooting.workflow.solve_ocp` runs with ``refine_intervals``: each round starts from
the last solution resampled onto the new grid (exact for the controls, since the new grid
contains the old nodes), and the certificate decides when to stop.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from shooting.certificate import CertificateOptions, certify
from shooting.condensing import transcribe
from shooting.guess import Guess, resample
from shooting.hybrid import ControlGrid, HybridSolution, control_at
from shooting.ocp import Ocp, bound_at
from shooting.result import Result
from shooting.solve import OcpResult, SolverOptions, solve
from shooting.transcription import MultipleShooting, ShootingOptions, _row_bound


@dataclass(frozen=True)
class RegridOptions:
    """What marks an interval for bisection (module docstring).

    ``control_change`` and ``bound_tolerance`` are fractions of each control's range,
    ``active_tolerance`` is in units of a path constraint's ``scale``; ``samples`` per
    interval for the path constraints; a marked interval is split into ``pieces`` equal
    parts, unless they would be shorter than ``min_interval`` (in normalized phase time)."""

    control_change: float = 0.25
    bound_tolerance: float = 1e-3
    active_tolerance: float = 1e-6
    samples: int = 8
    pieces: int = 3
    min_interval: float = 1e-6


def regrid(nlp: MultipleShooting, solution: Guess, options: RegridOptions | None = None,
           simulation: Result | None = None) -> Result:
    """The intervals of ``solution`` (a solution of ``nlp``) to bisect, and the problem
    and the warm start on the refined grid.

    Returns ``split`` (per phase the indices of the intervals split), ``reasons``
    ({criterion: number of intervals it marked}), ``n_split``, ``grids`` (per phase the
    new node times in normalized phase time), ``intervals``, ``ocp`` (the Ocp on those
    grids) and ``guess`` (``solution`` resampled onto them, without multipliers).
    ``simulation`` is the certificate's re-simulation (``certify(...).simulation``)."""
    opt = options or RegridOptions()
    ocp = nlp.ocp
    lo = _row_bound(ocp.control_lower, nlp.nu, "control_lower")
    hi = _row_bound(ocp.control_upper, nlp.nu, "control_upper")
    U_all = np.vstack(solution.controls)
    span = np.where(np.isfinite(lo) & np.isfinite(hi), hi - lo,
                    U_all.max(axis=0) - U_all.min(axis=0))
    span = np.where(span > 0.0, span, _row_bound(ocp.control_scale, nlp.nu, "control_scale"))
    reasons = {"control": 0, "bound": 0, "extremum": 0, "path": 0}
    split, grids = [], []
    for i in range(len(nlp.layouts)):
        marks = _control_marks(solution.controls[i], lo, hi, span, opt)
        marks["path"] = _path_marks(nlp, solution, i, opt, simulation)
        for name, m in marks.items():
            reasons[name] += int(m.sum())
        taus = solution.taus(i)
        wide = np.diff(taus) >= opt.pieces * opt.min_interval
        which = np.flatnonzero(np.logical_or.reduce(list(marks.values())) & wide)
        split.append(which)
        inner = np.arange(1, opt.pieces) / opt.pieces
        new = taus[which, None] + np.diff(taus)[which, None] * inner[None, :]
        grids.append(np.sort(np.concatenate([taus, new.ravel()])))
    intervals = [g.shape[0] - 1 for g in grids]
    guess = resample(solution, intervals, grids)
    return Result(split=split, reasons=reasons, n_split=int(sum(s.size for s in split)),
                  grids=grids, intervals=tuple(intervals), ocp=on_grids(ocp, guess),
                  guess=guess)


def on_grids(ocp: Ocp, guess: Guess) -> Ocp:
    """``ocp`` with every phase on the grid of ``guess`` (its interval counts and node
    times): the problem a refined solution solves."""
    phases = []
    for i, ph in enumerate(ocp.phases):
        grid = None if guess.grids is None else tuple(guess.grids[i].tolist())
        phases.append(replace(ph, intervals=guess.intervals[i], grid=grid))
    return replace(ocp, phases=phases)


def _control_marks(U: np.ndarray, lo: np.ndarray, hi: np.ndarray, span: np.ndarray,
                   opt: RegridOptions) -> dict[str, np.ndarray]:
    """The control criteria per interval (N,) of one phase's node controls U (N + 1, nu)."""
    dU = np.diff(U, axis=0) / span
    change = np.abs(dU) > opt.control_change
    tol = opt.bound_tolerance * span
    # which bound a node sits on: -1 lower, +1 upper, 0 none (a lower-to-upper ramp counts)
    side = np.where(U <= lo + tol, -1, 0) + np.where(U >= hi - tol, 1, 0)
    bound = side[1:] != side[:-1]
    turn = (dU[1:] * dU[:-1] < 0.0) & (np.minimum(np.abs(dU[1:]), np.abs(dU[:-1])) >
                                       0.25 * opt.control_change)
    extremum = np.zeros_like(change)
    extremum[1:] |= turn
    extremum[:-1] |= turn
    return {"control": change.any(axis=1), "bound": bound.any(axis=1),
            "extremum": extremum.any(axis=1)}


def _path_marks(nlp: MultipleShooting, solution: Guess, i: int, opt: RegridOptions,
                simulation: Result | None) -> np.ndarray:
    """Intervals (N,) of phase i where a path constraint's activity changes or it is
    violated, on ``samples`` points per interval of the re-simulation (else the nodes)."""
    lay = nlp.layouts[i]
    N = lay.N
    marks = np.zeros(N, dtype=bool)
    if not lay.phase.path:
        return marks
    taus = solution.taus(i)
    T = float(solution.durations[i])
    sim = None if simulation is None or len(simulation.phases) <= i else simulation.phases[i]
    frac = np.array([0.0, 1.0]) if sim is None else np.linspace(0.0, 1.0, opt.samples + 1)
    t0 = float(solution.durations[:i].sum()) if sim is None else sim.t0
    tau = taus[:-1, None] + np.diff(taus)[:, None] * frac[None, :]          # (N, S)
    t = (t0 + T * tau).ravel()
    if sim is None:
        X = np.stack([solution.states[i][:-1], solution.states[i][1:]], axis=1)
        X = X.reshape(-1, lay.nx)
    else:
        X = HybridSolution([sim])(t)
    U = control_at(ControlGrid(solution.node_times(i), solution.controls[i]), t - t0, nlp.nu)
    for c in lay.phase.path:
        out, _ = nlp._points(c.kernel, c.n_out, t, X, U, solution.parameters,
                             lay.system.data, False)
        g = out[:, c.rows]
        glo = np.array([bound_at(c.lower, s, c.m, c.name) for s in tau.ravel()])
        ghi = np.array([bound_at(c.upper, s, c.m, c.name) for s in tau.ravel()])
        margin = np.minimum(g - glo, ghi - g) / _row_bound(c.scale, c.m, c.name)
        margin = margin.reshape(N, frac.size, c.m)
        active = margin <= opt.active_tolerance
        changes = active.any(axis=1) & ~active.all(axis=1)
        violated = margin.min(axis=1) < -opt.active_tolerance
        marks |= (changes | violated).any(axis=1)
    return marks


def solve_refined(ocp: Ocp, guess: Guess, options: ShootingOptions | None = None,
                  solver: SolverOptions | None = None,
                  certificate: CertificateOptions | None = None, rounds: int = 4,
                  regrid_options: RegridOptions | None = None,
                  objective_tolerance: float = 1e-8,
                  **certify_args: Any) -> tuple[OcpResult, Result]:
    """Solve and certify ``ocp`` from ``guess``, then up to ``rounds`` times split the
    intervals :func:`regrid` marks and re-solve from the last solution on the new grid.

    Stops when the certificate passes and the objective moved by at most
    ``objective_tolerance`` (relative to 1 + |J|) since the last round, when no interval
    is marked, or when a round fails (its solve or its certificate: the last certified
    round is kept). Returns ``(result, certificate)`` of the round kept; ``result.rounds``
    lists every round ({intervals, objective, success, certified, split, reasons}),
    ``result.refinement`` says why the loop stopped; ``result.solution`` carries its grid
    (``on_grids(ocp, result.solution)`` is the problem it solves). ``rounds=0`` is the
    plain solve and certificate, and adds neither key."""
    opt = options or ShootingOptions()
    if rounds and opt.transcription != "lifted":
        raise ValueError("refining the shooting grid needs the lifted transcription (the "
                         f"condensed one assumes uniform intervals), got {opt.transcription!r}")
    history: list[dict[str, Any]] = []

    def run(problem: Ocp, start: Guess) -> tuple[MultipleShooting, OcpResult, Result]:
        nlp = transcribe(problem, opt)
        res = solve(nlp, start, solver)
        cert = certify(nlp, res.solution, certificate, **certify_args)
        history.append({"intervals": res.solution.intervals, "objective": res.objective,
                        "success": bool(res.success), "certified": bool(cert.success)})
        return nlp, res, cert

    nlp, result, cert = run(ocp, guess)
    why = "no refinement asked"
    for _ in range(rounds):
        if len(history) > 1 and cert.success and abs(
                history[-1]["objective"] - history[-2]["objective"]) <= \
                objective_tolerance * (1.0 + abs(history[-1]["objective"])):
            why = "certified, and the objective changed by less than its tolerance"
            break
        new = regrid(nlp, result.solution, regrid_options, cert.simulation)
        history[-1].update(split=new.n_split, reasons=new.reasons)
        if not new.n_split:
            why = "no interval needs splitting"
            break
        attempt = run(new.ocp, new.guess)
        if not (attempt[1].success and (attempt[2].success or not cert.success)):
            why = f"round {len(history) - 1} failed ({attempt[1].status_name}, certified: " \
                  f"{attempt[2].success}); the round before it is kept"
            break
        nlp, result, cert = attempt
    else:
        if rounds:
            why = f"{rounds} rounds done"
    if rounds:
        result["rounds"] = history
        result["refinement"] = why
    return result, cert


__all__ = ["RegridOptions", "on_grids", "regrid", "solve_refined"]

"""Integration of one shooting interval (or all intervals of a phase) with exact sensitivities.

Problem: on an interval of free duration h starting at t0, time is scaled to s in [0, 1],
t = t0 + h s, and ``dx/ds = h f(t, x, u(s), p)`` with ``u(s) = (1 - s) u0 + s u1`` (the
interval's piece of a continuous piecewise-linear control, MUSCOD style). One generic
Runge-Kutta stepper (:mod:`shooting._rk`) runs any tableau of :mod:`shooting.tableaus`, on a
fixed grid in s (``n_steps`` uniform steps, or a given ``grid``, e.g. one returned by an
adaptive run) or with embedded error control. Forward sensitivities with respect to
``z = [x0 | u0 | u1 | p | h | t0]`` are internal numerical differentiation: the variational
equations pushed through the same stages and the same accepted steps, so they are the exact
derivative of the discrete map with the step-size sequence frozen. Quadratures (``quad``
kernel, e.g. a cost integrand) are integrated on the same stages with their gradients.

Numba approach (costs: ``benchmarks/integrator.py``, ``benchmarks/compile_time.py``,
docs/performance.md):

* Passing model kernels to a jitted core as *dispatcher* arguments specializes the core
  per kernel, but its cache never hits: the argument type is keyed on the dispatcher
  object, so every new process recompiles the core (and appends another cache file).
  Factories/closures over the kernels have the same problem.
* Chosen: the core (:mod:`shooting._core`) is compiled **eagerly, once**, against a numba
  first-class function type (:data:`shooting.contract.KERNEL_TYPE`) with ``cache=True``:
  one cached binary serves every model, phase and configuration, and a model's own
  ``@njit(cache=True)`` kernels load from the model's cache. The Python layer resolves each
  kernel once to its compiled address (:func:`shooting.contract.kernel_address`) and passes
  the addresses as plain integers, which the core turns into first-class functions
  (:func:`shooting.contract.as_kernel`). Handing numba the dispatcher or a ``KERNEL_TYPE``
  argument instead costs an unboxing per kernel per call (through Python calls that
  unpickle the signature), which is what made this layer slow.
* The price is an indirect call per kernel evaluation (no inlining across the model/core
  boundary), small against a kernel's own cost.
* The stepping loop and its helpers are compiled without numba's reference counting
  (``allocation_free``; only :func:`shooting._core.integrate_core` allocates the workspace):
  the atomic incref/decref pairs around every array view and kernel call were a large
  share of a plain step.
* Everything that depends only on the configuration (schemes, grids, kernel addresses,
  column layouts) is memoized, so a call pays only validation, allocation and the result;
  :func:`integrate_phase` pays it once for all intervals of a phase, and allocates one
  workspace for all of them.
* numba's cache is keyed on each function's own file, while the core compiles in code
  from other files (``_rk.py``, ``_locate.py``, ``contract.py``): :mod:`shooting.jitcache`
  keys every cached function on the sources of its package and of the project packages
  it imports, so an edit anywhere is picked up by every caller.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from shooting._adjoint import interval_gradients_core
from shooting._core import integrate_batch_core, integrate_core
from shooting._independent import integrate_independent_core
from shooting.contract import kernel_address, null_kernel
from shooting.events import Guard
from shooting.result import Result
from shooting.tableaus import Tableau, get_tableau

STATUS_MESSAGES = {
    0: "The end of the interval was reached.",
    1: "A terminal event occurred.",
    -1: "Maximum number of steps exceeded.",
    -2: "Step size became too small (or the state became non-finite).",
    -3: "Grazing event: the guard has zero time derivative along the flow.",
}

# --------------------------------------------------------------------------------------
# Python layer: names, shapes, validation.


@dataclass(frozen=True)
class OdeSystem:
    """A phase's dynamics as the core sees it: contract kernels plus sizes and model data.

    ``rhs`` and ``quad`` are ``@njit`` kernels of the contract; ``data`` is passed through
    untouched. ``nquad`` is the number of quadrature outputs (0 when ``quad`` is None).
    ``autonomous``: neither kernel depends on t (a promise that saves the t0 direction in
    second derivatives; first derivatives are computed either way).
    """

    rhs: Any
    nx: int
    nu: int
    data: np.ndarray = field(default_factory=lambda: np.zeros(0))
    quad: Any = None
    nquad: int = 0
    name: str = ""
    autonomous: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "data", np.ascontiguousarray(self.data, dtype=float))
        if (self.quad is None) != (self.nquad == 0):
            raise ValueError("give both quad and nquad > 0, or neither")


def column_slices(nx: int, nu: int, npar: int) -> dict[str, slice]:
    """Where each input sits among the sensitivity columns ``[x0 | u0 | u1 | p | h | t0]``."""
    i = nx + 2 * nu + npar
    return {"x0": slice(0, nx), "u0": slice(nx, nx + nu), "u1": slice(nx + nu, nx + 2 * nu),
            "p": slice(nx + 2 * nu, i), "h": slice(i, i + 1), "t0": slice(i + 1, i + 2)}


def _vec(a: Any, n: int | None, name: str) -> np.ndarray:
    if type(a) is np.ndarray and a.dtype == np.float64 and a.ndim == 1 and \
            a.flags.c_contiguous:
        arr = a     # what ascontiguousarray(...).reshape(-1) gives back, without the calls
    else:
        arr = np.ascontiguousarray(a, dtype=float).reshape(-1)
    if n is not None and arr.shape[0] != n:
        raise ValueError(f"{name} has length {arr.shape[0]}, expected {n}")
    return arr


@dataclass(frozen=True)
class _Scheme:
    tab: Tableau
    adaptive: bool
    err_exp: float


# Per-call preparation that depends only on the configuration, memoized (the Python layer
# costs more than a short interval's integration): schemes, uniform grids, kernel address
# arrays, column layouts. Keys hold ids; values keep the keyed objects alive and are checked
# against them, so an id is never served for a different object.
_SCHEMES: dict[tuple, tuple[Any, _Scheme]] = {}
_GRIDS: dict[int, np.ndarray] = {}
_KERNELS: dict[tuple, tuple[tuple, np.ndarray]] = {}
_LAYOUTS: dict[tuple, tuple] = {}


def _remember(cache: dict, key: Any, value: Any) -> None:
    """Memoize, but never let a cache grow without bound (e.g. Tableau objects built per
    call): past 256 entries it starts over."""
    if len(cache) >= 256:
        cache.clear()
    cache[key] = value


def resolve_scheme(method: str | Tableau, n_steps: int | None, grid: Any) -> _Scheme:
    fixed = n_steps is not None or grid is not None
    key = (method.lower() if isinstance(method, str) else id(method), fixed)
    hit = _SCHEMES.get(key)
    if hit is not None and (hit[0] is method or isinstance(method, str)):
        return hit[1]
    tab = get_tableau(method)
    adaptive = tab.adaptive
    if not fixed and not adaptive:
        raise ValueError(f"{tab.name} has no error estimate: give n_steps or grid")
    err_exp = -1.0 / (tab.error_order + 1) if adaptive else -1.0
    sch = _Scheme(tab, not fixed, err_exp)
    _remember(_SCHEMES, key, (method, sch))
    return sch


def _grid(n_steps: int | None, grid: Any) -> np.ndarray:
    if grid is not None:
        g = _vec(grid, None, "grid")
        if g.shape[0] < 2 or g[0] != 0.0 or g[-1] != 1.0 or bool((g[1:] <= g[:-1]).any()):
            raise ValueError("grid must increase strictly from 0 to 1")
        return g
    if n_steps is not None:
        if n_steps < 1:
            raise ValueError("n_steps must be at least 1")
        n = int(n_steps)
        g = _GRIDS.get(n)
        if g is None:
            # Only ever read by the core, never handed out.
            g = np.linspace(0.0, 1.0, n + 1)
            if len(_GRIDS) < 256:
                _GRIDS[n] = g
        return g
    return _NO_GRID


_NO_GRID = np.zeros(1)


def _guard_args(event: Guard | None, max_events: int) -> tuple[Any, int, bool, int]:
    if event is None:
        return null_kernel, 0, True, 0
    return event.kernel, int(event.direction), bool(event.terminal), (
        1 if event.terminal else max_events)


def _kernels(system: OdeSystem, guard: Any) -> np.ndarray:
    """The core's kernel argument: addresses of [rhs, quad, guard] (memoized)."""
    objs = (system.rhs, system.quad or null_kernel, guard)
    key = (id(objs[0]), id(objs[1]), id(objs[2]))
    hit = _KERNELS.get(key)
    if hit is not None and all(a is b for a, b in zip(hit[0], objs, strict=True)):
        return hit[1]
    arr = np.array([kernel_address(k) for k in objs], dtype=np.int64)
    _remember(_KERNELS, key, (objs, arr))
    return arr


def _layout(nx: int, nu: int, npar: int) -> tuple:
    """Column slices and the (name, index) of every derivative block, per problem size."""
    key = (nx, nu, npar)
    hit = _LAYOUTS.get(key)
    if hit is None:
        cols = column_slices(nx, nu, npar)
        blocks = [(f"_d{k}", v) for k, v in cols.items() if k not in ("h", "t0")]
        blocks += [("_dh", cols["h"].start), ("_dt0", cols["t0"].start)]
        hit = (cols, tuple(blocks))
        _remember(_LAYOUTS, key, hit)
    return hit


def integrate_interval(system: OdeSystem, x0: Any, u0: Any, u1: Any, p: Any, h: float,
                       t0: float = 0.0, *, method: str | Tableau = "dopri5",
                       n_steps: int | None = None, grid: Any = None, rtol: float = 1e-8,
                       atol: float = 1e-10, first_step: float = 0.0, max_steps: int = 10000,
                       sensitivities: bool = True, event: Guard | None = None,
                       max_events: int = 16, step_sensitivities: bool = False) -> Result:
    """Integrate one shooting interval; returns the end state, quadratures and derivatives.

    Fixed steps: ``n_steps`` uniform steps in s, or ``grid`` (s values 0 ... 1, e.g. the
    ``s_steps`` of an earlier adaptive run, to differentiate with its step sizes frozen).
    Otherwise the scheme's embedded error estimate controls the step (``rtol``, ``atol``).
    With a terminal ``event`` the interval ends where it fires, and all derivatives are
    total derivatives along the event surface (including ``t_dz``, the event time's).

    Result fields: ``x``, ``q``, ``t``, ``s`` (end), ``jac`` (nx, nz) and ``jac_q`` (nq, nz)
    over the columns of :func:`column_slices`, the blocks ``x_dx0, x_du0, x_du1, x_dp, x_dh,
    x_dt0`` (and ``q_d...``), the accepted steps ``s_steps, t_steps, x_steps`` (and
    ``jac_steps`` if ``step_sensitivities``), ``t_events, x_events``, counters.
    """
    nx, nu = system.nx, system.nu
    x0_ = _vec(x0, nx, "x0")
    u0_ = _vec(u0, nu, "u0")
    u1_ = _vec(u1, nu, "u1")
    p_ = _vec(p, None, "p")
    if not h >= 0.0:
        raise ValueError("duration h must be non-negative")
    sch = resolve_scheme(method, n_steps, grid)
    g = _grid(n_steps, grid)
    adaptive = sch.adaptive
    cap = int(max_steps) if adaptive else g.shape[0] - 1
    npar = p_.shape[0]
    nz = nx + 2 * nu + npar + 2
    nq = system.nquad
    if event is None:
        gk, direction, terminal, me = null_kernel, 0, True, 0
    else:
        gk, direction, terminal, me = _guard_args(event, max_events)
    x = np.zeros(nx)
    q = np.zeros(nq)
    jac = np.zeros((nx, nz))
    jac_q = np.zeros((nq, nz))
    # Step storage is sized for the worst case and sliced to n_steps afterwards, so it
    # is left uninitialized (zeroing max_steps rows cost more than a short interval).
    s_steps = np.empty(cap + 1)
    x_steps = np.empty((cap + 1, nx))
    jac_steps = np.empty((cap + 1 if step_sensitivities else 0, nx, nz))
    ev = np.zeros((me, 2 + nx))
    dte = np.zeros(nz)
    stats = np.zeros(6, dtype=np.int64)
    tab = sch.tab
    t0 = float(t0)
    h = float(h)
    integrate_core(_kernels(system, gk), tab.A, tab.B, tab.C, tab.E, tab.P, adaptive, g,
                   float(rtol), float(atol), float(first_step), cap, sch.err_exp, direction,
                   terminal, t0, h, x0_, u0_, u1_, p_, system.data, bool(sensitivities), x, q,
                   jac, jac_q, s_steps, x_steps, jac_steps, ev, dte, stats)
    status, n, nfev, njev, nrej, nev = stats.tolist()
    cols, blocks = _layout(nx, nu, npar)
    s_steps = s_steps[:n + 1]
    s_end = float(s_steps[-1])
    res = Result(status=status, message=STATUS_MESSAGES[status], success=status >= 0, x=x, q=q,
                 s=s_end, t=t0 + h * s_end, jac=jac, jac_q=jac_q)
    for name, c in blocks:
        res["x" + name] = jac[:, c]
    for name, c in blocks:
        res["q" + name] = jac_q[:, c]
    res["s_steps"] = s_steps
    res["t_steps"] = t0 + h * s_steps
    res["x_steps"] = x_steps[:n + 1]
    res["jac_steps"] = jac_steps[:n + 1] if step_sensitivities else None
    if nev:
        res["t_events"] = ev[:nev, 1].copy()
        res["x_events"] = ev[:nev, 2:].copy()
    else:
        res["t_events"] = np.empty(0)
        res["x_events"] = np.empty((0, nx))
    res["t_dz"] = dte if (terminal and event is not None and status == 1) else None
    res["columns"] = dict(cols)
    res["n_steps"] = n
    res["nfev"] = nfev
    res["njev"] = njev
    res["n_rejected"] = nrej
    return res


def integrate_phase(system: OdeSystem, X0: Any, U: Any, p: Any, H: Any, T0: Any, *,
                    method: str | Tableau = "dopri5", n_steps: int | Any | None = None,
                    grids: list | None = None, rtol: float = 1e-8, atol: float = 1e-10,
                    first_step: float = 0.0, max_steps: int = 2000,
                    sensitivities: bool = True, event: Guard | None = None,
                    step_sensitivities: bool = False, chained: bool = False) -> Result:
    """All N shooting intervals of one phase in one jitted call (for the OCP transcription).

    ``chained``: each interval after the first starts where the one before it ended (only
    ``X0[0]`` is read), the phase simulated from its start through its control nodes:
    the condensed transcription's node states and their interval derivatives in one call
    (``jac`` stays each interval's own, w.r.t. its start state).

    ``X0`` (N, nx) interval start states, ``U`` (N + 1, nu) control node values, ``H`` (N,)
    durations, ``T0`` (N,) start times; ``n_steps`` fixed steps per interval, one count for
    all or one per interval (N,). Returns stacked ``x`` (N, nx), ``q`` (N, nq),
    ``jac`` (N, nx, nz), ``jac_q`` (N, nq, nz), end times ``t`` (N,) (with a terminal
    ``event``: ``t_dz`` (N, nz) where it fired, NaN elsewhere), per-interval step data
    (``n_steps`` (N,);
    ``s_steps[i, :n_steps[i] + 1]``, ``x_steps[i, :n_steps[i] + 1]``, ``jac_steps`` likewise;
    beyond that ``s_steps`` is NaN and the other arrays undefined) and ``status`` per
    interval.
    """
    nx, nu = system.nx, system.nu
    X0_ = np.ascontiguousarray(X0, dtype=float)
    U_ = np.ascontiguousarray(U, dtype=float)
    N = X0_.shape[0]
    if X0_.shape != (N, nx) or U_.shape != (N + 1, nu):
        raise ValueError(f"expected X0 ({N}, {nx}) and U ({N + 1}, {nu}), got "
                         f"{X0_.shape} and {U_.shape}")
    p_ = _vec(p, None, "p")

    def core(*args: Any) -> None:
        integrate_batch_core(*args[:19], U_, p_, *args[19:], bool(chained))

    return _batch(core, system, X0_, nu, p_.shape[0], H, T0, method, n_steps, grids, rtol, atol,
                  first_step, max_steps, sensitivities, event, step_sensitivities)


def integrate_intervals(system: OdeSystem, X0: Any, U0: Any, U1: Any, P: Any, H: Any, T0: Any,
                        *, method: str | Tableau = "dopri5", n_steps: int | Any | None = None,
                        grids: list | None = None, rtol: float = 1e-8, atol: float = 1e-10,
                        first_step: float = 0.0, max_steps: int = 2000,
                        sensitivities: bool = True, event: Guard | None = None,
                        step_sensitivities: bool = False) -> Result:
    """M independent intervals in one jitted call: interval i from ``X0[i]`` with the
    control going from ``U0[i]`` to ``U1[i]`` and parameters ``P[i]`` (M, np); results as
    :func:`integrate_phase`. For directional perturbations of many intervals at once."""
    nu = system.nu
    X0_ = np.ascontiguousarray(X0, dtype=float)
    U0_, U1_, P_ = _independent_inputs(system, X0_, "X0", (system.nx,), U0, U1, P)

    def core(*args: Any) -> None:
        integrate_independent_core(*args[:19], U0_, U1_, P_, *args[19:])

    return _batch(core, system, X0_, nu, P_.shape[1], H, T0, method, n_steps, grids, rtol,
                  atol, first_step, max_steps, sensitivities, event, step_sensitivities)


def interval_gradients(system: OdeSystem, x_steps: np.ndarray, U0: Any, U1: Any, P: Any,
                       H: Any, T0: Any, lam_x: Any, *, method: str | Tableau,
                       n_steps: int | Any, w_q: Any = None,
                       inj: np.ndarray | None = None) -> np.ndarray:
    """Exact gradients (M, nz) w.r.t. z = [x0 | u0 | u1 | p | h | t0] of
    ``lam_x[i] . x_end + w_q . q + sum_k inj[i, k] . x_k`` for M independent fixed-step
    intervals, by the discrete adjoint of the integrator (:mod:`shooting._adjoint`).

    ``x_steps`` (M, >= n + 1, nx) are the intervals' states after each step, as
    :func:`integrate_intervals` returns them for the same arguments; ``inj`` has the same
    shape (default none). Only fixed step counts (``n_steps``), not adaptive schemes.
    """
    nx, nu = system.nx, system.nu
    X = np.ascontiguousarray(x_steps, dtype=float)
    M = X.shape[0]
    U0_, U1_, P_ = _independent_inputs(system, X, "x_steps", (-1, nx), U0, U1, P)
    sch = resolve_scheme(method, n_steps, None)
    if sch.adaptive:
        raise ValueError("interval_gradients needs fixed step counts (n_steps), not an "
                         "adaptive scheme")
    flat, ptr, cap = phase_grids(sch, n_steps, None, M, 0)
    if X.shape[1] < cap + 1:
        raise ValueError(f"x_steps holds {X.shape[1]} states per interval, the grid {cap + 1}")
    nq = system.nquad
    wq = np.zeros(nq) if w_q is None else np.ascontiguousarray(w_q, dtype=float).reshape(nq)
    lam = np.array(np.broadcast_to(np.asarray(lam_x, dtype=float), (M, nx)))
    inj_ = np.zeros((M, X.shape[1], nx)) if inj is None else \
        np.ascontiguousarray(inj, dtype=float)
    if inj_.shape != X.shape:
        raise ValueError(f"inj must have the shape of x_steps {X.shape}, got {inj_.shape}")
    G = np.empty((M, nx + 2 * nu + P_.shape[1] + 2))
    interval_gradients_core(_kernels(system, null_kernel), sch.tab.A, sch.tab.B, sch.tab.C,
                            flat, ptr, _vec(T0, M, "T0"), _vec(H, M, "H"), X, U0_, U1_, P_,
                            system.data, lam, wq, inj_, G)
    return G


def _independent_inputs(system: OdeSystem, X: np.ndarray, name: str, tail: tuple[int, ...],
                        U0: Any, U1: Any, P: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """U0, U1 (M, nu) and P (M, np) as contiguous arrays for M = len(X), X of shape
    (M, *tail) (-1 in tail: any length), or a ValueError naming every shape."""
    M, nu = X.shape[0], system.nu
    U0_ = np.ascontiguousarray(U0, dtype=float)
    U1_ = np.ascontiguousarray(U1, dtype=float)
    P_ = np.ascontiguousarray(P, dtype=float)
    shape_ok = X.ndim == 1 + len(tail) and all(t in (-1, n) for t, n in zip(tail, X.shape[1:],
                                                                          strict=True))
    if not shape_ok or U0_.shape != (M, nu) or U1_.shape != (M, nu) or P_.ndim != 2 or \
            P_.shape[0] != M:
        want = ", ".join("n" if t == -1 else str(t) for t in tail)
        raise ValueError(f"expected {name} ({M}, {want}), U0/U1 ({M}, {nu}), P ({M}, np), "
                         f"got {X.shape}, {U0_.shape}, {U1_.shape}, {P_.shape}")
    return U0_, U1_, P_


def _batch(core: Any, system: OdeSystem, X0_: np.ndarray, nu: int, npar: int, H: Any, T0: Any,
           method: str | Tableau, n_steps: Any, grids: list | None, rtol: float,
           atol: float, first_step: float, max_steps: int, sensitivities: bool,
           event: Guard | None, step_sensitivities: bool) -> Result:
    """The Python layer shared by :func:`integrate_phase` and :func:`integrate_intervals`:
    schemes, grids, output buffers, the result; ``core`` gets the core's arguments with
    the controls and parameters left out (the caller puts its own in)."""
    nx = system.nx
    N = X0_.shape[0]
    H_ = _vec(H, N, "H")
    T0_ = _vec(T0, N, "T0")
    sch = resolve_scheme(method, n_steps, grids)
    flat, ptr, cap = phase_grids(sch, n_steps, grids, N, max_steps)
    nz = nx + 2 * nu + npar + 2
    nq = system.nquad
    gk, direction, terminal, me = _guard_args(event, 16)
    X = np.zeros((N, nx))
    Q = np.zeros((N, nq))
    S = np.zeros((N, nx, nz))
    SQ = np.zeros((N, nq, nz))
    s_steps = np.full((N, cap + 1), np.nan)   # NaN marks the padding; it is cheap here
    x_steps = np.empty((N, cap + 1, nx))
    S_steps = np.empty((N, cap + 1 if step_sensitivities else 0, nx, nz))
    ev = np.zeros((N, me, 2 + nx))
    dte = np.zeros((N, nz))
    stats = np.zeros((N, 6), dtype=np.int64)
    tab = sch.tab
    core(_kernels(system, gk), tab.A, tab.B, tab.C, tab.E, tab.P, sch.adaptive,
         flat, ptr, float(rtol), float(atol), float(first_step), cap, sch.err_exp, direction,
         terminal, T0_, H_, X0_, system.data, bool(sensitivities), X, Q, S, SQ, s_steps,
         x_steps, S_steps, ev, dte, stats)
    status = stats[:, 0].copy()
    codes = status.tolist()
    lo, hi = min(codes, default=0), max(codes, default=0)
    worst = lo if lo < 0 else hi
    n = stats[:, 1]
    s_end = s_steps[np.arange(N), n]
    # t_dz: dte where the event fired, NaN elsewhere (np.where only when one did).
    t_dz = np.where((status == 1)[:, None], dte, np.nan) if hi >= 1 else \
        np.full((N, nz), np.nan)
    return Result(
        status=status, message=STATUS_MESSAGES[worst], success=lo >= 0,
        x=X, q=Q, jac=S, jac_q=SQ, columns=dict(_layout(nx, nu, npar)[0]),
        t=T0_ + H_ * s_end, s=s_end, t_dz=t_dz,
        n_steps=stats[:, 1].copy(), s_steps=s_steps, t_steps=T0_[:, None] + H_[:, None] * s_steps,
        x_steps=x_steps, jac_steps=S_steps if step_sensitivities else None,
        nfev=stats[:, 2].copy(), njev=stats[:, 3].copy(),
    )


_PHASE_GRIDS: dict[tuple, tuple[np.ndarray, np.ndarray, int]] = {}


def phase_grids(sch: _Scheme, n_steps: Any, grids: list | None, N: int,
                 max_steps: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Concatenated grids, their offsets and the step capacity (uniform ones memoized)."""
    per_interval = n_steps is not None and not isinstance(n_steps, int | np.integer)
    if grids is None and not per_interval:
        key = (n_steps, N, sch.adaptive, int(max_steps) if sch.adaptive else 0)
        hit = _PHASE_GRIDS.get(key)
        if hit is not None:
            return hit
    if grids is not None:
        gl = [_grid(None, g) for g in grids]
    elif per_interval:
        counts = np.asarray(n_steps).reshape(-1)
        if counts.shape[0] != N:
            raise ValueError(f"n_steps: one count per interval ({N}), got {counts.shape[0]}")
        gl = [_grid(int(n), None) for n in counts]
    else:
        gl = [_grid(n_steps, None)] * N
    if len(gl) != N:
        raise ValueError("one grid per interval")
    ptr = np.zeros(N + 1, dtype=np.int64)
    ptr[1:] = np.cumsum([g.shape[0] for g in gl])
    flat = np.ascontiguousarray(np.concatenate(gl))
    cap = int(max_steps) if sch.adaptive else max(g.shape[0] for g in gl) - 1
    if grids is None and not per_interval and len(_PHASE_GRIDS) < 256:
        # Only ever read by the core, never handed out.
        _PHASE_GRIDS[key] = (flat, ptr, cap)
    return flat, ptr, cap

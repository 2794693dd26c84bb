"""Hybrid simulation: phases with their own dynamics, ended by guards, linked by jump maps.

A :class:`Phase` is an :class:`~shooting.integrate.OdeSystem` plus the guard that ends it and
the jump map applied on leaving it. :func:`simulate` runs a phase sequence (optionally
cycled), each phase on its own continuous piecewise-linear control grid
(:class:`ControlGrid`, node times relative to the phase start, as in the transcription):

* ``switching="guard"``: a phase ends where its guard fires (terminal); if the grid runs out
  first, the last control value is held up to ``max_phase_duration``.
* ``switching="time"``: a phase ends at the end of its grid; the guard is not watched, the
  jump is applied all the same (re-simulation of a given phase sequence).

Sensitivities of the whole run with respect to the initial state and the parameters are the
chain rule through every interval, event (implicit event time, :mod:`shooting.events`) and
jump map, i.e. the exact derivative of the discrete hybrid map (for fixed-step schemes; an
adaptive run is differentiated with its step sequence frozen at the accepted steps).
The continuous-time saltation matrix of each event is reported alongside.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from shooting.events import Guard, Jump, jump_chain, saltation_matrix
from shooting.integrate import OdeSystem, integrate_interval
from shooting.result import Result
from shooting.tableaus import Tableau


@dataclass(frozen=True)
class ControlGrid:
    """Continuous piecewise-linear control: ``values[k]`` at ``times[k]`` after phase start."""

    times: np.ndarray
    values: np.ndarray

    def __post_init__(self) -> None:
        t = np.ascontiguousarray(self.times, dtype=float)
        v = np.ascontiguousarray(self.values, dtype=float)
        if v.ndim != 2 or t.ndim != 1 or v.shape[0] != t.shape[0] or t.shape[0] < 2:
            raise ValueError("ControlGrid needs times (N+1,) and values (N+1, nu), N >= 1")
        if t[0] != 0.0 or np.any(np.diff(t) <= 0.0):
            raise ValueError("ControlGrid times must start at 0 and increase")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "values", v)

    @classmethod
    def constant(cls, value: Any, duration: float) -> ControlGrid:
        v = np.atleast_1d(np.asarray(value, dtype=float))
        return cls(np.array([0.0, float(duration)]), np.vstack([v, v]))


@dataclass(frozen=True)
class Phase:
    """Dynamics of one phase, the guard that ends it and the jump map applied when it ends."""

    system: OdeSystem
    guard: Guard | None = None
    jump: Jump | None = None
    name: str = ""
    entry_data: Callable[[float, np.ndarray], np.ndarray] | None = None
    """Optional: the phase's ``data`` from its entry time and state (e.g. a stance contact
    constant fixed at touchdown). Data is never differentiated, as in the kernel contract."""


@dataclass
class _Track:
    """Current state/time and their derivatives w.r.t. Z = [x0 (run start) | p]."""

    t: float
    x: np.ndarray
    dt: np.ndarray
    dx: np.ndarray
    phase_t0: float = 0.0
    phase_dt0: np.ndarray = field(default_factory=lambda: np.zeros(0))


@dataclass
class _Run:
    """What a hybrid run accumulates: the steps of every phase (time, state, phase index),
    the per-phase results and the events (time, state before and after, phase, saltation
    matrix)."""

    ts: list[np.ndarray] = field(default_factory=list)
    xs: list[np.ndarray] = field(default_factory=list)
    idx: list[np.ndarray] = field(default_factory=list)
    phases: list[Result] = field(default_factory=list)
    ev_t: list[float] = field(default_factory=list)
    ev_minus: list[np.ndarray] = field(default_factory=list)
    ev_plus: list[np.ndarray] = field(default_factory=list)
    ev_phase: list[int] = field(default_factory=list)
    salt: list[np.ndarray] = field(default_factory=list)

    def add_phase(self, res: Result) -> None:
        self.ts.append(res.t_steps)
        self.xs.append(res.x_steps)
        self.idx.append(np.full(res.t_steps.shape[0], len(self.phases)))
        self.phases.append(res)

    def add_event(self, phase: int, t: float, x_minus: np.ndarray, x_plus: np.ndarray,
                  saltation: np.ndarray) -> None:
        self.ev_t.append(t)
        self.ev_minus.append(x_minus)
        self.ev_plus.append(x_plus)
        self.ev_phase.append(phase)
        self.salt.append(saltation)


@dataclass(frozen=True)
class _Stepping:
    """How each interval is integrated (:func:`simulate`'s keywords)."""

    method: str | Tableau
    n_steps: int | None
    max_step: float | None
    rtol: float
    atol: float
    sensitivities: bool
    t_final: float | None
    max_phase_duration: float


@dataclass
class _PhaseRun:
    """One phase integrated: its result, whether its guard fired (with the control and its
    derivative at the event), whether ``t_final`` ended it, or the failure that did."""

    result: Result
    fired: bool = False
    ended: bool = False
    failure: tuple[int, str] | None = None
    u_e: np.ndarray | None = None
    du_e: np.ndarray | None = None


def simulate(phases: Sequence[Phase], x0: Any, p: Any, *, t0: float = 0.0,
             controls: Sequence[ControlGrid | None] | None = None,
             switching: str = "guard", t_final: float | None = None, cycle: bool = False,
             max_phase_duration: float = 10.0, max_phases: int = 1000,
             method: str | Tableau = "dopri5", n_steps: int | None = None,
             max_step: float | None = None, rtol: float = 1e-10, atol: float = 1e-12,
             sensitivities: bool = True) -> Result:
    """Simulate a hybrid run; returns trajectory, events, per-phase data and sensitivities.

    ``controls[i]`` is the grid of phase i (None: zero control, the phase then runs until its
    guard, or until ``t_final``). ``t_final`` stops the run at that absolute time; ``cycle``
    repeats the phase sequence (a bouncing ball is one cycled phase). ``n_steps`` gives a
    fixed-step scheme that many steps per control interval, more where an interval is longer
    than ``n_steps * max_step`` (the held-control tail of a phase, a run to ``t_final``).

    Result: ``status`` (0 finished, 1 t_final reached, <0 failure), ``message``, ``success``,
    ``t``/``x``/``phase`` at every accepted step (an event time appears twice: before and
    after the jump), ``sol`` (dense output, :class:`HybridSolution`), ``t_events``,
    ``x_minus``, ``x_plus``, ``saltation`` (one per event), ``phases`` (list of per-phase
    Results: t0, t1, x0, x1, q, t/x/f at the steps), final ``t1``, ``x1`` and ``x1_dx0``,
    ``x1_dp``, ``t1_dx0``, ``t1_dp``.
    """
    if switching not in ("guard", "time"):
        raise ValueError("switching must be 'guard' or 'time'")
    if not phases:
        raise ValueError("at least one phase")
    p_ = np.ascontiguousarray(p, dtype=float).reshape(-1)
    x0_ = np.ascontiguousarray(x0, dtype=float).reshape(-1)
    npar = p_.shape[0]
    nx0 = x0_.shape[0]
    ctrl = list(controls) if controls is not None else [None] * len(phases)
    if len(ctrl) != len(phases):
        raise ValueError("one control grid (or None) per phase")
    dp_dZ = np.hstack([np.zeros((npar, nx0)), np.eye(npar)])
    tr = _Track(float(t0), x0_.copy(), np.zeros(nx0 + npar), np.hstack([np.eye(nx0),
                                                                       np.zeros((nx0, npar))]))
    how = _Stepping(method, n_steps, max_step, rtol, atol, sensitivities, t_final,
                    max_phase_duration)
    run = _Run()
    status, message = 0, "The phase sequence was completed."
    count = 0
    stop = False
    while not stop:
        for ip, ph in enumerate(phases):
            if count >= max_phases:
                status, message, stop = -1, "max_phases reached.", True
                break
            count += 1
            sys_ = ph.system
            if ph.entry_data is not None:
                sys_ = replace(sys_, data=ph.entry_data(tr.t, tr.x.copy()))
            if tr.x.shape[0] != sys_.nx:
                raise ValueError(f"phase {ip} expects nx={sys_.nx}, state has {tr.x.shape[0]}")
            watch = ph.guard if (switching == "guard" and ph.guard is not None) else None
            out = _run_phase(ph, ip, sys_, ctrl[ip], watch, tr, p_, dp_dZ, how)
            run.add_phase(out.result)       # a failed phase is kept, for diagnosis
            if out.failure is not None:
                (status, message), stop = out.failure, True
                break
            if out.ended:
                status, message, stop = 1, "t_final was reached.", True
                break
            if watch is not None and not out.fired:
                status, message, stop = -2, f"phase {ip}: its guard did not fire.", True
                break
            nxt = phases[(ip + 1) % len(phases)] if (cycle or ip + 1 < len(phases)) else None
            if ph.jump is not None:
                _jump(ph, ip, sys_, nxt, ctrl[ip], out, tr, p_, dp_dZ, sensitivities, run)
            elif out.fired:
                # no jump, but the dynamics switch: Sigma = I + (f+ - f-) g_x / (g_x f-)
                run.add_event(ip, tr.t, tr.x.copy(), tr.x.copy(),
                              _saltation(ph, sys_, nxt, tr.t, tr.x, tr.x, out.u_e, p_))
        if not cycle:
            break
    same = len({x.shape[1] for x in run.xs}) == 1
    return Result(
        status=status, message=message, success=status >= 0,
        t=np.concatenate(run.ts), x=np.concatenate(run.xs) if same else run.xs,
        phase=np.concatenate(run.idx), t_events=np.array(run.ev_t), x_minus=run.ev_minus,
        x_plus=run.ev_plus, event_phase=run.ev_phase, saltation=run.salt, phases=run.phases,
        t1=tr.t, x1=tr.x, sol=HybridSolution(run.phases),
        x1_dx0=tr.dx[:, :nx0] if sensitivities else None,
        x1_dp=tr.dx[:, nx0:] if sensitivities else None,
        t1_dx0=tr.dt[:nx0] if sensitivities else None,
        t1_dp=tr.dt[nx0:] if sensitivities else None,
    )


def _run_phase(ph: Phase, ip: int, sys_: OdeSystem, grid: ControlGrid | None,
               watch: Guard | None, tr: _Track, p_: np.ndarray, dp_dZ: np.ndarray,
               how: _Stepping) -> _PhaseRun:
    """Integrate phase ``ip`` interval by interval from ``tr`` (advanced in place, with its
    derivatives) until its guard fires, its grid ends, ``t_final`` or a failure."""
    nZ = tr.dt.shape[0]
    tr.phase_t0, tr.phase_dt0 = tr.t, tr.dt.copy()
    x_start = tr.x.copy()
    q = np.zeros(sys_.nquad)
    # Each phase's trajectory starts with its own entry point, so the state just after a
    # jump appears next to the one just before it, at the same time.
    steps_t: list[np.ndarray] = [np.array([tr.t])]
    steps_x: list[np.ndarray] = [x_start[None, :]]
    fired = ended = False
    failure: tuple[int, str] | None = None
    u_e = du_e = None
    for t_a, h, u_a, u_b, end in _intervals(grid, sys_.nu, tr, watch, how.t_final,
                                            how.max_phase_duration):
        n = how.n_steps
        if n is not None and how.max_step is not None:
            n = max(n, int(np.ceil(h / how.max_step - 1e-9)))
        r = integrate_interval(
            sys_, tr.x, u_a, u_b, p_, h, t_a, method=how.method, n_steps=n,
            rtol=how.rtol, atol=how.atol, sensitivities=how.sensitivities, event=watch)
        if not r.success:
            failure = (r.status, f"phase {ip}: {r.message}")
            break
        q += r.q
        steps_t.append(r.t_steps[1:])
        steps_x.append(r.x_steps[1:])
        if how.sensitivities:
            # z of the interval: x0 <- state, p <- p, t0 <- start time; h is fixed
            # between two nodes, else its end is t_final or phase start + max.
            dt0 = tr.dt
            dh = {"node": np.zeros(nZ), "final": -tr.dt,
                  "phase": tr.phase_dt0 - tr.dt}[end]
            dz = [tr.dx, dp_dZ, dh, dt0]
            tr.dx = _chain(r, dz)
            tr.dt = _chain_t(r, dz) if r.status == 1 else dt0 + dh
        tr.x = r.x.copy()
        tr.t = r.t
        if r.status == 1:
            fired = True
            u_e = u_a + (u_b - u_a) * r.s
            du_e = np.outer(u_b - u_a, (tr.dt - dt0 - r.s * dh) / h) \
                if how.sensitivities else None
            break
        if end == "final":
            tr.t = float(how.t_final)   # t_a + (t_final - t_a) may round below it
            ended = True
            break
    t_steps = np.concatenate(steps_t)
    x_steps = np.concatenate(steps_x)
    f_steps = _rates(sys_, grid, tr.phase_t0, t_steps, x_steps, p_)
    result = Result(name=ph.name or f"phase{ip}", index=ip, t0=tr.phase_t0, t1=tr.t,
                    x0=x_start, x1=tr.x.copy(), q=q, t_steps=t_steps, x_steps=x_steps,
                    f_steps=f_steps, event=fired)
    return _PhaseRun(result, fired, ended, failure, u_e, du_e)


def _jump(ph: Phase, ip: int, sys_: OdeSystem, nxt: Phase | None, grid: ControlGrid | None,
          out: _PhaseRun, tr: _Track, p_: np.ndarray, dp_dZ: np.ndarray,
          sensitivities: bool, run: _Run) -> None:
    """Apply phase ``ip``'s jump map to ``tr`` (with its derivatives) and record the event:
    at the guard's event, or at the end of the phase's grid (``switching="time"``, or a
    phase without a guard), where the control is its last value."""
    nZ = tr.dt.shape[0]
    u_e, du_e = out.u_e, out.du_e
    if not out.fired:
        u_e = grid.values[-1] if grid is not None else np.zeros(sys_.nu)
        du_e = np.zeros((sys_.nu, nZ))
    x_minus = tr.x.copy()
    x_plus, dx_plus = jump_chain(
        ph.jump.kernel, tr.t, x_minus, np.ascontiguousarray(u_e), p_, sys_.data, tr.dx,
        du_e if sensitivities else np.zeros((sys_.nu, nZ)), dp_dZ, tr.dt, ph.jump.nx_plus)
    saltation = _saltation(ph, sys_, nxt, tr.t, x_minus, x_plus, u_e, p_)
    tr.x = x_plus
    if sensitivities:
        tr.dx = dx_plus
    run.add_event(ip, tr.t, x_minus, x_plus.copy(), saltation)


def control_at(grid: ControlGrid | None, tau: float | np.ndarray, nu: int) -> np.ndarray:
    """Control ``tau`` after the phase start: the grid's piecewise-linear value, held after
    its last node (as the simulator does); zero without a grid. ``tau`` may be an array
    of times: then one row per time."""
    tau = np.asarray(tau, dtype=float)
    if grid is None:
        return np.zeros((*tau.shape, nu))
    return np.stack([np.interp(tau, grid.times, grid.values[:, j]) for j in range(nu)],
                    axis=-1)


def _rates(sys_: OdeSystem, grid: ControlGrid | None, t_start: float, t: np.ndarray,
           x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """xdot at the stored steps, for the Hermite dense output (verification, not hot)."""
    f = np.empty_like(x)
    jac = np.empty((1, 1))
    for k in range(t.shape[0]):
        u = control_at(grid, t[k] - t_start, sys_.nu)
        sys_.rhs(float(t[k]), np.ascontiguousarray(x[k]), u, p, sys_.data, f[k], jac, False)
    return f


class HybridSolution:
    """Dense output of a hybrid run: cubic Hermite between the integrator's steps on the
    (x, xdot) the run stored, phase by phase; right-continuous at events (the state just
    after a jump is returned at its time). Third-order accurate between steps."""

    def __init__(self, phases: list[Result]) -> None:
        self.phases = phases
        self.t0 = np.array([ph.t0 for ph in phases])

    def __call__(self, t: Any) -> np.ndarray:
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.array([self._one(v) for v in tt])
        return out[0] if np.ndim(t) == 0 else out

    def _one(self, t: float) -> np.ndarray:
        i = max(int(np.searchsorted(self.t0, t, side="right")) - 1, 0)
        ph = self.phases[i]
        ts, xs, fs = ph.t_steps, ph.x_steps, ph.f_steps
        if ts.shape[0] == 1 or t <= ts[0]:
            return xs[0].copy()
        if t >= ts[-1]:
            return xs[-1].copy()
        k = min(int(np.searchsorted(ts, t, side="right")) - 1, ts.shape[0] - 2)
        dt = ts[k + 1] - ts[k]
        if dt <= 0.0:
            return xs[k + 1].copy()
        th = (t - ts[k]) / dt
        h00 = 2 * th**3 - 3 * th**2 + 1
        h10 = th**3 - 2 * th**2 + th
        h01 = -2 * th**3 + 3 * th**2
        h11 = th**3 - th**2
        return h00 * xs[k] + h10 * dt * fs[k] + h01 * xs[k + 1] + h11 * dt * fs[k + 1]


def _intervals(grid: ControlGrid | None, nu: int, tr: _Track, watch: Guard | None,
               t_final: float | None, max_duration: float):
    """Yield (t0, h, u0, u1, end) for the phase's intervals, lazily (tr moves); ``end`` says
    what fixes the interval's end: "node" (grid node), "final" (t_final), "phase" (max)."""
    if grid is not None:
        for k in range(grid.times.shape[0] - 1):
            t_a = tr.phase_t0 + grid.times[k]
            t_b = tr.phase_t0 + grid.times[k + 1]
            if t_final is not None and t_b >= t_final:
                # u1 is taken as fixed data here: its drift with the phase start is not
                # differentiated (only matters when t_final cuts a control interval).
                u_end = _interp(grid, k, t_final - tr.phase_t0)
                yield tr.t, t_final - tr.t, grid.values[k], u_end, "final"
                return
            # h from the grid, not t_b - t_a: the latter rounds with the phase start, and
            # the step count derived from it must not flicker under perturbations.
            yield t_a, grid.times[k + 1] - grid.times[k], grid.values[k], grid.values[k + 1], \
                "node"
        if watch is None:
            return
        u_hold = grid.values[-1]
    else:
        u_hold = np.zeros(nu)
    t_end = tr.phase_t0 + max_duration
    if t_final is not None and t_final <= t_end:
        yield tr.t, t_final - tr.t, u_hold, u_hold, "final"
    else:
        yield tr.t, t_end - tr.t, u_hold, u_hold, "phase"


def _interp(grid: ControlGrid, k: int, tau: float) -> np.ndarray:
    a, b = grid.times[k], grid.times[k + 1]
    w = (tau - a) / (b - a)
    return (1.0 - w) * grid.values[k] + w * grid.values[k + 1]


def _chain(r: Result, dz: list[np.ndarray]) -> np.ndarray:
    """d(end state)/dZ from the interval's blocks and d(x0, p, h, t0)/dZ."""
    dx, dp, dh, dt0 = dz
    return r.x_dx0 @ dx + r.x_dp @ dp + np.outer(r.x_dh, dh) + np.outer(r.x_dt0, dt0)


def _chain_t(r: Result, dz: list[np.ndarray]) -> np.ndarray:
    dx, dp, dh, dt0 = dz
    c = r.columns
    return r.t_dz[c["x0"]] @ dx + r.t_dz[c["p"]] @ dp + r.t_dz[c["h"].start] * dh \
        + r.t_dz[c["t0"].start] * dt0


def _saltation(ph: Phase, sys_: OdeSystem, nxt: Phase | None, t: float, x_minus: np.ndarray,
               x_plus: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray | None:
    """Closed-form saltation matrix of the event (reported; the run's sensitivities are the
    exact discrete chain rule, which converges to it)."""
    if ph.guard is None or nxt is None:
        return None
    nx, nu, npar = sys_.nx, sys_.nu, p.shape[0]
    u = np.ascontiguousarray(u, dtype=float)

    def call(kernel: Any, x: np.ndarray, data: np.ndarray, m: int) -> tuple:
        out = np.zeros(m)
        jac = np.zeros((m, x.shape[0] + nu + npar + 1))
        kernel(float(t), np.ascontiguousarray(x), u, p, data, out, jac, True)
        return out, jac

    f_minus, _ = call(sys_.rhs, x_minus, sys_.data, nx)
    _, gj = call(ph.guard.kernel, x_minus, sys_.data, 1)
    nx_plus = x_plus.shape[0]
    data_plus = nxt.system.data if nxt.entry_data is None else nxt.entry_data(t, x_plus.copy())
    f_plus, _ = call(nxt.system.rhs, x_plus, data_plus, nx_plus)
    D = Dt = None
    if ph.jump is not None:
        _, dj = call(ph.jump.kernel, x_minus, sys_.data, nx_plus)
        D, Dt = dj[:, :nx], dj[:, -1]
    return saltation_matrix(f_minus, f_plus, gj[0, :nx], D, float(gj[0, -1]), Dt)

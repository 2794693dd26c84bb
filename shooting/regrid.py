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
  the solution). Where it jumps from near one end of that range to near the other (a
  switch), the interval is cut just around the point where it crosses the middle, at its
  fraction -+ ``switch_width`` / 2, so that the ramp is a tenth of the interval after one
  round instead of a third (otherwise: ``pieces`` equal parts);
* ``bound``: a control bound is active at one end of the interval and not at the other
  (the control leaves or reaches it inside);
* ``extremum``: the control's slope changes sign at a node of the interval, with the
  changes on both sides above a quarter of ``control_change`` (a sharp turn; the small
  changes around a smooth extremum are left alone);
* ``path``: a path constraint is within ``active_tolerance`` of a bound at some of the
  interval's samples and not at others (its activity changes inside), or is violated
  between the nodes. The samples are taken on the certificate's re-simulation where one
  is given, else they are the interval's two nodes.

The intervals these criteria mark are split only where they are at least
``width_fraction`` as long (in time) as the longest one marked: a feature resolved far
finer than another waits until the other has caught up.

* ``curvature``: where the control is smooth, the error of its linear pieces is
  ``h^2 |u''| / 8``; the intervals where that estimate (second differences of the node
  values) is at least ``curvature`` times its largest (maximum marking) and above
  ``curvature_floor`` (of the control's range), so that a problem whose controls never
  switch or touch a bound is refined too.

:func:`coarsen` does the opposite where a grid made for one solution carries another (a
continuation's next speed): it merges neighbouring intervals where the control is
straight across their common node and no criterion marks them, never coarser than a
given spacing. :func:`refined_steps` keeps the integrator's step size on the new grid.
:mod:`shooting.refinement` runs the rounds and estimates the objective's distance to
its continuous-time value.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from shooting.guess import Guess, resample
from shooting.hybrid import ControlGrid, HybridSolution, control_at
from shooting.ocp import Ocp, bound_at, row_bound
from shooting.result import Result
from shooting.transcription import MultipleShooting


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
    curvature: float = 0.5
    curvature_floor: float = 1e-6
    width_fraction: float = 0.1
    switch_width: float = 0.1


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
    lo = row_bound(ocp.control_lower, nlp.nu, "control_lower")
    hi = row_bound(ocp.control_upper, nlp.nu, "control_upper")
    U_all = np.vstack(solution.controls)
    span = np.where(np.isfinite(lo) & np.isfinite(hi), hi - lo,
                    U_all.max(axis=0) - U_all.min(axis=0))
    span = np.where(span > 0.0, span, row_bound(ocp.control_scale, nlp.nu, "control_scale"))
    bounded = np.isfinite(lo) & np.isfinite(hi)
    level = 0.5 * (U_all.max(axis=0) + U_all.min(axis=0))
    level[bounded] = 0.5 * (lo[bounded] + hi[bounded])
    reasons = {"control": 0, "bound": 0, "extremum": 0, "path": 0, "curvature": 0}
    split, grids = [], []
    curv: list[np.ndarray] = [np.zeros(0)] * len(nlp.layouts)
    all_marks = []
    others = []
    for i in range(len(nlp.layouts)):
        marks = _control_marks(solution.controls[i], lo, hi, span, opt)
        marks["path"] = _path_marks(nlp, solution, i, opt, simulation)
        all_marks.append(marks)
        others.append(np.logical_or.reduce(list(marks.values())))
        # the smooth error where no discrete criterion marks an interval already (a
        # switch's second differences are huge and would hide every smooth one)
        curv[i] = _curvature(solution.node_times(i), solution.controls[i] / span, others[i])
    top = max((float(c.max()) for c in curv if c.size), default=0.0)
    # a feature already resolved far finer than the coarsest one marked waits for it (a
    # switch's ramp trisected again and again costs nodes, not accuracy)
    widths = [np.diff(solution.node_times(i)) for i in range(len(nlp.layouts))]
    widest = max((float(w[o].max()) for w, o in zip(widths, others, strict=True)
                  if np.any(o)), default=0.0)
    for i, marks in enumerate(all_marks):
        other = others[i]
        narrow = widths[i] < opt.width_fraction * widest
        for name in list(marks):
            marks[name] = marks[name] & ~narrow
        marks["curvature"] = (curv[i] >= opt.curvature * top) & \
            (curv[i] > opt.curvature_floor) & ~other if opt.curvature > 0.0 else \
            np.zeros_like(other)
        for name, m in marks.items():
            reasons[name] += int(m.sum())
        taus = solution.taus(i)
        wide = np.diff(taus) >= opt.pieces * opt.min_interval
        which = np.flatnonzero(np.logical_or.reduce(list(marks.values())) & wide)
        split.append(which)
        # a switch (a control crossing its mid-level) gets a ramp of switch_width of the
        # interval around the crossing, not a third of it
        cross = _crossings(solution.controls[i], level, span) if opt.switch_width else \
            np.full(taus.shape[0] - 1, np.nan)
        switch = np.where(marks["control"], cross, np.nan)
        grids.append(split_grid(taus, which, opt.pieces, switch, opt.switch_width))
    intervals = [g.shape[0] - 1 for g in grids]
    guess = resample(solution, intervals, grids)
    return Result(split=split, reasons=reasons, n_split=int(sum(s.size for s in split)),
                  grids=grids, intervals=tuple(intervals), ocp=on_grids(ocp, guess),
                  guess=guess)


def split_grid(taus: np.ndarray, which: np.ndarray, pieces: int,
               switch: np.ndarray | None = None, width: float = 0.1) -> np.ndarray:
    """The node times ``taus`` with the intervals ``which`` cut into ``pieces`` equal
    parts, or, where ``switch`` (N,) gives the fraction of the interval at which a control
    switches, cut at that fraction -+ ``width`` / 2 (clipped to the interval's inner
    tenths): the switch's ramp ``width`` of the interval long."""
    h = np.diff(taus)
    new = []
    inner = np.arange(1, pieces) / pieces
    for k in np.asarray(which, dtype=np.int64).tolist():
        f = np.nan if switch is None else float(switch[k])
        if np.isfinite(f):
            c = min(max(f, 0.1 + 0.5 * width), 0.9 - 0.5 * width)
            parts = np.array([c - 0.5 * width, c + 0.5 * width])
        else:
            parts = inner
        new.append(taus[k] + h[k] * parts)
    return np.sort(np.concatenate([taus, *new])) if new else taus.copy()


def refined_steps(old_taus: np.ndarray, steps: np.ndarray | None,
                  new_taus: np.ndarray) -> np.ndarray | None:
    """Fixed step counts (N',) on the grid ``new_taus`` that keep the step size of the
    old grid's interval each new interval lies in (at least one step), so that a re-solve
    starts as accurately integrated as the solution it refines."""
    if steps is None:
        return None
    k = np.clip(np.searchsorted(old_taus, new_taus[:-1], side="right") - 1, 0,
                steps.shape[0] - 1)
    frac = np.diff(new_taus) / np.diff(old_taus)[k]
    return np.maximum(1, np.ceil(steps[k] * frac - 1e-9)).astype(np.int64)


def _curvature(t: np.ndarray, U: np.ndarray, marked: np.ndarray) -> np.ndarray:
    """Per interval (N,) the error ``h^2 |u''| / 8`` of a linear piece of a smooth control
    (node times t, values U (N + 1, nu) in units of their range), with u'' the larger
    second difference at its end nodes, all controls; 0 for the ``marked`` intervals and
    at the nodes next to them (their kink is a switch's, which the marks resolve)."""
    N = t.shape[0] - 1
    if N < 2:
        return np.zeros(N)
    h = np.diff(t)
    slope = np.diff(U, axis=0) / h[:, None]
    second = np.abs(np.diff(slope, axis=0)).max(axis=1) / (0.5 * (h[1:] + h[:-1]))
    second[marked[1:] | marked[:-1]] = 0.0          # interior node k + 1 sits between k, k+1
    node = np.zeros(N + 1)
    node[1:-1] = second
    node[0], node[-1] = second[0], second[-1]
    out = h**2 * np.maximum(node[:-1], node[1:]) / 8.0
    out[marked] = 0.0
    return out


def coarsen(nlp: MultipleShooting, solution: Guess, finest: Sequence[float],
            options: RegridOptions | None = None, simulation: Result | None = None
            ) -> list[np.ndarray]:
    """Per phase the node times of ``solution``'s grid with the nodes removed where a grid
    made for another solution is finer than this one needs (module docstring): an
    interior node goes if the control is straight across it (the change of slope there
    under ``control_change / 4`` of the control's range per interval), no criterion of
    :func:`regrid` marks either interval at it, and the merged interval is at most
    ``finest[i]`` long (normalized time of phase i; e.g. the uniform starting grid's
    spacing). Every other node stays, so a coarsened grid keeps its resolved switches."""
    opt = options or RegridOptions()
    marked = regrid(nlp, solution, replace(opt, curvature=0.0), simulation)
    lo = row_bound(nlp.ocp.control_lower, nlp.nu, "control_lower")
    hi = row_bound(nlp.ocp.control_upper, nlp.nu, "control_upper")
    U_all = np.vstack(solution.controls)
    span = np.where(np.isfinite(lo) & np.isfinite(hi), hi - lo,
                    U_all.max(axis=0) - U_all.min(axis=0))
    span = np.where(span > 0.0, span, row_bound(nlp.ocp.control_scale, nlp.nu,
                                                 "control_scale"))
    out = []
    for i, taus in enumerate(solution.taus(j) for j in range(len(solution.states))):
        U = solution.controls[i] / span
        keep = np.ones(taus.shape[0], dtype=bool)
        busy = np.zeros(taus.shape[0] - 1, dtype=bool)
        busy[marked.split[i]] = True
        k = 1
        while k < taus.shape[0] - 1:
            a = k - 1
            while not keep[a]:
                a -= 1
            straight = np.all(np.abs(_interp(taus, U, a, k + 1, k) - U[k]) <=
                              0.25 * opt.control_change)
            if (straight and not busy[k - 1] and not busy[k]
                    and taus[k + 1] - taus[a] <= finest[i] + 1e-12):
                keep[k] = False
            k += 1
        out.append(taus[keep])
    return out


def _interp(taus: np.ndarray, U: np.ndarray, a: int, b: int, k: int) -> np.ndarray:
    """The straight line from node a to node b at node k."""
    f = (taus[k] - taus[a]) / (taus[b] - taus[a])
    return (1.0 - f) * U[a] + f * U[b]


def on_grids(ocp: Ocp, grids: Guess | Sequence[np.ndarray | None]) -> Ocp:
    """``ocp`` with every phase on the grid of a guess (its interval counts and node
    times: the problem a refined solution solves), or on ``grids`` (per phase the node
    times in normalized phase time; None: the phase as it is)."""
    if isinstance(grids, Guess):
        taus = [grids.taus(i) for i in range(len(grids.states))]
        grids = None if grids.grids is None else taus
        if grids is None:
            return replace(ocp, phases=[replace(ph, intervals=t.shape[0] - 1, grid=None)
                                        for ph, t in zip(ocp.phases, taus, strict=True)])
    phases = []
    for ph, g in zip(ocp.phases, grids, strict=True):
        if g is None:
            phases.append(ph)
            continue
        g = np.asarray(g, dtype=float)
        uniform = np.allclose(g, np.linspace(0.0, 1.0, g.shape[0]), rtol=0.0, atol=1e-12)
        phases.append(replace(ph, intervals=g.shape[0] - 1,
                              grid=None if uniform else tuple(g.tolist())))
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


def _crossings(U: np.ndarray, level: np.ndarray, span: np.ndarray) -> np.ndarray:
    """Per interval (N,) where the control that changes most across it (relative to its
    span) crosses its mid-level, as a fraction of the interval, where it jumps from near
    one end of its range to near the other (a switch: both end values within a tenth of
    the range of its extremes); NaN elsewhere (a steep but smooth control is no switch)."""
    dU = np.diff(U, axis=0) / span
    j = np.argmax(np.abs(dU), axis=1)
    k = np.arange(U.shape[0] - 1)
    a, b = U[k, j] - level[j], U[k + 1, j] - level[j]
    far = 0.4 * span[j]
    with np.errstate(divide="ignore", invalid="ignore"):
        f = a / (a - b)
    switch = (a * b < 0.0) & (np.abs(a) >= far) & (np.abs(b) >= far) & np.isfinite(f)
    return np.where(switch, f, np.nan)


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
        margin = np.minimum(g - glo, ghi - g) / row_bound(c.scale, c.m, c.name)
        margin = margin.reshape(N, frac.size, c.m)
        active = margin <= opt.active_tolerance
        changes = active.any(axis=1) & ~active.all(axis=1)
        violated = margin.min(axis=1) < -opt.active_tolerance
        marks |= (changes | violated).any(axis=1)
    return marks


__all__ = ["RegridOptions", "coarsen", "on_grids", "refined_steps", "regrid", "split_grid"]

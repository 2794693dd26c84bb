"""A solution of one shooting NLP as a primal-dual start of the same Ocp on other grids.

A refined grid (:mod:`shooting.regrid`) poses the same continuous problem with more
degrees of freedom, so its optimum lies next to the coarse one, and a re-solve should
take tens of iterations, not a cold start's hundreds. That needs both halves of the
solution carried over, each by what it approximates:

* **Primal.** The controls are piecewise linear on the old grid: evaluated at the new
  node times they are the same functions wherever the new grid keeps the old nodes. The
  node states are not interpolated (a stiff leg rings within one interval; a straight
  line between its nodes is far off the motion) but integrated from the old interval's
  start node to each new node with the old control, so the start is the old trajectory
  itself: its matching conditions hold, its cost is the old cost, and only the
  constraints at the new nodes and samples are new.
* **Multipliers of the matching conditions** approximate the costate at the end of
  their interval, a function of time: interpolated in normalized phase time.
* **Multipliers of path constraints and state bounds** at nodes or integrator steps
  approximate the constraint's multiplier *density* times the point's quadrature
  weight: the density is interpolated and multiplied by the new weights, which keeps an
  active arc's total force where the points get denser (copied by index, a bisected
  grid would double it). The first and last node of a phase carry point conditions
  (start, switching, periodicity), so their bound multipliers are copied as they are.
* **Everything else** (linkage, switching, point conditions, periodicity; parameter and
  duration bounds) keeps its multiplier, found by row name or position.

:func:`onto_grid` does all of it for two :class:`~shooting.transcription.MultipleShooting`
NLPs of Ocps that differ only in their grids (interval counts, node times, step counts
or constraint samples).
"""

from __future__ import annotations

import numpy as np

from shooting.guess import Guess, Multipliers
from shooting.integrate import integrate_intervals
from shooting.transcription import MultipleShooting


def node_weights(taus: np.ndarray) -> np.ndarray:
    """The trapezoidal quadrature weight of every node of a grid (N + 1,), in normalized
    phase time: half the spacing on either side."""
    d = np.diff(taus)
    w = np.zeros(taus.shape[0])
    w[:-1] += 0.5 * d
    w[1:] += 0.5 * d
    return w


def control_values(taus: np.ndarray, controls: np.ndarray, at: np.ndarray) -> np.ndarray:
    """A phase's piecewise-linear control (node values ``controls`` at ``taus``) at the
    normalized times ``at`` (M, nu)."""
    return np.stack([np.interp(at, taus, controls[:, j]) for j in range(controls.shape[1])],
                    axis=1)


def _states(old: MultipleShooting, sol: Guess, i: int, new_taus: np.ndarray) -> np.ndarray:
    """Phase i's state at ``new_taus``, integrated from the old node before each with the
    old control (the old nodes themselves where the new grid keeps them)."""
    lay = old.layouts[i]
    taus = sol.taus(i)
    S = sol.states[i]
    N = taus.shape[0] - 1
    k = np.clip(np.searchsorted(taus, new_taus, side="right") - 1, 0, N - 1)
    frac = (new_taus - taus[k]) / (taus[k + 1] - taus[k])
    out = S[k].copy()
    at_node = frac <= 1e-12
    out[np.isclose(new_taus, 1.0, rtol=0.0, atol=1e-12)] = S[-1]
    inner = np.flatnonzero(~at_node & ~np.isclose(new_taus, 1.0, rtol=0.0, atol=1e-12))
    if inner.size == 0:
        return out
    T = float(sol.durations[i])
    start = float(sol.durations[:i].sum())
    kk = k[inner]
    U0 = sol.controls[i][kk]
    U1 = control_values(taus, sol.controls[i], new_taus[inner])
    steps = 1 if lay.steps is None else lay.steps[kk]
    # the old interval's step size, at least: the motion the old NLP integrated
    n_steps = None if lay.steps is None else \
        np.maximum(1, np.ceil(steps * frac[inner] - 1e-9)).astype(np.int64)
    r = integrate_intervals(lay.system, S[kk], U0, U1,
                            np.tile(sol.parameters, (inner.size, 1)),
                            T * (new_taus[inner] - taus[kk]), start + T * taus[kk],
                            method=old.options.method, n_steps=n_steps,
                            rtol=old.options.rtol, atol=old.options.atol,
                            max_steps=old.options.max_steps, sensitivities=False)
    good = r.status >= 0
    # where an integration fails, the straight line between the nodes is the fallback
    lin = S[kk] + frac[inner, None] * (S[kk + 1] - S[kk])
    out[inner] = np.where(good[:, None], r.x, lin)
    return out


def _density(values: np.ndarray, taus: np.ndarray, weights: np.ndarray, new_taus: np.ndarray,
             new_weights: np.ndarray) -> np.ndarray:
    """Multipliers ``values`` (K, m) at ``taus`` with quadrature ``weights``, moved to
    ``new_taus`` as density times ``new_weights``."""
    if values.shape[0] == 0 or new_taus.shape[0] == 0:
        return np.zeros((new_taus.shape[0], values.shape[1]))
    if values.shape[0] == 1:
        return np.repeat(values, new_taus.shape[0], axis=0) * \
            (new_weights / max(weights[0], 1e-300))[:, None]
    order = np.argsort(taus, kind="stable")
    dens = values[order] / np.maximum(weights[order], 1e-300)[:, None]
    t = taus[order]
    return np.stack([np.interp(new_taus, t, dens[:, j]) for j in range(values.shape[1])],
                    axis=1) * new_weights[:, None]


def _sample_points(lay: object) -> tuple[np.ndarray, np.ndarray]:
    """Normalized phase times and quadrature weights of a phase's step samples."""
    sm = lay.samples
    taus = lay.sample_taus(sm.interval, sm.step / lay.steps[sm.interval])
    spacing = np.diff(lay.taus)[sm.interval] / (sm.counts[sm.interval] + 1)
    return taus, spacing


def onto_grid(old: MultipleShooting, solution: Guess, new: MultipleShooting) -> Guess:
    """``solution`` (of ``old``) as a start of ``new``, the same Ocp on other grids (module
    docstring): the old motion on the new nodes and, where ``solution`` carries them,
    its multipliers mapped onto the new rows and variables (``layout`` set, so that
    :func:`shooting.solve.solve` warm-starts from them)."""
    if len(old.layouts) != len(new.layouts) or old.nu != new.nu or old.np != new.np:
        raise ValueError("onto_grid maps between NLPs of one Ocp on other grids: the phases, "
                         "controls or parameters differ")
    states, controls = [], []
    for i, lay in enumerate(new.layouts):
        taus = solution.taus(i)
        states.append(_states(old, solution, i, lay.taus))
        controls.append(control_values(taus, solution.controls[i], lay.taus))
    grids = [lay.taus.copy() for lay in new.layouts]
    out = Guess(states, controls, solution.parameters.copy(), solution.durations.copy(),
                grids=None if all(lay.phase.grid is None for lay in new.layouts) else grids)
    mult = solution.multipliers
    if mult is None or mult.constraints.shape[0] != old.m or mult.lower.shape[0] != old.n:
        return out
    lam = np.zeros(new.m)
    done = np.zeros(new.m, dtype=bool)
    zl = np.zeros(new.n)
    zu = np.zeros(new.n)
    for lo, ln in zip(old.layouts, new.layouts, strict=True):
        nx = lo.nx
        # matching: costate at each interval's end
        old_m = mult.constraints[lo.matching.rows].reshape(lo.N, nx)
        new_rows = np.arange(ln.matching.rows.start, ln.matching.rows.stop)
        lam[new_rows] = np.stack([np.interp(ln.taus[1:], lo.taus[1:], old_m[:, j])
                                  for j in range(nx)], axis=1).ravel()
        done[new_rows] = True
        w_old, w_new = node_weights(lo.taus), node_weights(ln.taus)
        for (c, nodes_o, bn_o, bs_o), (_, nodes_n, bn_n, bs_n) in zip(
                lo.path_blocks, ln.path_blocks, strict=True):
            if bn_n is not None:
                rows = np.arange(bn_n.rows.start, bn_n.rows.stop)
                if bn_o is not None:
                    vals = mult.constraints[bn_o.rows].reshape(nodes_o.size, c.m)
                    lam[rows] = _density(vals, lo.taus[nodes_o], w_old[nodes_o],
                                         ln.taus[nodes_n], w_new[nodes_n]).ravel()
                done[rows] = True
            if bs_n is not None:
                rows = np.arange(bs_n.rows.start, bs_n.rows.stop)
                if bs_o is not None:
                    vals = mult.constraints[bs_o.rows].reshape(-1, c.m)
                    t_o, s_o = _sample_points(lo)
                    t_n, s_n = _sample_points(ln)
                    lam[rows] = _density(vals, t_o, s_o, t_n, s_n).ravel()
                done[rows] = True
        # state bounds: densities inside the phase, the end nodes as they are
        for src, dst in ((mult.lower, zl), (mult.upper, zu)):
            vals = src[lo.xcols]
            inner = _density(vals[1:-1], lo.taus[1:-1], w_old[1:-1], ln.taus[1:-1],
                             w_new[1:-1])
            dst[ln.xcols[1:-1]] = inner
            dst[ln.xcols[0]] = vals[0]
            dst[ln.xcols[-1]] = vals[-1]
    # controls: their bound multipliers by density over each phase (earliest phase wins
    # at a shared node, as in MultipleShooting.pack)
    for lo, ln in reversed(list(zip(old.layouts, new.layouts, strict=True))):
        w_old, w_new = node_weights(lo.taus), node_weights(ln.taus)
        for src, dst in ((mult.lower, zl), (mult.upper, zu)):
            dst[ln.ucols] = _density(src[lo.ucols], lo.taus, w_old, ln.taus, w_new)
    for src, dst in ((mult.lower, zl), (mult.upper, zu)):
        dst[new.pcols] = src[old.pcols]
        dst[new.tcols] = src[old.tcols]
    index = {name: j for j, name in enumerate(old.row_names)}
    for i in np.flatnonzero(~done).tolist():
        j = index.get(new.row_names[i])
        if j is not None:
            lam[i] = mult.constraints[j]
    out.multipliers = Multipliers(lam, np.maximum(zl, 0.0), np.maximum(zu, 0.0), mult.mu)
    out.layout = new.layout_key
    return out


__all__ = ["control_values", "node_weights", "onto_grid"]

"""Accuracy of the shooting integration, and the step counts that reach a tolerance.

An NLP solved on too coarse an integration is a different problem: the optimizer finds
and uses the integrator's error (a stiff spring "rings" at no cost between too few
steps). :func:`integration_error` estimates the error of every interval of a solution by
step doubling (Richardson: for a scheme of order q, ``|x_n - x_2n| * 2^q / (2^q - 1)``),
in units of the states' scales; :func:`steps_for_tolerance` picks, per phase, the fixed
step count whose predicted error meets a tolerance (error ~ n^-q). A solve loop then
re-solves on the finer integration until the error estimate of its own solution meets
the tolerance.
"""

from __future__ import annotations

import numpy as np

from shooting.guess import Guess
from shooting.integrate import integrate_phase
from shooting.layout import phase_step_counts
from shooting.ocp import row_bound
from shooting.tableaus import get_tableau
from shooting.transcription import MultipleShooting


def integration_error(nlp: MultipleShooting, solution: Guess) -> list[np.ndarray]:
    """Estimated end-state error of every interval (N,), per phase (state-scale units;
    zeros for an error-controlled phase, inf where an integration fails)."""
    opt = nlp.options
    q = get_tableau(opt.method).order
    T = solution.durations
    t_start = np.concatenate([[0.0], np.cumsum(T)[:-1]])
    out = []
    for lay, S, U in zip(nlp.layouts, solution.states, solution.controls, strict=True):
        N = lay.N
        if lay.steps is None:
            out.append(np.zeros(N))
            continue
        H, T0 = lay.interval_times(T, t_start)
        ends = []
        for steps in (lay.steps, 2 * lay.steps):
            r = integrate_phase(lay.system, S[:-1], U, solution.parameters, H, T0,
                                method=opt.method, n_steps=steps, sensitivities=False)
            ends.append(np.where(r.status[:, None] >= 0, r.x, np.inf))
        scale = row_bound(lay.phase.state_scale, lay.nx, "state_scale")
        rich = 2.0**q / (2.0**q - 1.0)
        err = np.max(np.abs(ends[0] - ends[1]) / scale, axis=1) * rich
        out.append(np.where(np.isfinite(err), err, np.inf))
    return out


def largest(errors: list[np.ndarray]) -> float:
    """The largest of :func:`integration_error`'s estimates."""
    return max((float(e.max()) for e in errors if e.size), default=0.0)


def steps_for_tolerance(nlp: MultipleShooting, errors: list[np.ndarray], tolerance: float,
                        safety: float = 2.0,
                        max_steps: int = 256) -> tuple[int | tuple[int, ...], ...]:
    """Per interval, the step counts n' = n (safety err / tol)^(1/q) (never fewer than
    now, at least 1.5 n where the tolerance is missed); one number for a phase whose
    intervals all get the same. Without ``ShootingOptions.refine_per_interval``, one step
    size per phase: the smallest any of its intervals needs (on a uniform grid, the
    largest count for every interval)."""
    q = get_tableau(nlp.options.method).order
    out: list[int | tuple[int, ...]] = []
    for lay, err in zip(nlp.layouts, errors, strict=True):
        n = lay.steps if lay.steps is not None else np.ones(lay.N, dtype=np.int64)
        with np.errstate(divide="ignore", invalid="ignore"):
            factor = np.where(np.isfinite(err), (safety * err / tolerance) ** (1.0 / q), 4.0)
        new = np.where(err > tolerance,
                       np.minimum(max_steps, np.ceil(n * np.maximum(factor, 1.5))), n)
        new = np.maximum(new, n).astype(np.int64)
        if not nlp.options.refine_per_interval:
            # one step size for the phase, the smallest any interval needs (on a uniform
            # grid: the largest count everywhere; on a refined one, short intervals
            # get few steps)
            widths = np.diff(lay.taus)
            size = float(np.min(widths / new))
            new = np.maximum(n, np.ceil(widths / size - 1e-9)).astype(np.int64)
        out.append(phase_step_counts(new))
    return tuple(out)


__all__ = ["integration_error", "largest", "steps_for_tolerance"]

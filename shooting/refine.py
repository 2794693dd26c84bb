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

import math

import numpy as np

from shooting.guess import Guess
from shooting.integrate import integrate_phase
from shooting.tableaus import get_tableau
from shooting.transcription import MultipleShooting, _row_bound


def integration_error(nlp: MultipleShooting, solution: Guess) -> list[float]:
    """Estimated largest end-state error of an interval, per phase (state-scale units)."""
    opt = nlp.options
    q = get_tableau(opt.method).order
    T = solution.durations
    t_start = np.concatenate([[0.0], np.cumsum(T)[:-1]])
    out = []
    for lay, S, U in zip(nlp.layouts, solution.states, solution.controls, strict=True):
        n = lay.n_steps
        if n is None:
            out.append(0.0)
            continue
        N = lay.N
        h = T[lay.index] / N
        H = np.full(N, h)
        T0 = t_start[lay.index] + h * np.arange(N)
        ends = []
        for steps in (n, 2 * n):
            r = integrate_phase(lay.system, S[:-1], U, solution.parameters, H, T0,
                                method=opt.method, n_steps=steps, sensitivities=False)
            if not r.success:
                ends = None
                break
            ends.append(r.x)
        if ends is None:
            out.append(math.inf)
            continue
        scale = _row_bound(lay.phase.state_scale, lay.nx, "state_scale")
        rich = 2.0**q / (2.0**q - 1.0)
        out.append(float(np.max(np.abs(ends[0] - ends[1]) / scale) * rich))
    return out


def steps_for_tolerance(nlp: MultipleShooting, errors: list[float], tolerance: float,
                        safety: float = 2.0, max_steps: int = 256) -> tuple[int, ...]:
    """Per phase, the step count n' = n (safety err / tol)^(1/q) (never fewer than now)."""
    q = get_tableau(nlp.options.method).order
    steps = []
    for lay, err in zip(nlp.layouts, errors, strict=True):
        n = lay.n_steps or 1
        if not err > tolerance:
            steps.append(n)
            continue
        factor = (safety * err / tolerance) ** (1.0 / q) if math.isfinite(err) else 4.0
        steps.append(int(min(max_steps, math.ceil(n * max(factor, 1.5)))))
    return tuple(steps)


__all__ = ["integration_error", "steps_for_tolerance"]

"""Accuracy control of the shooting integration (shooting.accuracy), per interval.

On x' = x^2 (exact solution x0 / (1 - x0 t)) the solution steepens along the phase, so the
error of a fixed-step integration grows from interval to interval:

* the step-doubling estimate of every interval's error matches the true error of the
  interval's end state (from the exact solution) within 10 %;
* ``steps_for_tolerance`` raises the steps of each interval by what its own error needs:
  the steep intervals get more steps than the flat ones, none gets fewer than before, and
  every interval then meets the tolerance;
* with every step constrained (no sampling) as well, each constrained step one row.
"""

import numpy as np
import pytest

from shooting import OdeSystem
from shooting.accuracy import integration_error, largest, steps_for_tolerance
from shooting.examples import effort_quad, riccati_rhs
from shooting.guess import Guess
from shooting.layout import ShootingOptions
from shooting.ocp import Ocp, OcpPhase, PathConstraint
from shooting.transcription import MultipleShooting

X0, T, N = 0.8, 1.0, 5


def exact(t):
    return X0 / (1.0 - X0 * t)


def nlp_and_guess(n_steps, path_samples):
    on_steps = PathConstraint(effort_quad, 1, upper=1.0, nodes=(), steps=True, name="u2")
    ph = OcpPhase("steep", OdeSystem(riccati_rhs, 1, 1), N, (T, T), path=[on_steps],
                  lagrange=effort_quad)
    nlp = MultipleShooting(Ocp([ph], nu=1, np=0),
                           ShootingOptions("rk4", n_steps, path_samples=path_samples))
    t = np.linspace(0.0, T, N + 1)
    return nlp, Guess([exact(t)[:, None]], [np.zeros((N + 1, 1))], [], [T])


def test_error_estimate_is_the_true_error_of_each_interval():
    """Step doubling estimates each interval's true integration error to 10 %."""
    nlp, guess = nlp_and_guess(3, 1)
    est = integration_error(nlp, guess)[0]
    ev = nlp.evaluate(nlp.pack(guess), derivatives=False)
    true = np.abs(ev.g[nlp.layouts[0].matching.rows])      # x_end(nodes) - exact node
    assert np.all(np.diff(est) > 0)                           # steeper, larger
    np.testing.assert_allclose(est, true, rtol=0.1)


@pytest.mark.parametrize("tolerance", [1e-7, 1e-9])
def test_steps_per_interval_meet_the_tolerance(tolerance):
    """The step counts chosen per interval bring every interval's error below the tolerance."""
    nlp, guess = nlp_and_guess(3, 1)
    errors = integration_error(nlp, guess)
    (steps,) = steps_for_tolerance(nlp, errors, tolerance)
    assert isinstance(steps, tuple) and len(steps) == N
    assert all(b >= a for a, b in zip(steps, steps[1:], strict=False))
    assert steps[-1] > steps[0] >= 3
    finer, _ = nlp_and_guess((steps,), 1)
    assert largest(integration_error(finer, guess)) <= tolerance


def test_every_step_constrained_still_gets_steps_per_interval():
    """With a constraint on every step, refinement adds one row per new step and meets 1e-9."""
    nlp, guess = nlp_and_guess(3, None)
    errors = integration_error(nlp, guess)
    (steps,) = steps_for_tolerance(nlp, errors, 1e-9)
    assert isinstance(steps, tuple)
    finer, _ = nlp_and_guess((steps,), None)
    assert finer.m - nlp.m == sum(steps) - 3 * N          # one row per new interior step
    assert largest(integration_error(finer, guess)) <= 1e-9

"""Event location to the accuracy the method reaches, not to a tolerance 50x looser.

A ballistic arc y(t) = y0 + v0 t - g t^2 / 2 is integrated exactly by every scheme (RK4,
RKF45, DOPRI5 are exact for quadratic motion), so the only error in the located touchdown
is the location itself. With one very long step over the whole arc (the hardest case for
the dense-output estimate and the refinement bracket), the located time equals the
analytic crossing to 1e-13 (seen: at most 3.2e-14 over these 200 arcs, i.e. a few ulps
of s times h, h up to 54) and the height there is zero to the same accuracy.
"""

import numpy as np
import pytest

from shooting import Guard, OdeSystem, integrate_interval
from shooting.examples import ball_ground_guard, ball_rhs

BALL = OdeSystem(ball_rhs, 4, 2)
GROUND = Guard(ball_ground_guard, direction=-1)
ZERO = np.zeros(2)


def crossing_time(y0, v0, g):
    """Positive root of y0 + v0 t - g t^2 / 2, in the form without cancellation."""
    d = np.sqrt(v0 * v0 + 2.0 * g * y0)
    return (v0 + d) / g if v0 >= 0.0 else 2.0 * y0 / (d - v0)


def arcs(n=200, seed=3):
    """Long arcs (touchdown after 0.3 to 22 time units) on intervals 1.05-3x longer."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        y0, v0, g = rng.uniform(0.5, 20.0), rng.uniform(-3.0, 6.0), rng.uniform(0.5, 2.0)
        te = crossing_time(y0, v0, g)
        yield y0, v0, g, rng.uniform(-3.0, 3.0), te * rng.uniform(1.05, 3.0), te


@pytest.mark.parametrize("method,kw", [("rk4", {"n_steps": 1}), ("rkf45", {"n_steps": 1}),
                                        ("dopri5", {"n_steps": 1}),
                                        ("dopri5", {"rtol": 1e-6, "first_step": 1.0})])
def test_one_long_step_locates_the_crossing_to_1e13(method, kw):
    """An event inside one long step is located to 1e-13 in time on ballistic arcs."""
    for y0, v0, g, t0, h, te in arcs():
        x0 = np.array([0.0, y0, 0.4, v0])
        r = integrate_interval(BALL, x0, ZERO, ZERO, [g, 0.0, 0.8], h, t0, method=method,
                               event=GROUND, sensitivities=False, **kw)
        assert r.status == 1 and r.n_steps == 1
        assert abs(r.t - (t0 + te)) <= 1e-13, (y0, v0, g, t0, h, r.t - (t0 + te))
        assert abs(r.x[1]) <= 1e-13 * max(1.0, abs(v0) + g * te)

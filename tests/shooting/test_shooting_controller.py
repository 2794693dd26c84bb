"""The step-size controller's decisions, not only the accuracy they reach.

A controller that grows right after a rejection, or picks other step sizes than it should,
still meets its tolerance, so accuracy tests cannot see it. Here the decisions are derived:

* xdot = t^4 (rtol = 0): the embedded estimate of a step of length dt = h ds is exactly
  |e4| dt^5 / atol, e4 = E . c^4 from the tableau (E annihilates c^0 .. c^3), the same at
  every position. So the steps are pinned: a first step with estimate < 1 is taken as
  given, a step grows at most 10x, the steady step is 0.9 ds* (ds*: estimate exactly 1,
  i.e. the 1/5 power law), the last one ends on s = 1; accepted and rejected counts
  follow. A first step that is too long is rejected exactly once and shrunk to 0.9 ds*.
* xdot = t^5 from t = 0: the estimate falls faster than the 1/5 law assumes, so the step
  accepted after a rejection would be followed by a longer one -- which the controller
  must not take (the next step does not grow); from the same step without a rejection it
  does grow, so the test can tell.
* The automatic first step is Hairer's rule, as scipy's ``select_initial_step`` computes it
  for the interval's scaled problem dx/ds = h f(t0 + h s, x, u(s)).
"""

import numpy as np
import pytest
from numba import njit
from scipy.integrate._ivp.common import select_initial_step

from shooting import DOPRI5, RKF45, OdeSystem, integrate_interval
from shooting.examples import pendulum_rhs


@njit(cache=True)
def power_rhs(t, x, u, p, data, out, jac, want_jac):
    """xdot = p0 t^k, k = data[0]: the estimate of a step depends on its length only."""
    k = data[0]
    out[0] = p[0] * t ** k
    if want_jac:
        jac[:, :] = 0.0
        jac[0, 2] = t ** k
        jac[0, 3] = p[0] * k * t ** (k - 1.0)


ATOL = 1e-8
TABS = [DOPRI5, RKF45]


def _power_run(k, tab, first_step, h, t0=0.0, max_steps=10000):
    system = OdeSystem(power_rhs, 1, 1, data=np.array([float(k)]))
    return integrate_interval(system, [0.0], [0.0], [0.0], [1.0], h, t0, method=tab,
                              rtol=0.0, atol=ATOL, first_step=first_step,
                              max_steps=max_steps, sensitivities=False)


def _steady_step(tab, h):
    """ds* with estimate |e4| (h ds*)^5 / atol = 1, for xdot = t^4."""
    e4 = abs(tab.E @ np.append(tab.C, 1.0) ** 4)
    assert e4 > 1e-5 and all(abs(tab.E @ np.append(tab.C, 1.0) ** m) < 1e-15
                             for m in range(4))
    return (ATOL / e4) ** 0.2 / h


@pytest.mark.parametrize("tab", TABS, ids=lambda t: t.name)
@pytest.mark.parametrize("h,t0", [(1.0, 0.0), (2.0, 0.5)])
def test_step_sequence_is_pinned_where_the_estimate_is_a_power_law(tab, h, t0):
    """xdot = t^4: the accepted first step as given, then at most 10x growth, then the
    steady 0.9 ds*, the step counts, and one rejection of a too-long first step."""
    ds_star = _steady_step(tab, h)
    steady = 0.9 * ds_star
    # an accepted first step is taken as given; then at most 10x growth, then steady
    ds0 = 0.02 * ds_star
    r = _power_run(4, tab, ds0, h, t0)
    steps = np.diff(r.s_steps)
    assert r.success and r.n_rejected == 0
    assert steps[0] == ds0
    np.testing.assert_allclose(steps[1], 10.0 * ds0, rtol=1e-14)
    # (the estimate cancels terms of size t^4, hence rounding up to ~1e-9 here)
    np.testing.assert_allclose(steps[2:-1], steady, rtol=1e-8)
    assert 0.0 < steps[-1] <= steady * (1 + 1e-8)
    n_steady = int(np.ceil((1.0 - 11.0 * ds0) / steady))
    assert r.n_steps == 2 + n_steady
    # too long a first step: rejected once, shrunk straight to the steady step
    r = _power_run(4, tab, 3.0 * ds_star, h, t0)
    steps = np.diff(r.s_steps)
    assert r.n_rejected == 1
    np.testing.assert_allclose(steps[:-1], steady, rtol=1e-8)
    assert r.n_steps == int(np.ceil(1.0 / steady))
    np.testing.assert_allclose(r.x, [((t0 + h) ** 5 - t0 ** 5) / 5], rtol=1e-12)


@pytest.mark.parametrize("tab", TABS, ids=lambda t: t.name)
def test_no_growth_right_after_a_rejection(tab):
    """xdot = t^5: the step after the one accepted after a rejection is not longer, although
    the controller grows that same step when it was not preceded by a rejection."""
    r = _power_run(5, tab, 0.5, 1.0)
    assert r.n_rejected >= 1
    first, second = np.diff(r.s_steps)[:2]
    assert r.s_steps[0] == 0.0 and first < 0.5
    assert second <= first * (1 + 1e-14)
    # the same first step, taken as given (so without a rejection): the next one grows
    plain = _power_run(5, tab, first, 1.0, max_steps=2)
    assert np.diff(plain.s_steps)[0] == first
    assert np.diff(plain.s_steps)[1] > 1.05 * first


@pytest.mark.parametrize("tab", TABS, ids=lambda t: t.name)
@pytest.mark.parametrize("h", [0.7, 3.0])
def test_automatic_first_step_is_hairers_rule(tab, h):
    """The first step, accepted at once, equals scipy's select_initial_step on dx/ds."""
    data, p = np.array([0.3]), np.array([1.3, 0.15, 0.8])
    x0, u0, u1, t0 = np.array([0.9, -0.4]), np.array([0.5]), np.array([-0.7]), 0.35
    rtol, atol = 1e-6, 1e-9
    system = OdeSystem(pendulum_rhs, 2, 1, data=data)
    r = integrate_interval(system, x0, u0, u1, p, h, t0, method=tab, rtol=rtol, atol=atol,
                           max_steps=1, sensitivities=False)
    assert r.status == -1 and r.n_steps == 1 and r.n_rejected == 0

    def fun_s(s, x):
        f = np.zeros(2)
        u = (1 - s) * u0 + s * u1
        pendulum_rhs(t0 + h * s, np.ascontiguousarray(x), u, p, data, f, np.zeros((2, 7)),
                     False)
        return h * f

    ds0 = select_initial_step(fun_s, 0.0, x0, 1.0, np.inf, fun_s(0.0, x0), 1,
                              tab.error_order, rtol, atol)
    assert 1e-6 < ds0 < 1.0
    np.testing.assert_allclose(r.s_steps[1], ds0, rtol=1e-12)

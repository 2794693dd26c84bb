"""Runge-Kutta schemes as data: order conditions of every tableau, DOPRI5 equal to scipy's
RK45 coefficients, the dense output interpolating the step, and the observed convergence
order of the one generic stepper for each tableau (error ratio when halving the step).
"""

import numpy as np
import pytest
from scipy.integrate._ivp.rk import RK45

from shooting import DOPRI5, RK4, RK8, RKF45, OdeSystem, integrate_interval
from shooting.examples import pendulum_rhs
from shooting.tableaus import get_tableau, hermite_dense

TABS = [RK4, RKF45, DOPRI5, RK8]


@pytest.mark.parametrize("tab", TABS, ids=lambda t: t.name)
def test_order_conditions(tab):
    """Each tableau satisfies its order conditions; error weights vanish on exact polynomials."""
    A, B, C = tab.A, tab.B, tab.C
    np.testing.assert_allclose(A.sum(axis=1), C, atol=1e-15)
    assert C[0] == 0.0 and np.all(np.triu(A) == 0.0)
    conds = [(B.sum(), 1.0), (B @ C, 1 / 2), (B @ C**2, 1 / 3), (B @ A @ C, 1 / 6),
             (B @ C**3, 1 / 4), (B @ (C * (A @ C)), 1 / 8), (B @ A @ C**2, 1 / 12),
             (B @ A @ A @ C, 1 / 24)]
    for lhs, rhs in conds[: {4: 8, 5: 8, 8: 8}[tab.order]]:
        assert lhs == pytest.approx(rhs, abs=1e-14)
    # the error weights annihilate polynomials the pair integrates exactly
    if tab.adaptive:
        Cx = np.append(C, 1.0)
        assert tab.E.sum() == pytest.approx(0.0, abs=1e-15)
        assert tab.E @ Cx == pytest.approx(0.0, abs=1e-15)


def test_dopri5_is_scipys_rk45():
    """DOPRI5's coefficients are scipy's RK45 ones, bit for bit."""
    for name in ("B", "C", "E", "P"):
        np.testing.assert_array_equal(getattr(DOPRI5, name), np.asarray(getattr(RK45, name),
                                                                        dtype=float))
    # scipy stores A without its (all-zero) last column
    np.testing.assert_array_equal(DOPRI5.A[:, :-1], RK45.A)
    assert np.all(DOPRI5.A[:, -1] == 0.0)


def test_rk8_is_scipys_dop853_eighth_order_method():
    """RK8's coefficients are scipy's DOP853 eighth-order ones."""
    from scipy.integrate._ivp import dop853_coefficients as dop853

    n = dop853.N_STAGES
    np.testing.assert_array_equal(RK8.A, dop853.A[:n, :n])
    np.testing.assert_array_equal(RK8.B, dop853.B)
    np.testing.assert_array_equal(RK8.C, dop853.C[:n])


@pytest.mark.parametrize("tab", TABS, ids=lambda t: t.name)
def test_dense_output_ends_on_the_step(tab):
    """x(theta = 1) of the interpolant is the step result: sum_k P[:, k] = [B, 0]."""
    np.testing.assert_allclose(tab.P.sum(axis=1), np.append(tab.B, 0.0), atol=1e-12)
    assert tab.P[:, 0] @ np.ones(tab.P.shape[0]) == pytest.approx(1.0)   # f(x_n) slope


def test_hermite_dense_reproduces_a_cubic():
    """Stage values of y = theta^3 on one unit step (f_n = 0, f_n+1 = 3, increment 1)."""
    B = RK4.B
    F = np.zeros(B.shape[0] + 1)
    F[1:-1] = 1.0 / B[1:].sum()
    F[-1] = 3.0
    assert B @ F[:-1] == pytest.approx(1.0)
    P = hermite_dense(B)
    for theta in (0.0, 0.25, 0.6, 1.0):
        y = (F @ P) @ np.array([theta, theta**2, theta**3])
        assert y == pytest.approx(theta**3, abs=1e-14)


@pytest.mark.parametrize("tab", TABS, ids=lambda t: t.name)
def test_observed_convergence_order(tab):
    """Each fixed-step scheme converges at its nominal order on a pendulum."""
    sys_ = OdeSystem(pendulum_rhs, 2, 1, data=np.array([0.3]))
    args = ([0.9, -0.4], [0.5], [-0.7], [1.3, 0.15, 0.8], 2.0, 0.1)
    ref = integrate_interval(sys_, *args, method="dopri5", rtol=1e-13, atol=1e-14,
                             sensitivities=False).x
    # an eighth-order scheme reaches the reference's accuracy by 20 steps
    steps = (3, 6) if tab.order > 5 else (10, 20)
    errs = [np.abs(integrate_interval(sys_, *args, method=tab, n_steps=n,
                                      sensitivities=False).x - ref).max() for n in steps]
    order = np.log2(errs[0] / errs[1])
    assert tab.order - 0.5 < order < tab.order + 1.0


def test_unknown_method_and_missing_estimate_are_rejected():
    """An unknown scheme, or error control without an estimate, is refused."""
    with pytest.raises(ValueError, match="unknown method"):
        get_tableau("euler")
    sys_ = OdeSystem(pendulum_rhs, 2, 1, data=np.array([0.3]))
    with pytest.raises(ValueError, match="no error estimate"):
        integrate_interval(sys_, [0, 0], [0], [0], [1, 0, 0], 1.0, method="rk4")

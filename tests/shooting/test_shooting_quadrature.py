"""Quadratures integrated on the integrator's steps: value and gradient against the closed
form for ballistic flight under a linear thrust, y(t) = y0 + v0 t + (a0 - g) t^2/2
+ (a1 - a0) t^3/(6h), so int_0^h y dt and int_0^h |u|^2 dt are polynomials in the inputs.
"""

import numpy as np
import pytest
from numba import njit

from shooting import OdeSystem, integrate_interval
from shooting.examples import ball_rhs


@njit(cache=True)
def ball_quad(t, x, u, p, data, out, jac, want_jac):
    out[0] = x[1]
    out[1] = u[0] ** 2 + u[1] ** 2
    if want_jac:
        jac[:, :] = 0.0
        jac[0, 1] = 1.0
        jac[1, 4] = 2.0 * u[0]
        jac[1, 5] = 2.0 * u[1]


@pytest.mark.parametrize("method,kw", [("rk4", {"n_steps": 40}), ("dopri5", {"rtol": 1e-12})])
def test_quadrature_value_and_gradient_closed_form(method, kw):
    """Quadratures and their gradients equal the closed-form integrals."""
    sys_ = OdeSystem(ball_rhs, 4, 2, quad=ball_quad, nquad=2)
    y0, v0, g, h = 1.1, 0.7, 1.0, 1.7
    u0, u1 = np.array([0.3, 0.4]), np.array([-0.2, 0.9])
    x0 = np.array([0.0, y0, 0.1, v0])
    r = integrate_interval(sys_, x0, u0, u1, [g, 0.0, 0.5], h, 0.2, method=method, **kw)
    a0, a1 = u0[1], u1[1]
    iy = y0 * h + v0 * h**2 / 2 + (a0 - g) * h**3 / 6 + (a1 - a0) * h**3 / 24
    iu = h * (u0 @ u0 + u0 @ u1 + u1 @ u1) / 3
    np.testing.assert_allclose(r.q, [iy, iu], rtol=1e-11)
    c = r.columns
    np.testing.assert_allclose(r.q_dx0[0], [0, h, 0, h**2 / 2], atol=1e-11)
    np.testing.assert_allclose(r.q_du0[0], [0, h**3 / 8], atol=1e-11)
    np.testing.assert_allclose(r.q_du1[0], [0, h**3 / 24], atol=1e-11)
    np.testing.assert_allclose(r.q_dp[0, 0], -h**3 / 6, rtol=1e-11)   # gravity
    np.testing.assert_allclose(r.q_dp[:, 2], 0.0, atol=1e-14)         # restitution: unused
    dh = y0 + v0 * h + (a0 - g) * h**2 / 2 + (a1 - a0) * h**2 / 8
    np.testing.assert_allclose(r.q_dh[0], dh, rtol=1e-11)
    np.testing.assert_allclose(r.jac_q[1, c["u0"]], h * (2 * u0 + u1) / 3, rtol=1e-11)
    np.testing.assert_allclose(r.jac_q[1, c["u1"]], h * (2 * u1 + u0) / 3, rtol=1e-11)
    np.testing.assert_allclose(r.q_dh[1], iu / h, rtol=1e-11)
    np.testing.assert_allclose(r.q_dt0, 0.0, atol=1e-12)   # autonomous

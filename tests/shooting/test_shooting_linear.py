"""Linear ODE with a known matrix exponential: end state and every sensitivity block to 1e-10.

xdot = M x + Bu u(t) + Cp p + d t on [t0, t0 + h] with u linear between u0 and u1. The exact
flow is the x-block of expm of the augmented generator acting on [x0, u0, w, p, t0, 1],
w = (u1 - u0)/h; the derivatives of that closed form are the reference.
"""

import numpy as np
import pytest
from scipy.linalg import expm

from shooting import OdeSystem, integrate_interval
from shooting.examples import linear_data, linear_rhs

NX, NU, NP = 3, 2, 2


def _problem():
    rng = np.random.default_rng(4)
    M = rng.normal(size=(NX, NX)) * 0.6
    Bu = rng.normal(size=(NX, NU))
    Cp = rng.normal(size=(NX, NP))
    d = rng.normal(size=NX)
    x0 = rng.normal(size=NX)
    u0, u1 = rng.normal(size=NU), rng.normal(size=NU)
    p = rng.normal(size=NP)
    return M, Bu, Cp, d, x0, u0, u1, p, 1.3, 0.4


def _exact(M, Bu, Cp, d, x0, u0, u1, p, h, t0):
    """End state and [x0 | u0 | u1 | p | h | t0] derivatives from the augmented expm."""
    n = NX + 2 * NU + NP + 2
    G = np.zeros((n, n))
    iu, iw, ip, it, i1 = NX, NX + NU, NX + 2 * NU, NX + 2 * NU + NP, n - 1
    G[:NX, :NX] = M
    G[:NX, iu:iw] = Bu
    G[:NX, ip:it] = Cp
    G[:NX, it] = d
    G[iu:iw, iw:ip] = np.eye(NU)   # u' = w
    G[it, i1] = 1.0                # t' = 1
    w = (u1 - u0) / h
    E = expm(G * h)
    z = np.concatenate([x0, u0, w, p, [t0, 1.0]])
    x = E[:NX] @ z
    Ex = E[:NX]
    jac = np.zeros((NX, NX + 2 * NU + NP + 2))
    jac[:, :NX] = Ex[:, :NX]
    jac[:, NX:NX + NU] = Ex[:, iu:iw] - Ex[:, iw:ip] / h
    jac[:, NX + NU:NX + 2 * NU] = Ex[:, iw:ip] / h
    jac[:, NX + 2 * NU:NX + 2 * NU + NP] = Ex[:, ip:it]
    # d/dh: the flow's own rate at the end, plus w depending on h.
    xdot_end = M @ x + Bu @ u1 + Cp @ p + d * (t0 + h)
    jac[:, -2] = xdot_end - Ex[:, iw:ip] @ (w / h)
    jac[:, -1] = Ex[:, it]
    return x, jac


@pytest.mark.parametrize("method,kw", [
    ("rk4", {"n_steps": 400}),
    ("dopri5", {"rtol": 1e-13, "atol": 1e-14}),
    ("rkf45", {"rtol": 1e-13, "atol": 1e-14}),
])
def test_linear_end_state_and_sensitivities_match_expm(method, kw):
    """A linear ODE's end state and every sensitivity block match the matrix exponential."""
    M, Bu, Cp, d, x0, u0, u1, p, h, t0 = _problem()
    sys_ = OdeSystem(linear_rhs, NX, NU, data=linear_data(M, Bu, Cp, d))
    r = integrate_interval(sys_, x0, u0, u1, p, h, t0, method=method, **kw)
    x_ref, jac_ref = _exact(M, Bu, Cp, d, x0, u0, u1, p, h, t0)
    assert r.success
    np.testing.assert_allclose(r.x, x_ref, rtol=0, atol=1e-10)
    for name, cols in r.columns.items():
        np.testing.assert_allclose(r.jac[:, cols], jac_ref[:, cols], rtol=0, atol=1e-10,
                                   err_msg=f"block d x / d {name}")
    # The control and time blocks must be nontrivial for the check to mean anything.
    assert np.abs(jac_ref[:, NX:NX + 2 * NU]).min() > 1e-3
    assert np.abs(jac_ref[:, -2:]).min() > 1e-3

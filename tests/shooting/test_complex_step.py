"""shooting.complex_step (module shooting.complexstep): a kernel from its value alone, the
Jacobian by the complex step.

The value-only pendulum (the equations of shooting.examples.pendulum_rhs) must give the
hand-written kernel's values and Jacobian to round-off, pass the derivative check, and
solve an OCP to its closed-form optimum like hand-written kernels do.
"""

import numpy as np
import pytest
from numba import njit

import shooting
from shooting import complex_step
from shooting.check import check_kernel
from shooting.examples import pendulum_rhs


@njit(cache=True)
def pendulum_value(t, x, u, p, data, out):  # noqa: ANN001, ANN201
    """thetadd = -p0 sin(theta) - p1 omega + p2 u + a sin(t), a = data[0]."""
    out[0] = x[1]
    out[1] = -p[0] * np.sin(x[0]) - p[1] * x[1] + p[2] * u[0] + data[0] * np.sin(t)


@njit(cache=True)
def cart_value(t, x, u, p, data, out):  # noqa: ANN001, ANN201
    out[0] = x[1]
    out[1] = u[0]


@njit(cache=True)
def effort_value(t, x, u, p, data, out):  # noqa: ANN001, ANN201
    out[0] = u[0] * u[0]


def call(kernel, t, x, u, p, data, n_out):
    out = np.empty(n_out)
    jac = np.empty((n_out, x.size + u.size + p.size + 1))
    kernel(t, x, u, p, data, out, jac, True)
    return out, jac


def test_complex_step_matches_the_hand_written_jacobian_to_round_off():
    """The complex-step kernel's values and Jacobian equal the hand-written pendulum's to round-
    off."""
    cs = complex_step(pendulum_value)
    rng = np.random.default_rng(0)
    data = np.array([0.7])
    for _ in range(5):
        t = rng.uniform(0, 3)
        x, u, p = rng.normal(size=2), rng.normal(size=1), rng.normal(size=3)
        out_cs, jac_cs = call(cs, t, x, u, p, data, 2)
        out_hw, jac_hw = call(pendulum_rhs, t, x, u, p, data, 2)
        np.testing.assert_array_equal(out_cs, out_hw)
        np.testing.assert_allclose(jac_cs, jac_hw, rtol=1e-14, atol=1e-15)
    assert check_kernel(cs, 2, 1, 3, 2, data).success


def test_a_value_only_ocp_reaches_the_analytic_optimum():
    """An OCP of value-only kernels reaches rest-to-rest's analytic optimum 12 d^2 / T^3,
    certified."""
    d = 1.5
    cart = shooting.OdeSystem(complex_step(cart_value), 2, 1)
    move = shooting.OcpPhase("move", cart, 4, (1.0, 1.0), initial_lower=[0, 0],
                             initial_upper=[0, 0], final_lower=[d, 0], final_upper=[d, 0],
                             lagrange=complex_step(effort_value))
    guess = shooting.Guess([np.zeros((5, 2))], [np.zeros((5, 1))], [], [1.0])
    result, cert = shooting.solve_ocp(shooting.Ocp([move], nu=1, np=0), guess,
                                      shooting.ShootingOptions("rk4", 3), shooting.EXACT)
    assert result.success and cert.success
    assert result.objective == pytest.approx(12 * d**2, rel=1e-9)


def test_a_plain_function_is_refused():
    """A value function that is not a numba @njit function is refused with a TypeError."""
    with pytest.raises(TypeError, match="numba @njit value function"):
        complex_step(lambda t, x, u, p, data, out: None)


def test_the_package_name_is_the_function_after_the_module_is_imported():
    """``from shooting import complex_step`` is the function, also once its module has been
    imported (a submodule of that name used to shadow it: a TypeError when called)."""
    import importlib

    import shooting

    importlib.import_module("shooting.complexstep")
    from shooting import complex_step as again

    assert callable(again) and again.__name__ == "complex_step"
    assert shooting.complex_step is again

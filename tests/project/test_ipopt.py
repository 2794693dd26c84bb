"""Ipopt is really there: Hock-Schittkowski 71 through cyipopt with exact sparse derivatives.

min x0 x3 (x0 + x1 + x2) + x2
s.t. x0 x1 x2 x3 >= 25,  x0^2 + x1^2 + x2^2 + x3^2 = 40,  1 <= x <= 5.
Known optimum (Hock & Schittkowski 1981): f* = 17.0140173, x* = (1, 4.7429994, 3.8211503,
1.3794082).
"""

from __future__ import annotations

import numpy as np
import pytest

cyipopt = pytest.importorskip("cyipopt")


class HS71:
    def objective(self, x):
        return x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]

    def gradient(self, x):
        return np.array([
            x[3] * (2 * x[0] + x[1] + x[2]),
            x[0] * x[3],
            x[0] * x[3] + 1.0,
            x[0] * (x[0] + x[1] + x[2]),
        ])

    def constraints(self, x):
        return np.array([np.prod(x), np.dot(x, x)])

    def jacobianstructure(self):
        return np.repeat([0, 1], 4), np.tile(np.arange(4), 2)

    def jacobian(self, x):
        return np.concatenate([np.prod(x) / x, 2 * x])

    def hessianstructure(self):
        return np.tril_indices(4)

    def hessian(self, x, lagrange, obj_factor):
        H = obj_factor * np.array([
            [2 * x[3], 0, 0, 0],
            [x[3], 0, 0, 0],
            [x[3], 0, 0, 0],
            [2 * x[0] + x[1] + x[2], x[0], x[0], 0],
        ])
        H += lagrange[0] * np.array([
            [0, 0, 0, 0],
            [x[2] * x[3], 0, 0, 0],
            [x[1] * x[3], x[0] * x[3], 0, 0],
            [x[1] * x[2], x[0] * x[2], x[0] * x[1], 0],
        ])
        H += lagrange[1] * 2 * np.eye(4)
        return H[np.tril_indices(4)]


def _solve(hessian_approximation: str):
    problem = cyipopt.Problem(n=4, m=2, problem_obj=HS71(), lb=[1.0] * 4, ub=[5.0] * 4,
                              cl=[25.0, 40.0], cu=[2e19, 40.0])
    problem.add_option("tol", 1e-10)
    problem.add_option("print_level", 0)
    problem.add_option("hessian_approximation", hessian_approximation)
    problem.add_option("linear_solver", "mumps")
    return problem.solve(np.array([1.0, 5.0, 5.0, 1.0]))


@pytest.mark.parametrize("hessian", ["exact", "limited-memory"])
def test_hs71_reaches_the_known_optimum(hessian):
    """Ipopt solves Hock-Schittkowski 71 to its known optimum with each Hessian option."""
    x, info = _solve(hessian)
    assert info["status"] == 0, info["status_msg"]
    assert info["obj_val"] == pytest.approx(17.0140173, abs=1e-6)
    np.testing.assert_allclose(x, [1.0, 4.7429994, 3.8211503, 1.3794082], atol=1e-6)
    # The product constraint is active; Ipopt relaxes bounds by 1e-8 relative by default.
    assert np.prod(x) == pytest.approx(25.0, abs=25.0 * 2e-8)
    assert np.dot(x, x) == pytest.approx(40.0, abs=1e-7)


def test_hs71_derivatives_match_finite_differences():
    """The callbacks handed to Ipopt are exact: gradient, Jacobian vs central differences."""
    p, x, eps = HS71(), np.array([1.3, 4.1, 3.2, 1.7]), 1e-6
    rows, cols = p.jacobianstructure()
    jac = np.zeros((2, 4))
    jac[rows, cols] = p.jacobian(x)
    for i in range(4):
        e = np.zeros(4)
        e[i] = eps
        fd = (p.objective(x + e) - p.objective(x - e)) / (2 * eps)
        assert p.gradient(x)[i] == pytest.approx(fd, rel=1e-8)
        fdc = (p.constraints(x + e) - p.constraints(x - e)) / (2 * eps)
        np.testing.assert_allclose(jac[:, i], fdc, rtol=1e-8)

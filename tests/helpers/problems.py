"""Small OCPs with known continuous-time optima, for the tests of grid refinement and of
its error estimate (kernels of docs/kernel-contract.md).

* hypersensitive (Rao and Mease 2000): x' = -x^3 + u, min int (x^2 + u^2) / 2 over
  [0, tf], x(0) = 1.5, x(tf) = 1: boundary layers at both ends that a uniform grid
  resolves only with many intervals; its optimum from the necessary conditions
  (u = -lam, lam' = -x + 3 x^2 lam) solved by scipy's collocation to 1e-10;
* brachistochrone: x' = v sin th, y' = -v cos th, v' = g cos th, min T from rest at
  (0, 10) to (10, 5): a cycloid, T* in closed form up to one root (the control is
  smooth: no switch, no bound; it needs the curvature criterion).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from shooting import OdeSystem
from shooting.guess import Guess
from shooting.ocp import Ocp, OcpPhase

GRAVITY = 9.80665


@njit(cache=True)
def cubic_rhs(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """x' = -x^3 + u."""
    out[0] = -x[0] ** 3 + u[0]
    if want_jac:
        jac[0, 0] = -3.0 * x[0] ** 2
        jac[0, 1] = 1.0
        jac[0, 2] = 0.0


@njit(cache=True)
def half_squares(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """(x^2 + u^2) / 2."""
    out[0] = 0.5 * (x[0] * x[0] + u[0] * u[0])
    if want_jac:
        jac[0, 0] = x[0]
        jac[0, 1] = u[0]
        jac[0, 2] = 0.0


@njit(cache=True)
def slide_rhs(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """The bead: x = [horizontal, height, speed], u = [angle from the downward vertical]."""
    s, c = math.sin(u[0]), math.cos(u[0])
    g = data[0]
    out[0] = x[2] * s
    out[1] = -x[2] * c
    out[2] = g * c
    if want_jac:
        for r in range(3):
            for k in range(jac.shape[1]):
                jac[r, k] = 0.0
        jac[0, 2] = s
        jac[0, 3] = x[2] * c
        jac[1, 2] = -c
        jac[1, 3] = x[2] * s
        jac[2, 3] = -g * s


def hypersensitive(intervals: int, tf: float = 10.0) -> Ocp:
    phase = OcpPhase("run", OdeSystem(cubic_rhs, 1, 1, autonomous=True), intervals, (tf, tf),
                     initial_lower=[1.5], initial_upper=[1.5], final_lower=[1.0],
                     final_upper=[1.0], lagrange=half_squares)
    return Ocp([phase], nu=1, np=0)


def hypersensitive_guess(intervals: int, tf: float = 10.0) -> Guess:
    tau = np.linspace(0.0, 1.0, intervals + 1)
    return Guess([(1.5 + (1.0 - 1.5) * tau)[:, None]], [np.zeros((intervals + 1, 1))], [],
                 [tf])


def hypersensitive_optimum(tf: float = 10.0) -> float:
    """J* from the necessary conditions (module docstring), by ``scipy.integrate.solve_bvp``."""
    from scipy.integrate import quad, solve_bvp

    def f(t: np.ndarray, y: np.ndarray) -> np.ndarray:
        x, lam = y
        return np.vstack([-x**3 - lam, -x + 3.0 * x**2 * lam])

    def bc(ya: np.ndarray, yb: np.ndarray) -> np.ndarray:
        return np.array([ya[0] - 1.5, yb[0] - 1.0])

    t = np.linspace(0.0, tf, 2001)
    y0 = np.vstack([1.5 * np.exp(-t) + np.exp(t - tf), np.zeros_like(t)])
    sol = solve_bvp(f, bc, t, y0, tol=1e-10, max_nodes=200000)
    assert sol.success, sol.message

    def integrand(s: float) -> float:
        x, lam = sol.sol(s)
        return 0.5 * (x * x + lam * lam)

    return float(quad(integrand, 0.0, tf, limit=2000, epsabs=1e-13, epsrel=1e-13)[0])


def brachistochrone(intervals: int) -> Ocp:
    phase = OcpPhase("slide", OdeSystem(slide_rhs, 3, 1, data=np.array([GRAVITY]),
                                        autonomous=True), intervals, (0.5, 5.0),
                     initial_lower=[0.0, 10.0, 0.0], initial_upper=[0.0, 10.0, 0.0],
                     final_lower=[10.0, 5.0, -np.inf], final_upper=[10.0, 5.0, np.inf])
    return Ocp([phase], nu=1, np=0, control_lower=0.0, control_upper=math.pi,
               minimum_time=True)


def brachistochrone_guess(intervals: int) -> Guess:
    tau = np.linspace(0.0, 1.0, intervals + 1)
    states = np.stack([10.0 * tau, 10.0 - 5.0 * tau, 9.9 * tau], axis=1)
    return Guess([states], [np.full((intervals + 1, 1), 1.5)], [], [2.0])


def brachistochrone_optimum() -> float:
    """T* of the cycloid through (0, 10) and (10, 5): x = r (phi - sin phi),
    drop = r (1 - cos phi), T = phi_f sqrt(r / g)."""
    from scipy.optimize import brentq

    phi = brentq(lambda f: (f - math.sin(f)) / (1.0 - math.cos(f)) - 2.0, 1e-3, 2 * math.pi - 1e-6)
    r = 5.0 / (1.0 - math.cos(phi))
    return phi * math.sqrt(r / GRAVITY)

"""Small generic models in the kernel contract, for tests, benchmarks and documentation.

Each kernel: ``k(t, x, u, p, data, out, jac, want_jac)``, jac columns ``[x | u | p | t]``.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def linear_data(M: np.ndarray, Bu: np.ndarray, Cp: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Pack xdot = M x + Bu u + Cp p + d t into the flat ``data`` of :func:`linear_rhs`."""
    return np.ascontiguousarray(np.concatenate([np.ravel(M), np.ravel(Bu), np.ravel(Cp),
                                                np.ravel(d)]), dtype=float)


@njit(cache=True)
def linear_rhs(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """xdot = M x + Bu u + Cp p + d t, matrices row-major in ``data`` (see linear_data)."""
    nx = x.shape[0]
    nu = u.shape[0]
    npar = p.shape[0]
    oB = nx * nx
    oC = oB + nx * nu
    od = oC + nx * npar
    for r in range(nx):
        acc = data[od + r] * t
        for c in range(nx):
            acc += data[r * nx + c] * x[c]
        for c in range(nu):
            acc += data[oB + r * nu + c] * u[c]
        for c in range(npar):
            acc += data[oC + r * npar + c] * p[c]
        out[r] = acc
    if want_jac:
        for r in range(nx):
            for c in range(nx):
                jac[r, c] = data[r * nx + c]
            for c in range(nu):
                jac[r, nx + c] = data[oB + r * nu + c]
            for c in range(npar):
                jac[r, nx + nu + c] = data[oC + r * npar + c]
            jac[r, nx + nu + npar] = data[od + r]


@njit(cache=True)
def pendulum_rhs(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """Damped driven pendulum, x = [theta, omega], u = [torque], p = [g/l, damping, gain].

    thetadd = -p0 sin(theta) - p1 omega + p2 u + a sin(t), a = data[0] (makes it
    non-autonomous so the d/dt0 column is exercised).
    """
    a = data[0]
    out[0] = x[1]
    out[1] = -p[0] * np.sin(x[0]) - p[1] * x[1] + p[2] * u[0] + a * np.sin(t)
    if want_jac:
        jac[:, :] = 0.0
        jac[0, 1] = 1.0
        jac[1, 0] = -p[0] * np.cos(x[0])
        jac[1, 1] = -p[1]
        jac[1, 2] = p[2]
        jac[1, 3] = -np.sin(x[0])
        jac[1, 4] = -x[1]
        jac[1, 5] = u[0]
        jac[1, 6] = a * np.cos(t)


@njit(cache=True)
def pendulum_quad(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """Two integrands: [u^2 p2 + omega^2, (1 - cos theta) p0 t]."""
    out[0] = u[0] ** 2 * p[2] + x[1] ** 2
    out[1] = (1.0 - np.cos(x[0])) * p[0] * t
    if want_jac:
        jac[:, :] = 0.0
        jac[0, 1] = 2.0 * x[1]
        jac[0, 2] = 2.0 * u[0] * p[2]
        jac[0, 5] = u[0] ** 2
        jac[1, 0] = np.sin(x[0]) * p[0] * t
        jac[1, 3] = (1.0 - np.cos(x[0])) * t
        jac[1, 6] = (1.0 - np.cos(x[0])) * p[0]


@njit(cache=True)
def ball_rhs(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """Point mass in a vertical plane, x = [px, py, vx, vy], u = [ax, ay] thrust,
    p = [gravity, drag, restitution]: vdot = u - drag v - (0, gravity)."""
    out[0] = x[2]
    out[1] = x[3]
    out[2] = u[0] - p[1] * x[2]
    out[3] = u[1] - p[0] - p[1] * x[3]
    if want_jac:
        jac[:, :] = 0.0
        jac[0, 2] = 1.0
        jac[1, 3] = 1.0
        jac[2, 2] = -p[1]
        jac[3, 3] = -p[1]
        jac[2, 4] = 1.0
        jac[3, 5] = 1.0
        jac[3, 6] = -1.0
        jac[2, 7] = -x[2]
        jac[3, 7] = -x[3]


@njit(cache=True)
def ball_ground_guard(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """Height above the ground y = 0 (the ball is a point)."""
    out[0] = x[1]
    if want_jac:
        jac[:, :] = 0.0
        jac[0, 1] = 1.0


@njit(cache=True)
def ball_bounce_jump(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """Impact with restitution p[2]: vy+ = -p2 vy-, everything else unchanged."""
    out[0] = x[0]
    out[1] = x[1]
    out[2] = x[2]
    out[3] = -p[2] * x[3]
    if want_jac:
        jac[:, :] = 0.0
        jac[0, 0] = 1.0
        jac[1, 1] = 1.0
        jac[2, 2] = 1.0
        jac[3, 3] = -p[2]
        jac[3, 8] = -x[3]


@njit(cache=True)
def chain_rhs(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """Chain of n unit masses on hardening springs (stiff-ish), x = [q (n), qd (n)].

    Spring i links mass i-1 (or the wall) to mass i: force k d + k3 d^3, damper c dd;
    p = [k, k3, c]; u (2,) pushes the first and the last mass.
    """
    n = x.shape[0] // 2
    nu = u.shape[0]
    k, k3, c = p[0], p[1], p[2]
    if want_jac:
        jac[:, :] = 0.0
    for i in range(n):
        out[i] = x[n + i]
        out[n + i] = 0.0
        if want_jac:
            jac[i, n + i] = 1.0
    for i in range(n):
        qa = x[i - 1] if i > 0 else 0.0
        va = x[n + i - 1] if i > 0 else 0.0
        d = x[i] - qa
        dd = x[n + i] - va
        fs = k * d + k3 * d ** 3 + c * dd
        dfd = k + 3.0 * k3 * d ** 2
        out[n + i] -= fs
        if i > 0:
            out[n + i - 1] += fs
        if want_jac:
            # Spring i pulls mass i by -fs and mass i-1 by +fs.
            for row, sign in ((n + i, -1.0), (n + i - 1, 1.0)):
                if i == 0 and sign > 0.0:
                    continue
                jac[row, i] += sign * dfd
                jac[row, n + i] += sign * c
                if i > 0:
                    jac[row, i - 1] -= sign * dfd
                    jac[row, n + i - 1] -= sign * c
                jac[row, 2 * n + nu] += sign * d
                jac[row, 2 * n + nu + 1] += sign * d ** 3
                jac[row, 2 * n + nu + 2] += sign * dd
    out[n] += u[0]
    out[2 * n - 1] += u[1]
    if want_jac:
        jac[n, 2 * n] += 1.0
        jac[2 * n - 1, 2 * n + 1] += 1.0


# --------------------------------------------------------------------------------------
# Lagrange integrands, guards and jumps of the known-optimum OCPs (tests/shooting/test_ocp_*.py)


@njit(cache=True)
def effort_quad(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """Control effort sum_j u_j^2."""
    nx = x.shape[0]
    acc = 0.0
    for j in range(u.shape[0]):
        acc += u[j] * u[j]
    out[0] = acc
    if want_jac:
        jac[:, :] = 0.0
        for j in range(u.shape[0]):
            jac[0, nx + j] = 2.0 * u[j]


@njit(cache=True)
def time_effort_quad(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """1 + sum_j u_j^2: its integral is the duration plus the control effort."""
    effort_quad(t, x, u, p, data, out, jac, want_jac)
    out[0] += 1.0


@njit(cache=True)
def position_guard(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """x[0] - p[0]: the first state reaches the position p[0]."""
    out[0] = x[0] - p[0]
    if want_jac:
        jac[:, :] = 0.0
        jac[0, 0] = 1.0
        jac[0, x.shape[0] + u.shape[0]] = -1.0


@njit(cache=True)
def velocity_scaling_jump(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """x = [s, v] -> [s, p[1] v]: a collision keeping the fraction p[1] of the velocity."""
    out[0] = x[0]
    out[1] = p[1] * x[1]
    if want_jac:
        jac[:, :] = 0.0
        jac[0, 0] = 1.0
        jac[1, 1] = p[1]
        jac[1, x.shape[0] + u.shape[0] + 1] = x[1]


@njit(cache=True)
def riccati_rhs(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """x' = x^2 + u[0]: escapes to infinity in finite time (failed evaluations)."""
    out[0] = x[0] * x[0] + u[0]
    if want_jac:
        jac[:, :] = 0.0
        jac[0, 0] = 2.0 * x[0]
        jac[0, 1] = 1.0


@njit(cache=True)
def ball_thrust_guard(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """Net upward acceleration of :func:`ball_rhs`, u_y - gravity - drag vy: it crosses zero
    (direction -1) where the thrust stops lifting the ball. A guard that depends on the
    control and the parameters, like a stance phase's normal force."""
    out[0] = u[1] - p[0] - p[1] * x[3]
    if want_jac:
        jac[:, :] = 0.0
        jac[0, 3] = -p[1]
        jac[0, 5] = 1.0
        jac[0, 6] = -1.0
        jac[0, 7] = -x[3]


@njit(cache=True)
def ball_floor_guard(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """Height of the ball above a floor that moves as y_f(t) = a sin(w t), data = [a, w]
    (a time-dependent guard: g_t != 0)."""
    a, w = data[0], data[1]
    out[0] = x[1] - a * np.sin(w * t)
    if want_jac:
        jac[:, :] = 0.0
        jac[0, 1] = 1.0
        jac[0, 9] = -a * w * np.cos(w * t)


@njit(cache=True)
def ball_floor_jump(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """Impact on the moving floor of :func:`ball_floor_guard` with restitution p[2] of the
    velocity relative to the floor's, v_f(t) = a w cos(w t): vy+ = v_f - p2 (vy- - v_f)
    (a time-dependent jump map: D_t != 0)."""
    a, w = data[0], data[1]
    vf = a * w * np.cos(w * t)
    e = p[2]
    out[0] = x[0]
    out[1] = x[1]
    out[2] = x[2]
    out[3] = (1.0 + e) * vf - e * x[3]
    if want_jac:
        jac[:, :] = 0.0
        jac[0, 0] = 1.0
        jac[1, 1] = 1.0
        jac[2, 2] = 1.0
        jac[3, 3] = -e
        jac[3, 8] = vf - x[3]
        jac[3, 9] = -(1.0 + e) * a * w * w * np.sin(w * t)

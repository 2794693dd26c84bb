"""Flight and stance dynamics of the monoped (MODEL.md sections 1-3).

The mass matrix and bias are checked against a second derivation of Lagrange's equations
from a plain-Python kinetic and potential energy written here from the body table of
section 1; the generalized forces against the formulas of section 2; energy conservation
and the power balance with solve_ivp; rolling without slip in stance.
"""

import itertools
import zlib

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from monoped import Monoped
from monoped import kernels as kn
from monoped.model import random_state

CONFIGS = list(itertools.product(("PEA", "SEA"), ("PEA", "SEA")))


def seeded(*key):
    return np.random.default_rng(zlib.crc32(repr(key).encode()))


def random_parameters(model, rng):
    return model.parameter_vector({
        "k_alpha": rng.uniform(1.0, 30.0), "k_l": rng.uniform(5.0, 60.0),
        "ubar_alpha": rng.uniform(0.5, 4.0), "ubar_l": rng.uniform(0.5, 4.0),
        "u_off_alpha": rng.uniform(-0.5, 0.5), "u_off_l": rng.uniform(-0.1, 0.1),
    })


# ---- an independent Lagrangian, straight from the body table of MODEL.md section 1 ----

def bodies(model, q):
    """(mass, inertia, COM position, angle) of main body, upper and lower leg."""
    f = model.fixed
    x, y, phi, alpha, l = q[:5]
    gam = phi + alpha
    e = np.array([np.sin(gam), -np.cos(gam)])
    hip = np.array([x, y])
    return [(f.m1, f.j1, hip, phi), (f.m2, f.j2, hip + f.l2 * e, gam),
            (f.m3, f.j3, hip + (l - f.l3) * e, gam)]


def motor_coordinates(model):
    """Index of the coordinate each motor turns with (its own for SEA, the joint's for PEA)."""
    names = model.coordinates
    return [names.index("u_alpha" if model.hip == "SEA" else "alpha"),
            names.index("u_l" if model.leg == "SEA" else "l")]


def kinetic(model, q, qd, p):
    """T = sum(m |v|^2 + j w^2) / 2 + motor terms; velocities by complex-step
    differentiation of the positions along qd (exact to rounding)."""
    step = 1e-30
    moving = bodies(model, q + 1j * step * qd)
    T = 0.0
    for m, j, pos, ang in moving:
        v = pos.imag / step
        w = ang.imag / step
        T += 0.5 * (m * v @ v + j * w * w)
    jm = [model.fixed.j_unsc_alpha / p[2] ** 2, model.fixed.j_unsc_l / p[3] ** 2]
    for jmot, i in zip(jm, motor_coordinates(model), strict=True):
        T += 0.5 * jmot * qd[i] ** 2
    return T


def potential(model, q):
    return sum(m * pos[1] for m, _, pos, _ in bodies(model, q))


def lagrange_mass_matrix(model, q, p):
    """M_ij by polarization of the quadratic form T(q, .)."""
    n = model.nq
    eye = np.eye(n)
    M = np.empty((n, n))
    for i in range(n):
        for k in range(n):
            M[i, k] = (kinetic(model, q, eye[i] + eye[k], p) - kinetic(model, q, eye[i], p)
                       - kinetic(model, q, eye[k], p))
    return M


def lagrange_bias(model, q, qd, p, eps=1e-5):
    """h = d/dt(dT/dqd) at qdd = 0 - dT/dq + dV/dq, by central differences."""
    n = model.nq
    ddt = (lagrange_mass_matrix(model, q + eps * qd, p)
           - lagrange_mass_matrix(model, q - eps * qd, p)) @ qd / (2 * eps)
    dT = np.empty(n)
    dV = np.empty(n)
    for k in range(n):
        dq = np.zeros(n)
        dq[k] = eps
        dT[k] = (kinetic(model, q + dq, qd, p) - kinetic(model, q - dq, qd, p)) / (2 * eps)
        dV[k] = (potential(model, q + dq) - potential(model, q - dq)) / (2 * eps)
    return ddt - dT + dV


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
def test_mass_matrix_symmetric_positive_definite(hip, leg):
    """Section 1: M(q) is symmetric and positive definite on random states."""
    model = Monoped(hip, leg)
    rng = seeded("spd", hip, leg)
    for _ in range(50):
        x = random_state(model, rng)
        x[2:4] = rng.uniform(-np.pi, np.pi, 2)
        x[4] = rng.uniform(0.3, 1.5)
        M = model.mass_matrix(x[:model.nq], random_parameters(model, rng))
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0.0


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
def test_mass_matrix_and_bias_match_independent_lagrangian(hip, leg):
    """Section 1: M = d2T/dqd2 and h (Coriolis, centrifugal, gravity) equal Lagrange's
    equations applied to an independently written T(q, qd) and V(q)."""
    model = Monoped(hip, leg)
    rng = seeded("lagrange", hip, leg)
    for _ in range(4):
        x = random_state(model, rng, scale=2.0)
        q, qd = x[:model.nq], x[model.nq:]
        p = random_parameters(model, rng)
        np.testing.assert_allclose(model.mass_matrix(q, p), lagrange_mass_matrix(model, q, p),
                                   rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(model.bias(q, qd, p), lagrange_bias(model, q, qd, p),
                                   rtol=1e-7, atol=1e-8)


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
def test_generalized_forces_follow_section_2(hip, leg):
    """Section 2, eqs. 1-4: PEA T_P = k (rest + u_off - q) - b qd + F on the joint; SEA
    T_S = k (rest + u - q) + b (ud - qd) on the joint, -T_S + F on the motor; b from zeta."""
    model = Monoped(hip, leg)
    f = model.fixed
    rng = seeded("tau", hip, leg)
    j_leg = f.j2 + f.m2 * f.l2**2 + f.j3 + f.m3 * (f.l_o - f.l3) ** 2
    joints = [("alpha", model.hip, f.alpha_o, f.zeta_alpha, j_leg),
              ("l", model.leg, f.l_o, f.zeta_l, f.m3)]
    for _ in range(5):
        x = random_state(model, rng)
        q, qd = x[:model.nq], x[model.nq:]
        F = rng.uniform(-1, 1, 2)
        p = random_parameters(model, rng)
        expected = np.zeros(model.nq)
        for j, (name, act, rest, zeta, inertia) in enumerate(joints):
            k = p[j]
            b = 2 * zeta * np.sqrt(k * inertia)
            i = model.coordinates.index(name)
            if act == "SEA":
                m = model.coordinates.index("u_" + name)
                ts = k * (rest + q[m] - q[i]) + b * (qd[m] - qd[i])
                expected[i] += ts
                expected[m] += F[j] - ts
            else:
                expected[i] += k * (rest + p[4 + j] - q[i]) - b * qd[i] + F[j]
        np.testing.assert_allclose(model.generalized_forces(q, qd, F, p), expected,
                                   rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
def test_flight_and_stance_equations_hold(hip, leg):
    """Section 3: flight M qdd + h = tau; stance M qdd + h = tau + J^T lambda and
    J qdd + Jdot qd = 0."""
    model = Monoped(hip, leg)
    rng = seeded("eq", hip, leg)
    for _ in range(5):
        x = random_state(model, rng)
        q, qd = x[:model.nq], x[model.nq:]
        F = rng.uniform(-1, 1, 2)
        p = random_parameters(model, rng)
        M, h = model.mass_matrix(q, p), model.bias(q, qd, p)
        tau = model.generalized_forces(q, qd, F, p)
        qdd = model.flight_acceleration(q, qd, F, p)
        np.testing.assert_allclose(M @ qdd + h, tau, atol=1e-12 * (1 + np.abs(tau).max()))
        qdd, lam = model.stance_acceleration(q, qd, F, p)
        J = model.contact_jacobian(q)
        np.testing.assert_allclose(M @ qdd + h - J.T @ lam, tau,
                                   atol=1e-12 * (1 + np.abs(tau).max()))
        np.testing.assert_allclose(J @ qdd + model.contact_jdot_qd(q, qd), 0.0, atol=1e-12)


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
def test_contact_jacobian_and_jdot_by_differentiation(hip, leg):
    """Section 3: J = dg/dq of g = [x_f + r_foot gamma - c, y_f - r_foot] (complex step),
    Jdot qd = d/dt(J) qd (central differences along qd)."""
    model = Monoped(hip, leg)
    f = model.fixed
    rng = seeded("contact", hip, leg)

    def g(q):
        gam = q[2] + q[3]
        return np.array([q[0] + q[4] * np.sin(gam) + f.r_foot * gam - 0.3,
                         q[1] - q[4] * np.cos(gam) - f.r_foot])

    x = random_state(model, rng)
    q, qd = x[:model.nq], x[model.nq:]
    np.testing.assert_allclose(model.contact_constraints(q, 0.3), g(q), atol=1e-15)
    Jcs = np.array([g(q + 1e-30j * e).imag / 1e-30 for e in np.eye(model.nq)]).T
    np.testing.assert_allclose(model.contact_jacobian(q), Jcs, atol=1e-14)
    eps = 1e-5
    jdot = (model.contact_jacobian(q + eps * qd) - model.contact_jacobian(q - eps * qd)) / (2 * eps)
    np.testing.assert_allclose(model.contact_jdot_qd(q, qd), jdot @ qd, atol=1e-8)


# ---- energy ---------------------------------------------------------------------------

def integrate(model, kernel, data, x0, F, p, t_end, quad=None):
    """solve_ivp DOP853 of a contract rhs kernel (optionally with appended quadratures)."""
    nx = model.nx
    out = np.empty(nx)
    jac = np.empty((1, 1))
    qout = np.empty(1 if quad is None else quad[1])

    def f(t, z):
        xs = np.ascontiguousarray(z[:nx])
        kernel(t, xs, F, p, data, out, jac, False)
        if quad is None:
            return out.copy()
        quad[0](t, xs, F, p, data, qout, jac, False)
        return np.concatenate([out, qout])

    z0 = x0 if quad is None else np.concatenate([x0, np.zeros(quad[1])])
    sol = solve_ivp(f, (0.0, t_end), z0, method="DOP853", rtol=1e-12, atol=1e-12,
                    dense_output=True)
    assert sol.success, sol.message
    return sol


def stance_start(model, rng):
    """A state in stance: foot on the ground, contact velocity zero; and its c."""
    x = random_state(model, rng)
    nq = model.nq
    q = x[:nq]
    q[1] = model.fixed.r_foot + q[4] * np.cos(q[2] + q[3])
    c = model.contact_constraints(q, 0.0)[0]
    J = model.contact_jacobian(q)
    qd = x[nq:]
    x[nq:] = qd - J.T @ np.linalg.solve(J @ J.T, J @ qd)
    return x, c


def energy_of(model, sol, p, times):
    return np.array([model.energy(sol.sol(t)[:model.nq], sol.sol(t)[model.nq:model.nx], p)
                     for t in times])


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
@pytest.mark.parametrize("phase", ["flight", "stance"])
def test_passive_model_conserves_energy(hip, leg, phase):
    """Sections 1-3: with zero damping (zeta = 0) and no motor force, kinetic +
    gravitational + spring energy stays constant to 1e-9 relative over 10 time units of
    flight and of stance (rolling constraint forces do no work). An unpowered SEA motor is
    free, so a SEA joint and its motor may drift together far from rest (stance: the leg
    collapses under the body's weight); the equations hold for any joint value, so the
    energy must still be conserved."""
    model = Monoped(hip, leg, zeta_alpha=0.0, zeta_l=0.0)
    rng = seeded("passive", hip, leg, phase)
    p = random_parameters(model, rng)
    if phase == "flight":
        x0 = random_state(model, rng)
        x0[model.nq + 1] = 5.0  # thrown upward: back near its start height at t = 10
        kernel, data = kn.flight_rhs, model.data
    else:
        x0, c = stance_start(model, rng)
        kernel, data = kn.stance_rhs, model.stance_data(c)
    sol = integrate(model, kernel, data, x0, np.zeros(2), p, 10.0)
    times = np.linspace(0.0, 10.0, 101)
    E = energy_of(model, sol, p, times)
    terms = np.array([model.energy_terms(sol.sol(t)[:model.nq], sol.sol(t)[model.nq:], p)
                      for t in times])
    scale = np.abs(terms).sum(axis=1).max()
    assert np.abs(terms[:, 0]).max() > 0.1  # the motion is not trivial
    assert np.abs(E - E[0]).max() / scale < 1e-9


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
@pytest.mark.parametrize("phase", ["flight", "stance"])
def test_energy_rate_equals_motor_minus_damping_power(hip, leg, phase):
    """Sections 2-3: dE/dt = sum_j F_j w_j - sum_j b_j w_rel_j^2, pointwise (gradient of E
    times xdot) to 1e-8, and integrated along a solve_ivp trajectory."""
    model = Monoped(hip, leg)
    rng = seeded("power", hip, leg, phase)
    nx = model.nx
    ncol = model.ncol
    p = random_parameters(model, rng)
    F = rng.uniform(-1, 1, 2)
    if phase == "flight":
        x0 = random_state(model, rng)
        kernel, data = kn.flight_rhs, model.data
    else:
        x0, c = stance_start(model, rng)
        kernel, data = kn.stance_rhs, model.stance_data(c)
    for trial in range(5):
        x = x0 if trial == 0 else random_state(model, rng)
        xdot = np.empty(nx)
        kernel(0.0, x, F, p, data, xdot, np.empty((nx, ncol)), False)
        e, ej = np.empty(3), np.empty((3, ncol))
        kn.energy_quad(0.0, x, F, p, data, e, ej, True)
        dEdt = ej[:, :nx].sum(axis=0) @ xdot
        q, qd = x[:model.nq], x[model.nq:]
        loss = model.loss_rates(q, qd, F, p)
        power = model.motor_power(q, qd, F, p).sum() - loss[0] - loss[1]
        if phase == "stance":
            # the contact force works on J qd, zero on the constraint manifold only
            qdd, lam = model.stance_acceleration(q, qd, F, p)
            power += lam @ model.contact_jacobian(q) @ qd
        assert abs(dEdt - power) <= 1e-8 * max(1.0, abs(power))

    def net_power(t, x, u, p, data, out, jac, want_jac):
        mq, lq = np.empty(4), np.empty(4)
        kn.motor_quad(t, x, u, p, data, mq, jac, False)
        kn.loss_quad(t, x, u, p, data, lq, jac, False)
        out[0] = mq[0] + mq[1] - lq[0] - lq[1]

    sol = integrate(model, kernel, data, x0, F, p, 2.0, quad=(net_power, 1))
    E0 = model.energy(x0[:model.nq], x0[model.nq:], p)
    xe = sol.y[:nx, -1]
    E1 = model.energy(xe[:model.nq], xe[model.nq:], p)
    work = sol.y[nx, -1]
    assert abs(E1 - E0 - work) <= 1e-8 * max(1.0, abs(work))


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
def test_stance_foot_rolls_without_slipping(hip, leg):
    """Section 3: in stance g(q) = [x_f + r_foot gamma - c, y_f - r_foot] stays zero and the
    contact point's velocity J qd stays zero to integration accuracy (motor forces and
    damping on)."""
    model = Monoped(hip, leg)
    rng = seeded("roll", hip, leg)
    p = random_parameters(model, rng)
    F = rng.uniform(-1, 1, 2)
    x0, c = stance_start(model, rng)
    sol = integrate(model, kn.stance_rhs, model.stance_data(c), x0, F, p, 3.0)
    nq = model.nq
    moved = 0.0
    for t in np.linspace(0.0, 3.0, 61):
        x = sol.sol(t)
        q, qd = x[:nq], x[nq:]
        assert np.abs(model.contact_constraints(q, c)).max() < 1e-9
        assert np.abs(model.contact_jacobian(q) @ qd).max() < 1e-9
        moved = max(moved, abs(model.foot_position(q)[0] - model.foot_position(x0[:nq])[0]))
    assert moved > 1e-3  # the foot centre rolls along; it is the contact point that sticks

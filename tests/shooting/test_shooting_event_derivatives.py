"""Derivatives through events on the paths a transcription with events will use.

* Quadratures through a terminal event: every block of ``jac_q`` (x0, u0, u1, p, h, t0) on
  an interval of duration h != 1 equals central FD of the same integrator, for RK4 and for
  the error-controlled schemes (differenced on their accepted steps, frozen).
* A guard that depends on the control and the parameters (the ball's net upward
  acceleration u_y - g - c vy, as a stance phase's normal force depends on the motor
  forces): the event time and the end state on it, differentiated w.r.t. u0, u1, p (and
  every other column) through ``integrate_interval``, equal central FD.
* A time-dependent guard and jump (a ball bouncing on a floor y_f(t) = a sin(w t), with
  restitution relative to the floor's velocity: g_t != 0, D_t != 0): the closed-form
  saltation matrix Sigma = D + (f+ - D f- - D_t) g_x / (g_x f- + g_t) composed with the
  flows, Phi2 Sigma Phi1, equals central FD of the hybrid map; so does the simulator's own
  derivative of the run (x(T) w.r.t. x0 and p), and an interval ending on the moving
  floor has event-time and end-state derivatives (every column) equal to central FD.
"""

import numpy as np
import pytest
from finite_differences import central_fd
from numba import njit

from shooting import Guard, Jump, OdeSystem, integrate_interval, saltation_matrix
from shooting.examples import (
    ball_floor_guard,
    ball_floor_jump,
    ball_ground_guard,
    ball_rhs,
    ball_thrust_guard,
)
from shooting.hybrid import Phase, simulate


@njit(cache=True)
def ball_time_quad(t, x, u, p, data, out, jac, want_jac):
    """[y t + vy, |u|^2 + drag vx^2]: depends on t, x, u and p, so every column counts."""
    out[0] = x[1] * t + x[3]
    out[1] = u[0] ** 2 + u[1] ** 2 + p[1] * x[2] ** 2
    if want_jac:
        jac[:, :] = 0.0
        jac[0, 1] = t
        jac[0, 3] = 1.0
        jac[0, 9] = x[1]
        jac[1, 2] = 2.0 * p[1] * x[2]
        jac[1, 4] = 2.0 * u[0]
        jac[1, 5] = 2.0 * u[1]
        jac[1, 7] = x[2] ** 2


FLOOR = np.array([0.15, 2.0])     # floor amplitude a and frequency w


def _kernel_jac(kernel, m, t, x, u, p, data):
    out = np.zeros(m)
    jac = np.zeros((m, x.size + u.size + p.size + 1))
    kernel(t, x, u, p, data, out, jac, True)

    def value(z):
        o = np.zeros(m)
        kernel(z[-1], z[:4], z[4:6], z[6:9], data, o, np.zeros_like(jac), False)
        return o

    return jac, central_fd(value, np.concatenate([x, u, p, [t]]))


@pytest.mark.parametrize("kernel,m,data", [(ball_thrust_guard, 1, np.zeros(0)),
                                           (ball_floor_guard, 1, FLOOR),
                                           (ball_floor_jump, 4, FLOOR),
                                           (ball_time_quad, 2, np.zeros(0))])
def test_example_kernel_jacobians_match_fd(kernel, m, data):
    """The kernels these tests lean on have Jacobians [x | u | p | t] equal to central FD."""
    x, u, p = np.array([0.2, 0.7, -0.4, 0.9]), np.array([0.3, -1.1]), np.array([1.0, 0.3, 0.8])
    jac, fd = _kernel_jac(kernel, m, 0.6, x, u, p, data)
    np.testing.assert_allclose(jac, fd, rtol=0, atol=1e-8)


def _frozen(r, kw):
    """FD options that replay a run: fixed steps as given, an adaptive run on its accepted
    steps (its last step, truncated at the event, widened back to the interval's end)."""
    if "n_steps" in kw:
        return kw
    return {"grid": np.append(r.s_steps[:-1], 1.0)}


def _assert_columns_close(J, fd, columns, what, rtol=1e-6):
    scale = max(1.0, np.abs(fd).max())
    for name, cols in columns.items():
        err = np.abs(J[..., cols] - fd[..., cols]).max()
        assert err <= rtol * scale, f"d {what} / d {name}: error {err:.2e} (scale {scale:.1e})"


SCHEMES = [("rk4", {"n_steps": 7}), ("dopri5", {"rtol": 1e-7, "atol": 1e-9}),
           ("rkf45", {"rtol": 1e-7, "atol": 1e-9})]


@pytest.mark.parametrize("method,kw", SCHEMES)
def test_quadrature_derivatives_through_terminal_event_match_fd(method, kw):
    """jac_q through a terminal touchdown, h = 4 (the event at s ~ 0.45, t ~ 2.1): every
    block equals central FD of the quadratures of the same (frozen-step) integrator."""
    system = OdeSystem(ball_rhs, 4, 2, quad=ball_time_quad, nquad=2)
    ground = Guard(ball_ground_guard, direction=-1)
    x0, u0, u1 = np.array([0.0, 1.3, 0.5, 0.4]), np.array([0.1, 0.2]), np.array([-0.2, 0.3])
    p, h, t0 = np.array([1.0, 0.3, 0.8]), 4.0, 0.3
    r = integrate_interval(system, x0, u0, u1, p, h, t0, method=method, event=ground, **kw)
    assert r.status == 1 and 0.2 < r.s < 0.8
    if "rtol" in kw:
        assert r.n_steps >= 4
    frozen = _frozen(r, kw)

    def quadratures(z):
        rr = integrate_interval(system, z[:4], z[4:6], z[6:8], z[8:11], z[11], z[12],
                                method=method, event=ground, sensitivities=False, **frozen)
        assert rr.status == 1
        return rr.q

    fd = central_fd(quadratures, np.concatenate([x0, u0, u1, p, [h, t0]]))
    _assert_columns_close(r.jac_q, fd, r.columns, "q")


THRUST = [("rk4", {"n_steps": 5}), ("dopri5", {"n_steps": 3}),
          ("dopri5", {"rtol": 1e-8, "atol": 1e-10}), ("rkf45", {"rtol": 1e-8, "atol": 1e-10})]


@pytest.mark.parametrize("method,kw", THRUST)
def test_control_dependent_guard_derivatives_match_fd(method, kw):
    """The thrust ramps down from u0 to u1 until it no longer lifts the ball (guard
    u_y - g - c vy, direction -1): event time and end state, differentiated w.r.t. u0, u1,
    p (and x0, h, t0), equal central FD through integrate_interval."""
    system = OdeSystem(ball_rhs, 4, 2)
    lift = Guard(ball_thrust_guard, direction=-1)
    x0, u0, u1 = np.array([0.0, 0.5, 0.3, 0.2]), np.array([0.4, 1.6]), np.array([-0.3, 0.2])
    p, h, t0 = np.array([1.0, 0.3, 0.8]), 2.0, 0.1
    r = integrate_interval(system, x0, u0, u1, p, h, t0, method=method, event=lift, **kw)
    assert r.status == 1 and 0.2 < r.s < 0.8
    frozen = _frozen(r, kw)

    def event_map(z):
        rr = integrate_interval(system, z[:4], z[4:6], z[6:8], z[8:11], z[11], z[12],
                                method=method, event=lift, sensitivities=False, **frozen)
        assert rr.status == 1
        return np.concatenate([rr.x, [rr.t]])

    fd = central_fd(event_map, np.concatenate([x0, u0, u1, p, [h, t0]]))
    c = r.columns
    # the controls move the event itself, not only the state on the way to it
    assert abs(fd[-1, c["u0"]][1]) > 0.1 and abs(fd[-1, c["u1"]][1]) > 0.1
    _assert_columns_close(r.jac, fd[:4], c, "x")
    _assert_columns_close(r.t_dz, fd[4], c, "t_event")


@pytest.mark.parametrize("method,kw", THRUST[:1] + THRUST[2:3])
def test_time_dependent_guard_derivatives_match_fd(method, kw):
    """Landing on the moving floor (g_t != 0) ends an interval: event time and end state,
    differentiated w.r.t. every column (t0 and h move the floor under the ball), equal
    central FD through integrate_interval."""
    system = OdeSystem(ball_rhs, 4, 2, data=FLOOR)
    floor = Guard(ball_floor_guard, direction=-1)
    x0, u0, u1 = np.array([0.1, 1.0, 0.6, 0.3]), np.array([0.2, -0.1]), np.array([0.0, 0.4])
    p, h, t0 = np.array([1.0, 0.25, 0.7]), 2.5, 0.4
    r = integrate_interval(system, x0, u0, u1, p, h, t0, method=method, event=floor, **kw)
    assert r.status == 1 and 0.2 < r.s < 0.8
    frozen = _frozen(r, kw)

    def event_map(z):
        rr = integrate_interval(system, z[:4], z[4:6], z[6:8], z[8:11], z[11], z[12],
                                method=method, event=floor, sensitivities=False, **frozen)
        assert rr.status == 1
        return np.concatenate([rr.x, [rr.t]])

    fd = central_fd(event_map, np.concatenate([x0, u0, u1, p, [h, t0]]))
    _assert_columns_close(r.jac, fd[:4], r.columns, "x")
    _assert_columns_close(r.t_dz, fd[4], r.columns, "t_event")


def _floor_phases():
    system = OdeSystem(ball_rhs, 4, 2, data=FLOOR)
    return [Phase(system, Guard(ball_floor_guard, -1), Jump(ball_floor_jump), "fall"),
            Phase(system, None, None, "rebound")]


X0_FLOOR = np.array([0.1, 1.0, 0.6, 0.3])
P_FLOOR = np.array([1.0, 0.25, 0.7])
T_FINAL = 2.5
FINE = {"method": "dopri5", "n_steps": 400, "max_step": 0.005, "max_phase_duration": 3.0}


def _floor_map(z, **kw):
    r = simulate(_floor_phases(), z[:4], z[4:], t_final=T_FINAL, sensitivities=False,
                 **{**FINE, **kw})
    assert r.status == 1 and r.t_events.size == 1
    return np.concatenate([r.x1, [r.t_events[0]]])


def test_time_dependent_saltation_matches_fd_of_hybrid_map():
    """Phi(T, te) Sigma Phi(te, 0) with Sigma in closed form equals central FD of the
    hybrid map x0 -> x(T) across the moving-floor impact; the g_t and D_t terms matter."""
    phases = _floor_phases()
    r = simulate(phases, X0_FLOOR, P_FLOOR, t_final=T_FINAL, sensitivities=False, **FINE)
    te = r.t_events[0]
    assert 0.5 < te < 2.0
    zero = np.zeros(2)
    fine = {"method": "dopri5", "rtol": 1e-12, "atol": 1e-14}
    a = integrate_interval(phases[0].system, X0_FLOOR, zero, zero, P_FLOOR, te, 0.0, **fine)
    b = integrate_interval(phases[1].system, r.x_plus[0], zero, zero, P_FLOOR, T_FINAL - te,
                           te, **fine)
    sigma = r.saltation[0]
    fd = central_fd(lambda x0: _floor_map(np.concatenate([x0, P_FLOOR]))[:4], X0_FLOOR)
    np.testing.assert_allclose(b.x_dx0 @ sigma @ a.x_dx0, fd, rtol=0, atol=1e-6)

    # the same Sigma from its definition, and the time terms are not negligible
    f_minus, f_plus, jac = np.zeros(4), np.zeros(4), np.zeros((4, 10))
    ball_rhs(te, a.x, zero, P_FLOOR, FLOOR, f_minus, jac, False)
    ball_rhs(te, r.x_plus[0], zero, P_FLOOR, FLOOR, f_plus, jac, False)
    g_jac, _ = _kernel_jac(ball_floor_guard, 1, te, a.x, zero, P_FLOOR, FLOOR)
    d_jac, _ = _kernel_jac(ball_floor_jump, 4, te, a.x, zero, P_FLOOR, FLOOR)
    expected = saltation_matrix(f_minus, f_plus, g_jac[0, :4], d_jac[:, :4], g_jac[0, -1],
                                d_jac[:, -1])
    np.testing.assert_allclose(sigma, expected, rtol=1e-12, atol=1e-12)
    for dropped in ({"g_t": 0.0, "jump_t": d_jac[:, -1]}, {"g_t": g_jac[0, -1]}):
        wrong = saltation_matrix(f_minus, f_plus, g_jac[0, :4], d_jac[:, :4], **dropped)
        assert np.abs(b.x_dx0 @ wrong @ a.x_dx0 - fd).max() > 1e-2


def test_time_dependent_jump_run_derivative_matches_fd():
    """The simulator's derivative of the moving-floor run, x(T) w.r.t. x0 and p (the exact
    discrete chain rule through the time-dependent event and jump), equals central FD of
    the simulator."""
    kw = {"method": "rk4", "n_steps": 30, "max_step": 0.05, "max_phase_duration": 3.0}
    r = simulate(_floor_phases(), X0_FLOOR, P_FLOOR, t_final=T_FINAL, **kw)
    assert r.status == 1 and r.t_events.size == 1
    fd = central_fd(lambda z: _floor_map(z, **kw), np.concatenate([X0_FLOOR, P_FLOOR]))
    J = np.hstack([r.x1_dx0, r.x1_dp])
    scale = np.abs(fd).max()
    assert np.abs(J - fd[:4]).max() <= 1e-6 * scale

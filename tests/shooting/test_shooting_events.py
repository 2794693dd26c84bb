"""Events: location in time, and derivatives through events and jump maps.

* Ballistic flight to the ground, y(t) = y0 + v0 t - t^2/2: the located touchdown time
  equals the analytic root to 1e-12, for every scheme (and with drag, where there is no
  closed form, it equals bisection on a tight-tolerance solve_ivp solution).
* A guard only fires in its declared direction; non-terminal events are recorded.
* The total derivative of a terminal event (end state and event time along g = 0) equals
  central finite differences of the same integrator.
* Saltation: the derivative of the full hybrid map (flight with drag and thrust -> landing
  -> restitution jump -> flight to a fixed final time) equals central FD of that map; and
  it equals the closed-form saltation product Phi2 Sigma Phi1 to integration accuracy.
"""

import numpy as np
import pytest
from finite_differences import central_fd
from scipy.integrate import solve_ivp

from shooting import Guard, Jump, OdeSystem, integrate_interval, saltation_matrix
from shooting.examples import ball_bounce_jump, ball_ground_guard, ball_rhs
from shooting.hybrid import Phase, simulate

BALL = OdeSystem(ball_rhs, 4, 2)
GROUND = Guard(ball_ground_guard, direction=-1)
ZERO = np.zeros(2)

SCHEMES = [("rk4", {"n_steps": 3}), ("rk4", {"n_steps": 50}), ("rkf45", {"rtol": 1e-6}),
           ("dopri5", {"rtol": 1e-6}), ("dopri5", {"n_steps": 4})]


@pytest.mark.parametrize("method,kw", SCHEMES)
@pytest.mark.parametrize("y0,v0", [(1.3, 0.4), (0.2, -1.5), (2.0, 3.0)])
def test_ballistic_touchdown_time_is_analytic(method, kw, y0, v0):
    """A ballistic touchdown time equals the analytic root to 1e-12."""
    x0 = np.array([0.0, y0, 0.5, v0])
    r = integrate_interval(BALL, x0, ZERO, ZERO, [1.0, 0.0, 0.8], 20.0, 0.3, method=method,
                           event=GROUND, **kw)
    t_exact = 0.3 + v0 + np.sqrt(v0**2 + 2 * y0)
    assert r.status == 1
    assert abs(r.t - t_exact) < 1e-12
    assert abs(r.x[1]) < 1e-12
    np.testing.assert_allclose(r.t_events, [r.t])


def test_touchdown_time_with_drag_matches_bisection():
    """With drag, touchdown matches bisection on a tight DOP853 reference to 1e-10."""
    p = np.array([1.0, 0.4, 0.8])
    x0 = np.array([0.0, 1.2, 0.5, 0.9])
    r = integrate_interval(BALL, x0, ZERO, ZERO, p, 20.0, method="dopri5", rtol=1e-12,
                           atol=1e-14, event=GROUND)
    ref = solve_ivp(lambda t, x: [x[2], x[3], -p[1] * x[2], -p[0] - p[1] * x[3]],
                    (0.0, 20.0), x0, method="DOP853", rtol=1e-13, atol=1e-15,
                    dense_output=True)
    a, b = 0.0, 20.0  # y > 0 at a, y < 0 at b
    while b - a > 1e-14:
        m = 0.5 * (a + b)
        a, b = (m, b) if ref.sol(m)[1] > 0 else (a, m)
    assert abs(r.t - 0.5 * (a + b)) < 1e-10


def test_direction_and_non_terminal_events():
    """Guard directions are honoured and non-terminal crossings are all recorded."""
    x0 = np.array([0.0, 1.0, 0.0, 0.0])
    up = Guard(ball_ground_guard, direction=+1)
    r = integrate_interval(BALL, x0, ZERO, ZERO, [1.0, 0.0, 0.8], 3.0, method="rk4",
                           n_steps=30, event=up)
    assert r.status == 0 and r.t_events.size == 0
    # Non-terminal crossings both ways: constant upward net acceleration 1.
    both = Guard(ball_ground_guard, direction=0, terminal=False)
    u0, u1 = np.array([0.0, 2.0]), np.array([0.0, 2.0])   # net upward accel 1 after gravity
    r = integrate_interval(BALL, [0, 0.5, 0, -1.5], u0, u1, [1.0, 0.0, 0.8], 3.0,
                           method="rk4", n_steps=30, event=both)
    # y = 0.5 - 1.5 t + t^2/2: roots 0.5 * (3 -+ sqrt(5))
    np.testing.assert_allclose(r.t_events, [(3 - np.sqrt(5)) / 2, (3 + np.sqrt(5)) / 2],
                               rtol=0, atol=1e-12)
    assert r.status == 0 and r.t == 3.0



@pytest.mark.parametrize("method,kw", [("rk4", {"n_steps": 7}), ("dopri5", {"n_steps": 5}),
                                        ("rkf45", {"n_steps": 5})])
def test_terminal_event_total_derivatives_match_fd(method, kw):
    """End state and event time derivatives through a terminal event match central FD."""
    x0 = np.array([0.0, 1.3, 0.5, 0.4])
    u0, u1 = np.array([0.1, 0.2]), np.array([-0.2, 0.3])
    p = np.array([1.0, 0.3, 0.8])
    z0 = np.concatenate([x0, u0, u1, p, [5.0, 0.1]])

    def hybrid_map(z):
        r = integrate_interval(BALL, z[:4], z[4:6], z[6:8], z[8:11], z[11], z[12],
                               method=method, event=GROUND, sensitivities=False, **kw)
        assert r.status == 1
        return np.concatenate([r.x, [r.t]])

    r = integrate_interval(BALL, x0, u0, u1, p, 5.0, 0.1, method=method, event=GROUND, **kw)
    J = np.vstack([r.jac, r.t_dz])
    fd = central_fd(hybrid_map, z0)
    scale = np.abs(fd).max()
    assert np.abs(J - fd).max() <= 1e-6 * scale


def _landing():
    phases = [Phase(BALL, Guard(ball_ground_guard, -1), Jump(ball_bounce_jump), "fall"),
              Phase(BALL, None, None, "rebound")]
    x0 = np.array([0.1, 1.0, 0.6, 0.3])
    p = np.array([1.0, 0.25, 0.7])
    return phases, x0, p


@pytest.mark.parametrize("method,kw", [("rk4", {"n_steps": 20}), ("dopri5", {"n_steps": 8})])
def test_hybrid_map_derivative_across_jump_matches_fd(method, kw):
    """The saltation-corrected derivative across a jump matches FD of the hybrid map."""
    phases, x0, p = _landing()

    def hybrid_map(z):
        r = simulate(phases, z[:4], z[4:], t_final=2.5, method=method, sensitivities=False,
                     **kw)
        assert r.status == 1 and r.t_events.size == 1
        return r.x1

    r = simulate(phases, x0, p, t_final=2.5, method=method, **kw)
    J = np.hstack([r.x1_dx0, r.x1_dp])
    fd = central_fd(hybrid_map, np.concatenate([x0, p]))
    assert np.abs(J - fd).max() <= 1e-6 * np.abs(fd).max()
    # A smooth-flow derivative would miss the jump: make sure the test can tell.
    assert np.abs(r.x1_dx0[3, 1]) > 0.1


def test_hybrid_derivative_equals_saltation_product():
    """x1_dx0 = Phi(T, te) Sigma Phi(te, t0) with Sigma in closed form (fine integration)."""
    phases, x0, p = _landing()
    kw = {"method": "dopri5", "rtol": 1e-12, "atol": 1e-14}
    r = simulate(phases, x0, p, t_final=2.5, **kw)
    te = r.t_events[0]
    a = integrate_interval(BALL, x0, ZERO, ZERO, p, te, 0.0, **kw)
    b = integrate_interval(BALL, r.x_plus[0], ZERO, ZERO, p, 2.5 - te, te, **kw)
    xm = a.x
    f_minus = np.zeros(4)
    f_plus = np.zeros(4)
    jac = np.zeros((4, 10))
    ball_rhs(te, xm, ZERO, p, np.zeros(0), f_minus, jac, False)
    ball_rhs(te, r.x_plus[0], ZERO, p, np.zeros(0), f_plus, jac, False)
    D = np.diag([1.0, 1.0, 1.0, -p[2]])
    sigma = saltation_matrix(f_minus, f_plus, np.array([0.0, 1.0, 0.0, 0.0]), D)
    np.testing.assert_allclose(r.saltation[0], sigma, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(r.x1_dx0, b.x_dx0 @ sigma @ a.x_dx0, rtol=0, atol=1e-8)


def test_batch_entry_reports_event_times_per_interval():
    """integrate_phase with a terminal guard: each interval ends at its own event."""
    from shooting import integrate_phase
    X0 = np.array([[0.0, 1.3, 0.5, 0.4], [0.0, 0.2, 0.0, -1.5], [0.0, 5.0, 0.0, 0.0]])
    r = integrate_phase(BALL, X0, np.zeros((4, 2)), [1.0, 0.0, 0.8], [5.0, 5.0, 1.0],
                        [0.0, 1.0, 2.0], method="rk4", n_steps=6, event=GROUND)
    np.testing.assert_array_equal(r.status, [1, 1, 0])
    y0, v0 = X0[:2, 1], X0[:2, 3]
    np.testing.assert_allclose(r.t[:2], [0.0, 1.0] + v0 + np.sqrt(v0**2 + 2 * y0), atol=1e-12)
    assert r.t[2] == 3.0 and np.all(np.isnan(r.t_dz[2]))

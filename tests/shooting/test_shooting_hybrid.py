"""Hybrid simulator: guard-driven phase switching, jump maps, per-phase data, derivatives.

* Bouncing ball (one cycled phase, restitution jump): impact times equal the closed form
  t1 = v0 + sqrt(v0^2 + 2 y0), t_{k+1} = t_k + 2 e^k v_1, to 1e-12.
* 1D spring hopper, flight -> stance (spring-damper, liftoff guard with direction +1) ->
  flight: switching times equal solve_ivp with events (DOP853, rtol 1e-12).
* The derivative of the whole hopper run (controls on phase grids, guard inside the grid
  and after it, held control) equals central FD of the simulator.
* A phase whose guard never fires is reported as a failure, not silently ended.
"""

import numpy as np
import pytest
from numba import njit
from scipy.integrate import solve_ivp

from shooting import Guard, Jump, OdeSystem
from shooting.examples import ball_bounce_jump, ball_ground_guard, ball_rhs
from shooting.hybrid import ControlGrid, Phase, simulate


@njit(cache=True)
def hop_flight(t, x, u, p, data, out, jac, want_jac):
    out[0] = x[1]
    out[1] = -p[0] + 0.1 * u[0]
    if want_jac:
        jac[:, :] = 0.0
        jac[0, 1] = 1.0
        jac[1, 2] = 0.1
        jac[1, 3] = -1.0


@njit(cache=True)
def hop_stance(t, x, u, p, data, out, jac, want_jac):
    """Spring-damper leg of rest length data[0]: v' = -g + k (l0 - y) - c v + u."""
    out[0] = x[1]
    out[1] = -p[0] + p[1] * (data[0] - x[0]) - p[2] * x[1] + u[0]
    if want_jac:
        jac[:, :] = 0.0
        jac[0, 1] = 1.0
        jac[1, 0] = -p[1]
        jac[1, 1] = -p[2]
        jac[1, 2] = 1.0
        jac[1, 3] = -1.0
        jac[1, 4] = data[0] - x[0]
        jac[1, 5] = -x[1]


@njit(cache=True)
def hop_leg_guard(t, x, u, p, data, out, jac, want_jac):
    """Height above the leg's rest length: touchdown falling through 0, liftoff rising."""
    out[0] = x[0] - data[0]
    if want_jac:
        jac[:, :] = 0.0
        jac[0, 0] = 1.0


def _hopper():
    data = np.array([1.0])
    fl = OdeSystem(hop_flight, 2, 1, data=data)
    st = OdeSystem(hop_stance, 2, 1, data=data)
    return [Phase(fl, Guard(hop_leg_guard, -1), None, "flight"),
            Phase(st, Guard(hop_leg_guard, +1), None, "stance"),
            Phase(fl, None, None, "flight2")]


@pytest.mark.parametrize("method,kw", [("rk4", {"n_steps": 10}), ("dopri5", {})])
def test_bouncing_ball_impact_times_closed_form(method, kw):
    """A bouncing ball's impact times equal the closed form to 1e-12."""
    ph = Phase(OdeSystem(ball_rhs, 4, 2), Guard(ball_ground_guard, -1), Jump(ball_bounce_jump))
    y0, v0, e = 1.0, 0.5, 0.8
    r = simulate([ph], [0.0, y0, 0.3, v0], [1.0, 0.0, e], t_final=8.0, cycle=True,
                 method=method, **kw)
    v1 = np.sqrt(v0**2 + 2 * y0)
    expected = [v0 + v1]
    while expected[-1] + 2 * e ** len(expected) * v1 < 8.0:
        expected.append(expected[-1] + 2 * e ** len(expected) * v1)
    assert r.status == 1 and r.t1 == 8.0
    np.testing.assert_allclose(r.t_events, expected, rtol=0, atol=1e-12)
    for xp in r.x_plus:
        assert abs(xp[1]) < 1e-12 and xp[3] > 0
    assert len(r.phases) == len(expected) + 1
    assert np.all(np.diff(r.t) >= 0)   # event times appear twice: before and after the jump


def test_hopper_switching_times_match_solve_ivp():
    """A spring hopper's touchdown and liftoff times match solve_ivp's events."""
    phases = _hopper()
    p = np.array([1.0, 40.0, 0.8])
    x0 = np.array([1.3, 0.2])
    r = simulate(phases, x0, p, controls=[None, None, ControlGrid.constant([0.0], 0.4)],
                 rtol=1e-12, atol=1e-14)
    assert r.success and len(r.t_events) == 2

    def touchdown(t, x):
        return x[0] - 1.0
    touchdown.terminal, touchdown.direction = True, -1

    def liftoff(t, x):
        return x[0] - 1.0
    liftoff.terminal, liftoff.direction = True, 1
    opts = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-14}
    a = solve_ivp(lambda t, x: [x[1], -p[0]], (0, 10), x0, events=touchdown, **opts)
    b = solve_ivp(lambda t, x: [x[1], -p[0] + p[1] * (1 - x[0]) - p[2] * x[1]],
                  (a.t[-1], 10), a.y[:, -1], events=liftoff, **opts)
    np.testing.assert_allclose(r.t_events, [a.t_events[0][0], b.t_events[0][0]], atol=1e-10)
    np.testing.assert_allclose(r.phases[1].x1, b.y_events[0][0], atol=1e-9)
    assert r.phases[2].t1 == pytest.approx(r.t_events[1] + 0.4, abs=1e-14)
    assert [ph.name for ph in r.phases] == ["flight", "stance", "flight2"]
    # switching without a jump still has a saltation matrix: I + (f+ - f-) g_x / (g_x f-)
    lift = r.phases[1].x1
    f_minus = np.array([lift[1], -p[0] + p[1] * (1 - lift[0]) - p[2] * lift[1]])
    f_plus = np.array([lift[1], -p[0]])
    expected = np.eye(2) + np.outer(f_plus - f_minus, [1.0, 0.0]) / f_minus[0]
    np.testing.assert_allclose(r.saltation[1], expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("method,kw", [("rk4", {"n_steps": 6}), ("dopri5", {"n_steps": 3})])
def test_hopper_run_derivative_matches_fd(method, kw):
    """Derivatives of a hopper run through two events match central FD."""
    phases = _hopper()
    # touchdown inside the flight grid, liftoff after the stance grid (held control)
    controls = [ControlGrid([0, 0.3, 0.6, 0.9], [[0.2], [-0.5], [0.4], [0.1]]),
                ControlGrid([0, 0.1, 0.2], [[0.3], [1.5], [2.0]]),
                ControlGrid([0, 0.2, 0.5], [[0.1], [0.6], [0.0]])]
    p = np.array([1.0, 40.0, 0.8])
    x0 = np.array([1.1, 0.05])

    def hybrid_map(z):
        rr = simulate(phases, z[:2], z[2:], controls=controls, method=method,
                      sensitivities=False, max_phase_duration=1.0, **kw)
        assert rr.success and len(rr.t_events) == 2
        return np.concatenate([rr.x1, [rr.t1]])

    r = simulate(phases, x0, p, controls=controls, method=method, max_phase_duration=1.0, **kw)
    assert r.t_events[0] < 0.9 and r.t_events[1] - r.t_events[0] > 0.2
    J = np.vstack([np.hstack([r.x1_dx0, r.x1_dp]), np.concatenate([r.t1_dx0, r.t1_dp])])
    z0 = np.concatenate([x0, p])
    cols = []
    for i in range(z0.shape[0]):
        d = 1e-6 * max(1.0, abs(z0[i]))
        e = np.zeros_like(z0)
        e[i] = d
        cols.append((hybrid_map(z0 + e) - hybrid_map(z0 - e)) / (2 * d))
    fd = np.stack(cols, axis=-1)
    assert np.abs(J - fd).max() <= 1e-6 * np.abs(fd).max()


def test_guard_that_never_fires_is_a_failure():
    """A phase whose guard never fires is a failed run with a message, not a hang."""
    phases = _hopper()
    r = simulate(phases[:1], [3.0, 5.0], [1.0, 40.0, 0.8], max_phase_duration=1.0)
    assert not r.success and r.status == -2 and "guard" in r.message


def test_dense_output_of_a_bouncing_ball_is_the_parabola():
    """sol(t) (cubic Hermite on the stored steps) reproduces the piecewise parabola of the
    bouncing ball exactly, including right-continuity at the impacts."""
    ph = Phase(OdeSystem(ball_rhs, 4, 2), Guard(ball_ground_guard, -1), Jump(ball_bounce_jump))
    y0, v0, e = 1.0, 0.5, 0.8
    r = simulate([ph], [0.0, y0, 0.3, v0], [1.0, 0.0, e], t_final=5.0, cycle=True,
                 method="rk4", n_steps=3)
    t1 = v0 + np.sqrt(v0**2 + 2 * y0)
    v1 = e * np.sqrt(v0**2 + 2 * y0)
    tt = np.linspace(0.0, 4.9, 97)

    def y_exact(t):
        if t < t1:
            return y0 + v0 * t - t**2 / 2
        s = t - t1
        if s < 2 * v1:
            return v1 * s - s**2 / 2
        s -= 2 * v1
        return e * v1 * s - s**2 / 2

    np.testing.assert_allclose(r.sol(tt)[:, 1], [y_exact(t) for t in tt], atol=1e-12)
    np.testing.assert_allclose(r.sol(tt)[:, 0], 0.3 * tt, atol=1e-12)
    assert r.sol(t1)[3] == pytest.approx(v1, abs=1e-12)      # after the jump


def test_results_serialize_to_json_and_npz(tmp_path):
    """A hybrid result (nested phase results, lists, a dense-output callable) round-trips
    its data through JSON and NPZ."""
    import json
    ph = Phase(OdeSystem(ball_rhs, 4, 2), Guard(ball_ground_guard, -1), Jump(ball_bounce_jump))
    r = simulate([ph], [0.0, 1.0, 0.3, 0.5], [1.0, 0.0, 0.8], t_final=3.0, cycle=True,
                 method="rk4", n_steps=4)
    data = json.loads(r.to_json())
    assert data["status"] == 1 and data["t_events"] == list(r.t_events)
    np.testing.assert_array_equal(data["phases.1.x_steps"], r.phases[1].x_steps)
    r.save_npz(tmp_path / "run.npz")
    with np.load(tmp_path / "run.npz") as z:
        np.testing.assert_array_equal(z["x1_dx0"], r.x1_dx0)
        assert "sol" not in z.files


def test_failed_integration_is_reported_with_its_partial_trajectory():
    """A phase that exceeds the step limit ends the run with success False; the phase's
    trajectory up to the failure is kept."""
    stiff = [Phase(OdeSystem(hop_stance, 2, 1, data=np.array([1.0])), None, None, "stiff")]
    r = simulate(stiff, [0.9, 0.0], [1.0, 1e12, 0.0], method="dopri5",
                 controls=[ControlGrid.constant([0.0], 1.0)])
    assert not r.success and r.status < 0 and "phase 0" in r.message
    assert len(r.phases) == 1 and r.t.size >= 1

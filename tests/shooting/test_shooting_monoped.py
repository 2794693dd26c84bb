"""The shooting core on the monoped kernels (monoped.kernels, MODEL.md sections 3-4).

* End states of flight and stance (section 3 dynamics, linear control) agree with scipy
  solve_ivp (DOP853, rtol 1e-12) to 1e-8 with the adaptive DOPRI5 scheme.
* Every sensitivity block (x0, u0, u1, p, h, t0) equals central finite differences of the
  same integrator (1e-6 relative), for each of the four actuator configurations and both
  phases, fixed-step RK4 and adaptive DOPRI5 (step sequence frozen); likewise the
  quadrature of the motor power / loss rates and its gradient.
* Across a touchdown (guard y_f - r_foot, direction -1, plastic impact map), the derivative
  of the full hybrid map flight -> impact -> stance equals FD of that map.
"""

import itertools
from dataclasses import replace

import numpy as np
import pytest
from finite_differences import central_fd
from scipy.integrate import solve_ivp

from monoped import Monoped, kernels
from monoped.stride import PHASE_NAMES, stride_phases
from shooting import OdeSystem, integrate_interval
from shooting.hybrid import ControlGrid, simulate

CONFIGS = list(itertools.product(("PEA", "SEA"), ("PEA", "SEA")))
U0, U1 = np.array([0.3, -0.4]), np.array([-0.2, 0.6])


def touchdown_state(model, height=0.0):
    """Flight state with the foot `height` above the ground, descending and swinging."""
    q = np.zeros(model.nq)
    q[2], q[3], q[4] = 0.05, 0.25, 0.95
    q[5:] = 0.02
    q[1] = model.fixed.r_foot + q[4] * np.cos(q[2] + q[3]) + height
    qd = np.array([0.8, -0.6, 0.1, -0.3, 0.05] + [0.1] * (model.nq - 5))
    return np.concatenate([q, qd])


def stance_state(model, p):
    """State just after a touchdown impact (foot on the ground, contact velocity zero)."""
    x = touchdown_state(model)
    out = np.zeros(model.nx)
    jac = np.zeros((model.nx, model.ncol))
    kernels.impact_jump(0.0, x, U0, p, model.data, out, jac, False)
    c = model.contact_constraints(x[:model.nq], 0.0)[0]
    return out, c


def systems(model, c):
    flight = OdeSystem(kernels.flight_rhs, model.nx, 2, data=model.data, name="flight")
    stance = OdeSystem(kernels.stance_rhs, model.nx, 2, data=model.stance_data(c),
                       name="stance")
    return flight, stance


def setup(hip, leg, phase):
    model = Monoped(hip, leg)
    p = model.parameter_vector()
    xs, c = stance_state(model, p)
    flight, stance = systems(model, c)
    if phase == "flight":
        return model, flight, touchdown_state(model, height=0.2), p
    return model, stance, xs, p


def scipy_end(system, x0, p, h, t0):
    def f(t, x):
        s = (t - t0) / h
        u = (1 - s) * U0 + s * U1
        out = np.zeros(system.nx)
        system.rhs(t, np.ascontiguousarray(x), u, p, system.data, out, np.zeros((1, 1)),
                   False)
        return out
    sol = solve_ivp(f, (t0, t0 + h), x0, method="DOP853", rtol=1e-12, atol=1e-12)
    assert sol.success
    return sol.y[:, -1]


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
@pytest.mark.parametrize("phase", ["flight", "stance"])
def test_end_state_matches_solve_ivp(hip, leg, phase):
    """Monoped flight and stance end states match solve_ivp DOP853 to 1e-8 (model.md 3)."""
    model, system, x0, p = setup(hip, leg, phase)
    h, t0 = 0.35, 0.1
    r = integrate_interval(system, x0, U0, U1, p, h, t0, method="dopri5", rtol=1e-11,
                           atol=1e-12, sensitivities=False)
    assert r.success and r.n_steps > 3
    ref = scipy_end(system, x0, p, h, t0)
    assert np.abs(r.x - x0).max() > 1e-2          # the state does move
    np.testing.assert_allclose(r.x, ref, rtol=0, atol=1e-8)



@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
@pytest.mark.parametrize("phase", ["flight", "stance"])
@pytest.mark.parametrize("method", ["rk4", "dopri5"])
def test_every_sensitivity_block_matches_fd(hip, leg, phase, method):
    """Every block of the end state and of the motor_quad quadrature (motor power and
    electrical loss rates, integrated on the same steps) against central FD."""
    model, system, x0, p = setup(hip, leg, phase)
    system = replace(system, quad=kernels.motor_quad, nquad=4)
    nx = model.nx
    h, t0 = 0.3, 0.2
    kw = {"n_steps": 12} if method == "rk4" else {"rtol": 1e-8, "atol": 1e-10}
    r = integrate_interval(system, x0, U0, U1, p, h, t0, method=method, **kw)
    frozen = kw if method == "rk4" else {"grid": r.s_steps}

    def end_state(z):
        rr = integrate_interval(system, z[:nx], z[nx:nx + 2], z[nx + 2:nx + 4],
                                z[nx + 4:nx + 10], z[-2], z[-1], method=method,
                                sensitivities=False, **frozen)
        return np.concatenate([rr.x, rr.q])

    fd = central_fd(end_state, np.concatenate([x0, U0, U1, p, [h, t0]]))
    assert np.abs(r.q).max() > 1e-3
    for what, jac, ref in (("x", r.jac, fd[:nx]), ("q", r.jac_q, fd[nx:])):
        scale = max(1.0, np.abs(ref).max())
        for name, cols in r.columns.items():
            err = np.abs(jac[:, cols] - ref[:, cols]).max()
            assert err <= 1e-6 * scale, f"d {what} / d {name}: {err:.2e}"


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
def test_touchdown_saltation_matches_fd_of_hybrid_map(hip, leg):
    """Monoped touchdown sensitivities (impact map, model.md 3) match FD of the hybrid map."""
    model = Monoped(hip, leg)
    p = model.parameter_vector()
    nx = model.nx
    descent, stance, _ = stride_phases(model)
    phases = [descent, replace(stance, guard=None)]  # stance runs on to t_final
    controls = [ControlGrid([0.0, 0.2, 0.4], [U0, U1, U0]), None]
    x0 = touchdown_state(model, height=0.05)
    kw = {"method": "rk4", "n_steps": 10, "max_step": 0.02, "t_final": 0.45,
          "max_phase_duration": 1.0}

    def hybrid_map(z):
        rr = simulate(phases, z[:nx], z[nx:], controls=controls, sensitivities=False, **kw)
        assert rr.status == 1 and len(rr.t_events) == 1
        return rr.x1

    r = simulate(phases, x0, p, controls=controls, **kw)
    assert 0.0 < r.t_events[0] < 0.2
    J = np.hstack([r.x1_dx0, r.x1_dp])
    fd = central_fd(hybrid_map, np.concatenate([x0, p]))
    scale = max(1.0, np.abs(fd).max())
    assert np.abs(J - fd).max() <= 1e-6 * scale
    assert r.saltation[0].shape == (nx, nx)


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
def test_touchdown_stance_liftoff_run(hip, leg):
    """flight -> touchdown (impact) -> stance -> liftoff (lambda_y = 0, direction -1) ->
    flight: the liftoff is located on the normal force to 1e-10, and the derivative of the
    whole run through both events equals FD of the simulator."""
    model = Monoped(hip, leg)
    p = model.parameter_vector()
    nx, nq = model.nx, model.nq
    descent, stance, ascent = stride_phases(model)
    phases = [descent, stance, replace(ascent, guard=None)]  # ascent runs to its grid's end
    # the leg motor pushes off, so every configuration lifts off
    controls = [None, ControlGrid([0, 0.2, 0.4], [[0.0, 0.0], [0.0, 1.0], [0.0, 1.0]]),
                ControlGrid.constant([0.0, 0.0], 0.1)]
    x0 = touchdown_state(model, height=0.05)
    kw = {"method": "rk4", "n_steps": 4, "max_step": 0.02, "max_phase_duration": 3.0}

    def run_map(z):
        rr = simulate(phases, z[:nx], z[nx:], controls=controls, sensitivities=False, **kw)
        assert rr.success and len(rr.t_events) == 2
        return np.concatenate([rr.x1, [rr.t1]])

    r = simulate(phases, x0, p, controls=controls, **kw)
    assert r.success and [ph.name for ph in r.phases] == list(PHASE_NAMES)
    stance_end = r.phases[1].x1
    _, lam = model.stance_acceleration(stance_end[:nq], stance_end[nq:],
                                       controls[1].values[-1], p)
    assert abs(lam[1]) < 1e-10
    J = np.vstack([np.hstack([r.x1_dx0, r.x1_dp]), np.concatenate([r.t1_dx0, r.t1_dp])])
    fd = central_fd(run_map, np.concatenate([x0, p]))
    assert np.abs(J - fd).max() <= 1e-6 * max(1.0, np.abs(fd).max())

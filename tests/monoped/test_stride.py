"""One simulated stride (monoped/stride.py on shooting.simulate): events and energy balance.

MODEL.md sections 3-4: descent flight ends where the foot height y_f - r_foot crosses zero
downward (plastic impact), stance ends where lambda_y crosses zero downward, ascent ends at
the apex (main body ydot = 0). Over any stride the total energy changes by the motor work
minus the damping losses minus the collision loss.
"""

import numpy as np
import pytest
from numba import njit

from monoped import Monoped
from monoped import kernels as kn
from monoped.stride import PHASE_NAMES, simulate_stride
from shooting import ControlGrid


@njit(cache=True)
def power_balance_quad(t, x, u, p, data, out, jac, want_jac):
    """[motor power P_a + P_l, damping power hip + leg]: the rates of the energy balance."""
    motor = np.empty(4)
    loss = np.empty(4)
    scratch = np.empty((4, jac.shape[1]))
    kn.motor_quad(t, x, u, p, data, motor, scratch, False)
    kn.loss_quad(t, x, u, p, data, loss, scratch, False)
    out[0] = motor[0] + motor[1]
    out[1] = loss[0] + loss[1]


def apex_state(model: Monoped, height: float = 1.1, speed: float = 0.3) -> np.ndarray:
    q = np.zeros(model.nq)
    q[1], q[3], q[4] = height, 0.08, 1.0  # foot ahead, leg at rest length
    qd = np.zeros(model.nq)
    qd[0] = speed
    return np.concatenate([q, qd])


@pytest.mark.parametrize(("hip", "leg"), [("PEA", "PEA"), ("PEA", "SEA"), ("SEA", "PEA"),
                                          ("SEA", "SEA")])
def test_stride_events_and_energy_balance(hip, leg):
    """A stride's work balances damping, collision and energy change to 1e-8 (model.md 4)."""
    model = Monoped(hip, leg)
    # Open loop, a SEA motor is a free mode: a slow (heavy) series motor holds its spring,
    # while a parallel motor must be fast (light), or its reflected inertia stalls the joint.
    ubar = {"SEA": 0.1, "PEA": 2.0}
    p = model.parameter_vector({"k_l": 30.0, "k_alpha": 20.0, "ubar_alpha": ubar[hip],
                                "ubar_l": ubar[leg]})
    # a push of the leg motor in stance, a swing torque in flight
    controls = [ControlGrid([0.0, 0.3], [[0.02, 0.0], [-0.02, 0.0]]),
                ControlGrid([0.0, 0.15, 0.3], [[0.0, 0.0], [0.0, 0.2], [0.0, 0.0]]),
                ControlGrid.constant([0.01, 0.0], 0.3)]
    x0 = apex_state(model)
    r = simulate_stride(model, x0, p, controls=controls, quad=power_balance_quad, nquad=2,
                        rtol=1e-11, atol=1e-12, max_phase_duration=3.0, sensitivities=False)
    assert r.success, r.message
    assert [ph.name for ph in r.phases] == list(PHASE_NAMES)
    assert len(r.t_events) == 3 and np.all(np.diff(r.t_events) > 0)
    nq = model.nq

    # touchdown: the foot is on the ground, within the event tolerance
    foot = model.foot_position(r.x_minus[0][:nq])
    assert abs(foot[1] - model.fixed.r_foot) < 1e-10
    # liftoff: the normal force has reached zero
    stance = r.phases[1]
    _, lam = model.stance_acceleration(stance.x1[:nq], stance.x1[nq:],
                                       controls[1].values[-1], p)
    assert abs(lam[1]) < 1e-9
    # apex: the main body's vertical velocity is zero
    assert abs(r.x1[nq + 1]) < 1e-10

    # energy balance: E1 - E0 = motor work - damping - collision loss
    _, collision = model.impact(r.x_minus[0][:nq], r.x_minus[0][nq:], p)
    motor_work = sum(ph.q[0] for ph in r.phases)
    damping = sum(ph.q[1] for ph in r.phases)
    e0 = model.energy(x0[:nq], x0[nq:], p)
    e1 = model.energy(r.x1[:nq], r.x1[nq:], p)
    assert collision > 0.0 and damping > 0.0
    assert e1 - e0 == pytest.approx(motor_work - damping - collision, abs=1e-8)

"""The OCP machinery (shooting.ocp / transcription / solve / certificate) on problems whose
optimum is known in closed form, each asserting the optimum itself, not only convergence.

Double integrator s'' = u (x = [s, v]):
* rest-to-rest over T = 1 to distance d, min int u^2: u*(t) = 6 d (1 - 2 t) and
  J* = 12 d^2; continuous piecewise-linear controls contain u* and RK4 integrates the
  cubic states exactly, so the NLP optimum is the analytic one to round-off;
* free final time, min T + int u^2: J(T) = T + 12 d^2 / T^3, so T* = (36 d^2)^(1/4);
* two phases linked by a collision jump v+ = r v- at the switching surface s = d1 (both
  durations free, controls discontinuous at the switch), min int (1 + u^2): per phase
  the cost between boundary states has a closed form, and minimizing their sum over the
  switching velocity and both durations (scipy) gives the reference optimum;
* periodic up to a shift: a cart with linear drag, v' = u - c v, x(T) = x(0) + (V T, 0),
  periodic controls; by Cauchy-Schwarz int u^2 >= (int u)^2 / T = c^2 V^2 T, attained by
  the constant u = c V.

Each is solved on both transcriptions, lifted and condensed (shooting.condensing): the
same optimum.
"""

import numpy as np
import pytest
from scipy.optimize import minimize

from shooting import OdeSystem
from shooting.certificate import certify
from shooting.condensing import transcribe
from shooting.events import Guard, Jump
from shooting.examples import (
    effort_quad,
    linear_data,
    linear_rhs,
    position_guard,
    time_effort_quad,
    velocity_scaling_jump,
)
from shooting.guess import Guess
from shooting.layout import ShootingOptions
from shooting.ocp import Ocp, OcpPhase
from shooting.solve import SolverOptions, solve

TIGHT = SolverOptions(tolerance=1e-11, constraint_tolerance=1e-11)
TRANSCRIPTIONS = pytest.mark.parametrize("transcription", ["lifted", "condensed"])


def shooting_nlp(ocp, transcription, method="rk4", n_steps=4):
    return transcribe(ocp, ShootingOptions(method, n_steps, transcription=transcription))


def double_integrator(npar: int = 0, drag: float = 0.0) -> OdeSystem:
    data = linear_data(np.array([[0.0, 1.0], [0.0, -drag]]), np.array([[0.0], [1.0]]),
                       np.zeros((2, npar)), np.zeros(2))
    return OdeSystem(linear_rhs, 2, 1, data=data)


def zero_guess(intervals, durations, npar=0):
    return Guess([np.zeros((n + 1, 2)) for n in intervals],
                 [np.zeros((n + 1, 1)) for n in intervals], np.zeros(npar), durations)


def transfer_cost(s0, v0, s1, v1, T):
    """min int_0^T u^2 for s'' = u from (s0, v0) to (s1, v1) (closed form)."""
    ds = s1 - s0
    return 4 * (v0**2 + v0 * v1 + v1**2) / T - 12 * ds * (v0 + v1) / T**2 + 12 * ds**2 / T**3


@TRANSCRIPTIONS
@pytest.mark.parametrize("intervals", [1, 7])
def test_rest_to_rest_min_energy_is_analytic(intervals, transcription):
    """Rest-to-rest min int u^2: J* = 12 d^2 and u* = 6 d (1 - 2 t), certified."""
    d = 1.5
    phase = OcpPhase("move", double_integrator(), intervals, (1.0, 1.0),
                     initial_lower=[0, 0], initial_upper=[0, 0], final_lower=[d, 0],
                     final_upper=[d, 0], lagrange=effort_quad)
    nlp = shooting_nlp(Ocp([phase], nu=1, np=0), transcription, "rk4", 3)
    r = solve(nlp, zero_guess([intervals], [1.0]), TIGHT)
    assert r.success, r.message
    assert r.objective == pytest.approx(12 * d**2, rel=1e-10)
    t = np.linspace(0.0, 1.0, intervals + 1)
    np.testing.assert_allclose(r.solution.controls[0][:, 0], 6 * d * (1 - 2 * t), atol=1e-7)
    cert = certify(nlp, r.solution)
    assert cert.success, cert.reasons


@TRANSCRIPTIONS
def test_free_final_time_is_analytic(transcription):
    """Free final time, min T + int u^2: T* = (36 d^2)^(1/4) and its J*."""
    d = 1.5
    phase = OcpPhase("move", double_integrator(), 10, (0.1, 10.0), initial_lower=[0, 0],
                     initial_upper=[0, 0], final_lower=[d, 0], final_upper=[d, 0],
                     lagrange=time_effort_quad)
    nlp = shooting_nlp(Ocp([phase], nu=1, np=0), transcription)
    r = solve(nlp, zero_guess([10], [1.0]), TIGHT)
    assert r.success, r.message
    T_star = (36 * d**2) ** 0.25
    assert r.solution.durations[0] == pytest.approx(T_star, rel=1e-8)
    assert r.objective == pytest.approx(T_star + 12 * d**2 / T_star**3, rel=1e-10)


@TRANSCRIPTIONS
def test_two_phases_with_a_jump_match_the_reference_optimum(transcription):
    """Two phases linked by a collision jump reach the closed-form per-phase optimum."""
    d1, d, ratio = 0.6, 1.5, 0.5
    sys_ = double_integrator(npar=2)
    hit = Guard(position_guard, direction=1, name="reach d1")
    a = OcpPhase("approach", sys_, 8, (0.05, 10.0), initial_lower=[0, 0],
                 initial_upper=[0, 0], lagrange=time_effort_quad, guard=hit,
                 jump=Jump(velocity_scaling_jump, name="collision"))
    b = OcpPhase("leave", sys_, 8, (0.05, 10.0), final_lower=[d, 0], final_upper=[d, 0],
                 lagrange=time_effort_quad)
    ocp = Ocp([a, b], nu=1, np=2, parameter_lower=[d1, ratio], parameter_upper=[d1, ratio],
              continuous_controls=False)
    nlp = shooting_nlp(ocp, transcription)
    guess = zero_guess([8, 8], [1.0, 1.0], 2)
    guess.parameters[:] = [d1, ratio]
    r = solve(nlp, guess, TIGHT)
    assert r.success, r.message

    def total(z):
        T1, T2, v1 = z
        return T1 + T2 + transfer_cost(0, 0, d1, v1, T1) + \
            transfer_cost(d1, ratio * v1, d, 0, T2)

    ref = minimize(total, [1.0, 1.0, 1.0], method="Nelder-Mead",
                   options={"xatol": 1e-12, "fatol": 1e-14, "maxiter": 20000})
    assert r.objective == pytest.approx(ref.fun, rel=1e-8)
    np.testing.assert_allclose(r.solution.durations, ref.x[:2], rtol=1e-5)
    assert r.solution.states[0][-1, 1] == pytest.approx(ref.x[2], rel=1e-5)
    cert = certify(nlp, r.solution)
    assert cert.success, cert.reasons


@TRANSCRIPTIONS
def test_periodic_with_a_shift_is_analytic(transcription):
    """Periodic cruise with shift V against drag c: J* = c^2 V^2 T, u* = c V."""
    c, V, T = 0.7, 1.3, 2.0
    phase = OcpPhase("cruise", double_integrator(drag=c), 6, (T, T), initial_lower=[0, -np.inf],
                     initial_upper=[0, np.inf], lagrange=effort_quad)
    ocp = Ocp([phase], nu=1, np=0, periodic=True, periodic_shift=[V, 0.0],
              periodic_controls=True)
    nlp = shooting_nlp(ocp, transcription, "rk4", 8)
    r = solve(nlp, zero_guess([6], [T]), TIGHT)
    assert r.success, r.message
    assert r.objective == pytest.approx(c**2 * V**2 * T, rel=1e-9)
    np.testing.assert_allclose(r.solution.controls[0][:, 0], c * V, atol=1e-6)
    np.testing.assert_allclose(r.solution.states[0][:, 1], V, atol=1e-6)

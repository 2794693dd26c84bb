"""Terminal (Mayer) costs, terminal constraints, ``sense="maximize"`` and ``minimum_time``
(shooting.ocp.Ocp) on problems with a closed-form optimum, and their exact derivatives
(gradient, constraint Jacobian, block Hessian of the Lagrangian) against finite
differences.

Double integrator s'' = u (x = [s, v]) from rest at s = 0:

* T = 1, maximize s(1) - int u^2 (final state free): the costate gives u*(t) = (1 - t) / 2,
  s(1) = 1/6, int u^2 = 1/12, J* = 1/12; u* is linear, so continuous piecewise-linear
  controls contain it and RK4 integrates the cubic states exactly (the NLP optimum is the
  analytic one to round-off). Minimizing -s(1) + int u^2 gives J* = -1/12 and the same u*.
* minimum time to s(T) = d with |u| <= 1 and v(T) free (a terminal constraint at the phase
  end): u* = 1 throughout, T* = sqrt(2 d).
* rest-to-rest to d, min T + int u^2 (``minimum_time`` beside a Lagrange term):
  J(T) = T + 12 d^2 / T^3, T* = (36 d^2)^(1/4), J* = 4 T* / 3.
"""

import numpy as np
import pytest
from finite_differences import central_fd
from numba import njit

from shooting import OdeSystem
from shooting.certificate import certify
from shooting.condensing import transcribe
from shooting.examples import effort_quad, linear_data, linear_rhs, position_guard
from shooting.guess import Guess
from shooting.hessian import BlockHessian
from shooting.layout import ShootingOptions
from shooting.ocp import Ocp, OcpPhase, PointConstraint, TerminalCost
from shooting.solve import SolverOptions, solve
from shooting.transcription import MultipleShooting

TIGHT = SolverOptions(tolerance=1e-11, constraint_tolerance=1e-11)
TRANSCRIPTIONS = pytest.mark.parametrize("transcription", ["lifted", "condensed"])


@njit(cache=True)
def final_position(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """phi = s (the first state)."""
    out[0] = x[0]
    if want_jac:
        jac[:, :] = 0.0
        jac[0, 0] = 1.0


@njit(cache=True)
def curved_terminal(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """phi = s v^2 + sin(t) u0 + p0 s t: curvature in every column, for the Hessian."""
    out[0] = x[0] * x[1] ** 2 + np.sin(t) * u[0] + p[0] * x[0] * t
    if want_jac:
        jac[:, :] = 0.0
        nx = x.shape[0]
        jac[0, 0] = x[1] ** 2 + p[0] * t
        jac[0, 1] = 2.0 * x[0] * x[1]
        jac[0, nx] = np.sin(t)
        jac[0, nx + u.shape[0]] = x[0] * t
        jac[0, -1] = np.cos(t) * u[0] + p[0] * x[0]


def double_integrator(npar: int = 0) -> OdeSystem:
    data = linear_data(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]),
                       np.zeros((2, npar)), np.zeros(2))
    return OdeSystem(linear_rhs, 2, 1, data=data)


def zero_guess(intervals, durations, npar=0, u=0.0):
    return Guess([np.zeros((n + 1, 2)) for n in intervals],
                 [np.full((n + 1, 1), u) for n in intervals], np.zeros(npar), durations)


def nlp_of(ocp, transcription="lifted"):
    return transcribe(ocp, ShootingOptions("rk4", 3, transcription=transcription))


def mayer_ocp(sense: str, intervals: int) -> Ocp:
    sign = 1.0 if sense == "maximize" else -1.0      # maximize s - int u^2, or its negative
    phase = OcpPhase("move", double_integrator(), intervals, (1.0, 1.0),
                     initial_lower=[0, 0], initial_upper=[0, 0], lagrange=effort_quad)
    return Ocp([phase], nu=1, np=0, objective_weight=-sign, sense=sense,
               terminal=[TerminalCost("move", final_position, weight=sign, name="s(T)")])


@TRANSCRIPTIONS
@pytest.mark.parametrize("sense", ["maximize", "minimize"])
@pytest.mark.parametrize("hessian", ["exact", "limited-memory"])
def test_terminal_cost_and_sense_give_the_analytic_optimum(sense, hessian, transcription):
    """A terminal cost, minimized or maximized, reaches the analytic optimum J = +-1/12."""
    nlp = nlp_of(mayer_ocp(sense, 5), transcription)
    opts = SolverOptions(tolerance=1e-11, constraint_tolerance=1e-11,
                         hessian_approximation=hessian)
    r = solve(nlp, zero_guess([5], [1.0]), opts)
    assert r.success, r.message
    # the reported objective is J in the Ocp's own sense
    assert r.objective == pytest.approx(1 / 12 if sense == "maximize" else -1 / 12,
                                        rel=1e-9)
    t = np.linspace(0.0, 1.0, 6)
    np.testing.assert_allclose(r.solution.controls[0][:, 0], (1 - t) / 2, atol=1e-7)
    assert r.solution.states[0][-1, 0] == pytest.approx(1 / 6, rel=1e-9)
    assert certify(nlp, r.solution).success


@TRANSCRIPTIONS
def test_minimum_time_with_a_terminal_constraint_is_analytic(transcription):
    """Minimum time from rest to s(T) = d under |u| <= 1 is T* = sqrt(2 d) with u = 1."""
    d = 2.0
    phase = OcpPhase("go", double_integrator(npar=1), 4, (0.1, 10.0),
                     initial_lower=[0, 0], initial_upper=[0, 0])
    # the terminal constraint s(T) - p0 = 0 at the phase end (node -1), p0 fixed to d
    reach = PointConstraint("go", position_guard, 1, node=-1, name="reach")
    ocp = Ocp([phase], nu=1, np=1, parameter_lower=[d], parameter_upper=[d],
              control_lower=-1.0, control_upper=1.0, point=[reach], minimum_time=True)
    nlp = nlp_of(ocp, transcription)
    r = solve(nlp, Guess([np.zeros((5, 2))], [np.full((5, 1), 0.5)], np.array([d]),
                         np.array([3.0])), TIGHT)
    assert r.success, r.message
    assert r.objective == pytest.approx(np.sqrt(2 * d), rel=1e-8)
    assert r.solution.durations[0] == pytest.approx(np.sqrt(2 * d), rel=1e-8)
    np.testing.assert_allclose(r.solution.controls[0][:, 0], 1.0, atol=1e-7)


@TRANSCRIPTIONS
def test_minimum_time_beside_a_lagrange_term_is_the_time_effort_optimum(transcription):
    """minimum_time beside int u^2 gives T* = (36 d^2)^(1/4)."""
    d = 1.5
    phase = OcpPhase("move", double_integrator(), 3, (0.5, 5.0), initial_lower=[0, 0],
                     initial_upper=[0, 0], final_lower=[d, 0], final_upper=[d, 0],
                     lagrange=effort_quad)
    nlp = nlp_of(Ocp([phase], nu=1, np=0, minimum_time=True), transcription)
    r = solve(nlp, zero_guess([3], [1.0]), TIGHT)
    assert r.success, r.message
    T_star = (36 * d**2) ** 0.25
    assert r.solution.durations[0] == pytest.approx(T_star, rel=1e-7)
    assert r.objective == pytest.approx(4 * T_star / 3, rel=1e-9)


def two_phase_ocp(sense: str, per_duration: bool) -> Ocp:
    """Two free-duration phases, terminal costs on both phase ends and at an interior
    node, a free parameter: every column of the derivatives is exercised."""
    sys = double_integrator(npar=1)
    a = OcpPhase("a", sys, 3, (0.2, 2.0), lagrange=effort_quad)
    b = OcpPhase("b", sys, 2, (0.2, 2.0), lagrange=effort_quad)
    terms = [TerminalCost("a", curved_terminal, weight=0.7, name="end a"),
             TerminalCost("b", curved_terminal, node=1, weight=-0.4, name="inside b"),
             TerminalCost("b", final_position, weight=1.3, name="end b")]
    return Ocp([a, b], nu=1, np=1, terminal=terms, sense=sense, per_duration=per_duration,
               objective_weight=0.9, minimum_time=True)


def random_point(nlp: MultipleShooting, seed: int) -> np.ndarray:
    w = np.random.default_rng(seed).uniform(-1.0, 1.0, nlp.n)
    w[nlp.tcols] = [0.6, 0.9]
    return w


@pytest.mark.parametrize("sense", ["minimize", "maximize"])
@pytest.mark.parametrize("per_duration", [False, True])
def test_terminal_gradient_and_hessian_match_finite_differences(sense, per_duration):
    """Terminal costs' gradient and Hessian match central FD, either sense."""
    nlp = MultipleShooting(two_phase_ocp(sense, per_duration), ShootingOptions("rk4", 3))
    w = random_point(nlp, 3)
    grad = nlp.evaluate(w).grad
    fd = central_fd(lambda z: np.array(nlp.evaluate(z, False).f), w)
    np.testing.assert_allclose(grad, fd, atol=1e-7 * max(1.0, np.abs(fd).max()))
    lam = np.random.default_rng(4).normal(size=nlp.m)
    sigma = 0.8

    def lagrangian_gradient(z):
        ev = nlp.evaluate(z)
        jt = np.zeros(nlp.n)
        rows, cols = nlp.jacobian_structure()
        np.add.at(jt, cols, ev.jac * lam[rows])
        return sigma * ev.grad + jt

    hb = BlockHessian(nlp)
    H = np.zeros((nlp.n, nlp.n))
    np.add.at(H, (hb.rows, hb.cols), hb.values(w, lam, sigma))
    H = H + np.tril(H, -1).T
    ref = central_fd(lagrangian_gradient, w, rel=1e-5)
    ref = 0.5 * (ref + ref.T)
    np.testing.assert_allclose(H, ref, atol=2e-5 * np.abs(ref).max())


def test_maximize_is_minimize_of_the_negative():
    """The NLP of ``sense="maximize"`` is that of minimize with every weight negated."""
    base = two_phase_ocp("minimize", False)
    neg = Ocp(base.phases, nu=1, np=1, objective_weight=-0.9, sense="maximize",
              terminal=[TerminalCost(t.phase, t.kernel, t.node, -t.weight)
                        for t in base.terminal])
    # minimum_time has no weight: compare without it
    pos = Ocp(base.phases, nu=1, np=1, objective_weight=0.9, terminal=base.terminal)
    a, b = (MultipleShooting(o, ShootingOptions("rk4", 3)) for o in (pos, neg))
    w = random_point(a, 5)
    ea, eb = a.evaluate(w), b.evaluate(w)
    assert eb.f == pytest.approx(ea.f, rel=1e-14)
    np.testing.assert_allclose(eb.grad, ea.grad, rtol=1e-13, atol=1e-14)


def test_a_lagrange_only_ocp_keeps_its_objective_path():
    """A Lagrange-only OCP is flagged so; bad sense, phase or node is refused."""
    ocp = Ocp([OcpPhase("move", double_integrator(), 2, (1.0, 1.0), lagrange=effort_quad)],
              nu=1, np=0)
    assert ocp.lagrange_only
    assert not Ocp(ocp.phases, nu=1, np=0, sense="maximize").lagrange_only
    with pytest.raises(ValueError, match="sense"):
        Ocp(ocp.phases, nu=1, np=0, sense="max")
    with pytest.raises(ValueError, match="no phase 'nowhere'"):
        Ocp(ocp.phases, nu=1, np=0, terminal=[TerminalCost("nowhere", final_position)])
    with pytest.raises(ValueError, match="node 7"):
        MultipleShooting(Ocp(ocp.phases, nu=1, np=0,
                             terminal=[TerminalCost("move", final_position, node=7)]))

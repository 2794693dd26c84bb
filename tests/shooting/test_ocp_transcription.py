"""The multiple-shooting NLP itself (shooting.transcription): exact derivatives, a fixed
sparsity pattern, robust evaluation, and a certificate that catches what nodes miss.

* The Jacobian of all constraint families (matching through a non-autonomous, parameter-
  dependent ODE; a parameter- and time-dependent jump; switching; path constraints at
  nodes and on the integrator's steps with a tau-dependent bound; a point constraint;
  periodicity with a shift d T) and the gradient of a per-duration objective equal central
  finite differences of the constraint and objective values.
* The COO pattern has no duplicate entry and never changes; every row has an entry.
* An integration that fails (finite escape time) raises EvaluationError, which the Ipopt
  adapter hands on as a failed evaluation (cyipopt.CyIpoptEvaluationError), never NaN.
* A trajectory that meets a constraint at every node but violates it between nodes fails
  its certificate, with the reason.
"""

import cyipopt
import numpy as np
import pytest
from finite_differences import central_fd
from numba import njit

from shooting import OdeSystem
from shooting.certificate import certify
from shooting.events import Guard, Jump
from shooting.examples import (
    effort_quad,
    pendulum_quad,
    pendulum_rhs,
    position_guard,
    riccati_rhs,
    time_effort_quad,
    velocity_scaling_jump,
)
from shooting.guess import Guess, Multipliers
from shooting.layout import ShootingOptions
from shooting.ocp import Ocp, OcpPhase, PathConstraint, PointConstraint
from shooting.solve import IpoptProblem, SolverOptions, solve
from shooting.transcription import EvaluationError, MultipleShooting


@njit(cache=True)
def position_guard_free(t, x, u, p, data, out, jac, want_jac):
    out[0] = x[0]
    if want_jac:
        jac[:, :] = 0.0
        jac[0, 0] = 1.0


def rich_nlp(method="rk4", n_steps=3, path_samples=None, path_stride=None):
    pend = OdeSystem(pendulum_rhs, 2, 1, data=np.array([0.4]))
    taper = PathConstraint(pendulum_quad, 2, lower=lambda tau: np.array([-1.0 + tau, -2.0]),
                           upper=5.0, nodes=[0, 2, -1], steps=True, name="quad")
    a = OcpPhase("a", pend, 4, (0.1, 3.0), path=[taper], lagrange=time_effort_quad,
                 guard=Guard(position_guard, -1, name="g"), jump=Jump(velocity_scaling_jump))
    b = OcpPhase("b", pend, 3, (0.1, 3.0), path=[PathConstraint(pendulum_quad, 2, rows=[1],
                                                                steps=True, name="q1")],
                 lagrange=effort_quad)
    ocp = Ocp([a, b], nu=1, np=3, periodic=True, periodic_shift=[0.3, -0.2],
              periodic_controls=True, per_duration=True, objective_weight=1.7,
              point=[PointConstraint("b", pendulum_quad, 2, node=1, lower=-1, upper=1)])
    return MultipleShooting(ocp, ShootingOptions(method, n_steps, path_samples=path_samples,
                                                 path_stride=path_stride))


@pytest.mark.parametrize("method,n_steps,samples,stride",
                         [("rk4", 3, None, None), ("dopri5", 2, None, None), ("rk4", 7, 2, None),
                          ("rk4", ((3, 7, 4, 5), 4), 2, 2)])
def test_jacobian_and_gradient_match_finite_differences(method, n_steps, samples, stride):
    """Every constraint family's Jacobian and the gradient match central differences."""
    nlp = rich_nlp(method, n_steps, samples, stride)
    rng = np.random.default_rng(3)
    w = rng.uniform(-0.5, 0.5, nlp.n)
    w[nlp.pcols] = [1.2, 0.3, 0.8]
    w[nlp.tcols] = [0.7, 0.5]
    ev = nlp.evaluate(w)
    rows, cols = nlp.jacobian_structure()
    J = np.zeros((nlp.m, nlp.n))
    J[rows, cols] = ev.jac
    fd = central_fd(lambda z: nlp.evaluate(z, derivatives=False).g, w)
    assert np.abs(J - fd).max() <= 1e-7 * max(1.0, np.abs(fd).max())
    fd_f = central_fd(lambda z: np.array([nlp.evaluate(z, derivatives=False).f]), w)[0]
    np.testing.assert_allclose(ev.grad, fd_f, rtol=1e-7, atol=1e-8)


def steps_of(nlp, phase=0):
    sm = nlp.layouts[phase].samples
    return [sm.step[sm.interval == k].tolist() for k in range(nlp.layouts[phase].N)]


def test_constraint_samples_are_independent_of_the_integration_steps():
    """With path_samples, refining the integration adds no constraint: the samples stay
    evenly spread among the steps, and keep their names (multipliers carry over); with a
    path_stride, at least one every stride steps; every step without either."""
    coarse, fine = rich_nlp("rk4", 4, 3), rich_nlp("rk4", 13, 3)
    assert coarse.m == fine.m and coarse.row_names == fine.row_names
    assert rich_nlp("rk4", 13).m > fine.m                  # every step: 12 per interval
    assert steps_of(coarse) == [[1, 2, 3]] * 4
    assert steps_of(fine) == [[3, 6, 10]] * 4
    assert steps_of(rich_nlp("rk4", 13)) == [list(range(1, 13))] * 4
    # fewer interior steps than samples: every interior step, none twice
    assert steps_of(rich_nlp("rk4", 3, 5)) == [[1, 2]] * 4
    # steps per interval: the same samples, each at its own interval's steps
    mixed = rich_nlp("rk4", ((4, 8, 13, 4), 5), 3)
    assert mixed.m == coarse.m and mixed.row_names == coarse.row_names
    assert steps_of(mixed) == [[1, 2, 3], [2, 4, 6], [3, 6, 10], [1, 2, 3]]
    # a stride of 4: a 13-step interval gets 3 samples, a 17-step one 4, 4 steps 3 (the floor)
    strided = MultipleShooting(rich_nlp().ocp, ShootingOptions(
        "rk4", ((4, 17, 13, 4), 5), path_samples=3, path_stride=4))
    assert steps_of(strided) == [[1, 2, 3], [3, 7, 10, 14], [3, 6, 10], [1, 2, 3]]


def test_pattern_is_fixed_and_complete():
    """The Jacobian pattern is fixed, duplicate-free and covers every row; rows are named."""
    nlp = rich_nlp()
    rows, cols = nlp.jacobian_structure()
    assert rows.shape == cols.shape == (nlp.nnz,)
    assert len(set(zip(rows.tolist(), cols.tolist(), strict=True))) == nlp.nnz
    assert set(rows.tolist()) == set(range(nlp.m))
    assert rows.max() < nlp.m and cols.max() < nlp.n
    rows2, cols2 = nlp.jacobian_structure()
    np.testing.assert_array_equal(rows, rows2)
    assert len(nlp.row_names) == nlp.m


def riccati_nlp():
    sys_ = OdeSystem(riccati_rhs, 1, 1)
    ph = OcpPhase("escape", sys_, 4, (1.0, 1.0), initial_lower=[0.0], initial_upper=[2.0],
                  final_lower=[5.0], lagrange=effort_quad)
    return MultipleShooting(Ocp([ph], nu=1, np=0))


def test_failed_integration_is_a_failed_evaluation():
    """An overflowing integration is a failed evaluation for Ipopt, never NaN or a crash."""
    nlp = riccati_nlp()
    # x' = x^2 from 1e160 overflows within the first step
    w = nlp.pack(Guess([np.full((5, 1), 1e160)], [np.zeros((5, 1))], [], [1.0]))
    with pytest.raises(EvaluationError):
        nlp.evaluate(w)
    adapter = IpoptProblem(nlp)
    with pytest.raises(cyipopt.CyIpoptEvaluationError):
        adapter.objective(w)
    with pytest.raises(cyipopt.CyIpoptEvaluationError):
        adapter.constraints(w)
    # an unevaluable initial guess is reported, not crashed on
    bad = Guess([np.array([[1.0], [1e160], [1.0], [1.0], [5.0]])], [np.zeros((5, 1))], [], [1.0])
    r = solve(nlp, bad)
    assert not r.success and "cannot be evaluated" in r.message
    # from an evaluable guess Ipopt reaches the optimum: zero effort, x(0) in [5/6, 1)
    # (x = x0 / (1 - x0 t) reaches 5 at t = 1 for x0 = 5/6)
    g = Guess([np.linspace(0.5, 5.0, 5)[:, None]], [np.zeros((5, 1))], [], [1.0])
    r = solve(nlp, g)
    assert r.success, r.message
    assert r.objective == pytest.approx(0.0, abs=1e-8)
    assert 5 / 6 - 1e-6 <= r.solution.states[0][0, 0] < 1.0


def test_certificate_catches_a_violation_between_nodes():
    """s'' = u from s(0) = 0 moving down (v(0) = -1) back to s(1) = 0, min int u^2, with
    s >= 0 imposed only at the three nodes: the optimum keeps the nodes on the floor and
    dips below it in between, which only the re-simulation sees."""
    from shooting.examples import linear_data, linear_rhs

    data = linear_data(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]),
                       np.zeros((2, 0)), np.zeros(2))
    sys_ = OdeSystem(linear_rhs, 2, 1, data=data)
    floor = PathConstraint(position_guard_free, 1, lower=0.0, name="floor")
    ph = OcpPhase("dip", sys_, 2, (1.0, 1.0), initial_lower=[0, -1.0], initial_upper=[0, -1.0],
                  final_lower=[0, -np.inf], final_upper=[0, np.inf], path=[floor],
                  lagrange=effort_quad)
    nlp = MultipleShooting(Ocp([ph], nu=1, np=0))
    r = solve(nlp, Guess([np.zeros((3, 2))], [np.zeros((3, 1))], [], [1.0]))
    assert r.success
    assert np.all(r.solution.states[0][:, 0] >= -1e-7)          # fine at the nodes
    cert = certify(nlp, r.solution)
    assert not cert.success
    assert not cert.checks["path_constraints"]["passed"]
    assert any("floor" in s for s in cert.reasons)


def test_a_section_guard_is_checked_at_the_phase_end_and_an_earlier_crossing_reported():
    """x' = u, x(0) = 0.5, u piecewise linear through -3, 0, 1 at t = 0, 0.5, 1: x falls
    through 0 at t = (3 - sqrt 3) / 6 and comes back to 0 at t = 1, where the phase ends.
    As an event, the guard x (downward) ends the re-simulated phase at the first crossing,
    and the certificate fails on the switching time; as a section, the phase runs for its
    duration, the guard is 0 at its end, and the earlier crossing is listed."""
    from shooting.examples import linear_data, linear_rhs

    data = linear_data(np.zeros((1, 1)), np.ones((1, 1)), np.zeros((1, 0)), np.zeros(1))
    sys_ = OdeSystem(linear_rhs, 1, 1, data=data)
    solution = Guess([np.array([[0.5], [-0.25], [0.0]])], [np.array([[-3.0], [0.0], [1.0]])],
                     [], [1.0])
    for section in (False, True):
        ph = OcpPhase("fall", sys_, 2, (1.0, 1.0), switching=False, section=section,
                      guard=Guard(position_guard_free, -1, name="floor"))
        cert = certify(MultipleShooting(Ocp([ph], nu=1, np=0)), solution)
        if not section:
            assert not cert.checks["switching_times"]["passed"]
            assert any("floor fired between nodes" in r for r in cert.reasons), cert.reasons
            continue
        assert cert.success, cert.reasons
        found = cert.checks["sections"]["per_phase"]["fall"]
        assert found["value"] <= 1e-9
        assert found["earlier_crossings"] == [pytest.approx((3 - np.sqrt(3)) / 6, abs=0.02)]


def test_multipliers_carry_over_to_a_finer_nlp():
    """A solution on 3 RK4 steps with path samples on 2 of them, carried to the NLP on 6
    steps sampled at every step (other rows): the rows of both NLPs other than the step
    samples keep their multipliers; Ipopt starts warm and converges to nearly the same
    objective in fewer iterations than a cold start from the same primal point, also with
    its barrier going on from where the solution's ended (what the homotopy's re-solve on
    more steps does)."""
    import dataclasses

    p = [1.2, 0.3, 0.8]

    def nlp_on(n_steps, samples):
        base = rich_nlp(n_steps=n_steps, path_samples=samples)
        ocp = dataclasses.replace(base.ocp, parameter_lower=p, parameter_upper=p, point=())
        return MultipleShooting(ocp, dataclasses.replace(base.options))

    coarse, fine = nlp_on(3, 2), nlp_on(6, None)
    assert fine.m != coarse.m
    guess = coarse.unpack(np.clip(np.zeros(coarse.n), coarse.lower, coarse.upper))
    guess.durations[:] = [0.7, 0.5]
    guess.parameters[:] = p
    first = solve(coarse, guess)
    assert first.success, first.message
    moved = fine.transfer(coarse, first.solution)
    assert moved.layout == fine.layout_key
    sampled = {fine.row_names[i] for rows, _, _ in fine.step_samples().values() for i in rows}
    shared = (set(coarse.row_names) & set(fine.row_names)) - sampled
    assert shared and sampled
    lam = dict(zip(fine.row_names, moved.multipliers.constraints, strict=True))
    old = dict(zip(coarse.row_names, first.solution.multipliers.constraints, strict=True))
    assert all(lam[name] == old[name] for name in shared)
    warm = solve(fine, moved)
    same_mu = solve(fine, moved, dataclasses.replace(
        SolverOptions(), warm_start_mu=moved.multipliers.mu))
    cold_guess = first.solution.copy()
    cold_guess.multipliers, cold_guess.layout = None, ""
    cold = solve(fine, cold_guess)
    assert warm.warm_start and warm.success and same_mu.success and cold.success
    assert same_mu.iterations <= warm.iterations < cold.iterations
    assert warm.objective == pytest.approx(cold.objective, rel=1e-6)
    assert same_mu.objective == pytest.approx(cold.objective, rel=1e-6)


def test_step_sample_multipliers_carry_over_by_position_and_spacing():
    """Sampled path-constraint multipliers are a multiplier density times the samples'
    spacing: carried to denser samples (7 steps, 2 samples per interval, to 12 steps at
    every step), a density linear in the position within the interval comes back at the
    new positions times the new spacing; rows of the same NLP carry over unchanged."""
    import dataclasses

    coarse, fine = rich_nlp(n_steps=7, path_samples=2), rich_nlp(n_steps=12)
    w = np.clip(np.zeros(coarse.n), coarse.lower, coarse.upper)
    sol = coarse.unpack(w)
    lam = np.linspace(-1.0, 2.0, coarse.m)
    slope = {}
    for key, (rows, pos, spacing) in coarse.step_samples().items():
        slope[key] = 1.0 + len(slope)
        lam[rows] = slope[key] * (0.5 + pos) * spacing
    sol.multipliers = Multipliers(lam, np.zeros(coarse.n), np.zeros(coarse.n), 1e-7)
    sol.layout = coarse.layout_key
    moved = fine.transfer(coarse, sol).multipliers
    checked = 0
    for key, (rows, pos, spacing) in fine.step_samples().items():
        old_pos = coarse.step_samples()[key][1]
        inside = (pos >= old_pos.min()) & (pos <= old_pos.max())
        np.testing.assert_allclose(moved.constraints[rows][inside],
                                   slope[key] * (0.5 + pos[inside]) * spacing, rtol=1e-12)
        checked += int(inside.sum())
        assert spacing < coarse.step_samples()[key][2]
    assert checked > 0
    assert moved.mu == 1e-7
    same = dataclasses.replace(coarse.options)
    again = MultipleShooting(coarse.ocp, same).transfer(coarse, sol).multipliers
    np.testing.assert_array_equal(again.constraints, lam)


def test_warm_start_survives_a_json_round_trip():
    """A solution written as JSON (as result.json holds it) and read back warm-starts the
    same NLP with its multipliers: Ipopt starts at the optimum and stops within a few
    iterations, at the same objective."""
    import dataclasses
    import json

    p = [1.2, 0.3, 0.8]
    ocp = dataclasses.replace(rich_nlp().ocp, parameter_lower=p, parameter_upper=p, point=())
    nlp = MultipleShooting(ocp)
    guess = nlp.unpack(np.clip(np.zeros(nlp.n), nlp.lower, nlp.upper))
    guess.durations[:] = [0.7, 0.5]
    guess.parameters[:] = p
    first = solve(nlp, guess)
    assert first.success, first.message
    names = [ph.name for ph in ocp.phases]
    back = Guess.from_dict(json.loads(json.dumps(first.solution.to_dict(names))), names)
    assert back.layout == nlp.layout_key
    again = solve(nlp, back)
    assert again.warm_start and again.success
    assert again.iterations <= 5 < first.iterations
    assert again.objective == pytest.approx(first.objective, rel=1e-7)

"""Adaptive refinement of the shooting grid (shooting.regrid, solve_ocp(refine_intervals=...))
on problems with switching controls and a known optimum, double integrator s'' = u:

* minimum time, rest to rest over d with |u| <= 1: bang-bang, u = +1 then -1, switching
  at T*/2, T* = 2 sqrt(d). A continuous piecewise-linear control ramps from +1 to -1
  across an interval, and T pays for the ramp (error ~ its length squared): a uniform
  grid needs ~800 intervals for 6 digits;
* a non-uniform grid on the rest-to-rest minimum-energy problem (u* = 6 d (1 - 2 t) is
  piecewise linear on any grid): the analytic optimum to round-off, with the exact
  Hessian, at nodes placed anywhere.
"""

import numpy as np
import pytest

from shooting import EXACT, OdeSystem, solve_ocp
from shooting.examples import effort_quad, linear_data, linear_rhs
from shooting.guess import Guess
from shooting.layout import ShootingOptions
from shooting.ocp import Ocp, OcpPhase
from shooting.regrid import on_grids
from shooting.solve import SolverOptions

TIGHT = SolverOptions(tolerance=1e-10, constraint_tolerance=1e-10)
RK4 = ShootingOptions("rk4", 2)   # exact for these piecewise-cubic states


def cart() -> OdeSystem:
    return OdeSystem(linear_rhs, 2, 1, data=linear_data(
        np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), np.zeros((2, 0)),
        np.zeros(2)))


def min_time(intervals: int, d: float = 1.0) -> Ocp:
    go = OcpPhase("go", cart(), intervals, (0.1, 10.0), initial_lower=[0, 0],
                  initial_upper=[0, 0], final_lower=[d, 0], final_upper=[d, 0])
    return Ocp([go], nu=1, np=0, control_lower=-1.0, control_upper=1.0, minimum_time=True)


def still(intervals: int, d: float = 1.0) -> Guess:
    tau = np.linspace(0.0, 1.0, intervals + 1)
    return Guess([np.stack([d * tau, np.zeros_like(tau)], axis=1)],
                 [np.zeros((intervals + 1, 1))], [], [2.5])


def uniform_error(intervals: int, t_star: float, **problem: float) -> float:
    r, c = solve_ocp(min_time(intervals, **problem), still(intervals), RK4, TIGHT)
    assert r.success and c.success
    return abs(r.objective - t_star)


def test_refined_grid_reaches_the_bang_bang_minimum_time_with_few_intervals():
    """From 4 uniform intervals to T* = 2 within 1e-7 in about 30 intervals, where the
    uniform grid of as many intervals is 1e4 times worse, and four times as many still
    1e3 times worse (uniform: ~800 intervals for 6 digits)."""
    t_star = 2.0
    r, cert = solve_ocp(min_time(4), still(4), RK4, TIGHT, refine_intervals=10,
                        discretization_tolerance=1e-7)
    assert r.success and cert.success, cert.reasons
    error = abs(r.objective - t_star)
    n = r.solution.intervals[0]
    assert error < 1e-7 and n <= 40, (error, n, r.rounds)
    assert r.rounds[0]["intervals"] == [4] and r.rounds[-1]["certified"]
    assert all(rd["reasons"]["control"] > 0 for rd in r.rounds[1:])
    assert "within the tolerance" in r.refinement
    # the estimate bounds the true error
    assert error <= r.discretization_error * abs(r.objective) + 1e-12
    # the nodes went where the control switches: around tau = 1/2, intervals of < 1e-3
    taus = r.solution.taus(0)
    k = int(np.searchsorted(taus, 0.5))
    assert taus[k] - taus[k - 1] < 1e-3 and np.diff(taus).max() >= 0.2
    assert uniform_error(n, t_star) > 1e4 * error
    assert uniform_error(4 * n, t_star) > 1e3 * error
    # the refined problem is at hand for a re-solve: on_grids(ocp, solution)
    again = on_grids(min_time(4), r.solution)
    assert again.phases[0].intervals == n and again.phases[0].grid is not None


def test_nonuniform_grid_gives_the_analytic_minimum_energy():
    """Rest to rest in T = 1, min int u^2: J* = 12 d^2, u* = 6 d (1 - 2 t) at every node
    of an arbitrary grid (exact Hessian)."""
    d = 1.5
    grid = [0.0, 0.05, 0.3, 0.35, 0.7, 1.0]
    move = OcpPhase("move", cart(), 5, (1.0, 1.0), initial_lower=[0, 0],
                    initial_upper=[0, 0], final_lower=[d, 0], final_upper=[d, 0],
                    lagrange=effort_quad, grid=grid)
    ocp = Ocp([move], nu=1, np=0)
    guess = Guess([np.zeros((6, 2))], [np.zeros((6, 1))], [], [1.0], grids=[grid])
    r, cert = solve_ocp(ocp, guess, RK4, EXACT)
    assert r.success and cert.success, cert.reasons
    assert r.objective == pytest.approx(12 * d**2, rel=1e-9)
    np.testing.assert_allclose(r.solution.controls[0][:, 0], 6 * d * (1 - 2 * np.array(grid)),
                               atol=1e-6)
    np.testing.assert_allclose(r.solution.node_times(0), grid)
    with pytest.raises(ValueError, match="node times differ"):
        solve_ocp(ocp, Guess([np.zeros((6, 2))], [np.zeros((6, 1))], [], [1.0]), RK4)


def test_a_path_constraint_whose_activity_changes_inside_an_interval_marks_it():
    """regrid's path criterion on a given motion (no solve): a speed limit 0.6 reached at
    nodes 2 and 3 of 5 intervals and left at nodes 1 and 4 marks exactly the intervals
    1 and 3, where its activity changes; a constant control marks nothing else; a speed
    over the limit at a node marks both intervals at it."""
    from shooting.examples import ball_ground_guard
    from shooting.ocp import PathConstraint
    from shooting.regrid import regrid
    from shooting.transcription import MultipleShooting

    # out = x[1] with its Jacobian: the example ball's height, here the cart's speed
    limit = PathConstraint(ball_ground_guard, 1, lower=-np.inf, upper=0.6, name="speed")
    go = OcpPhase("go", cart(), 5, (0.1, 10.0), path=(limit,))
    ocp = Ocp([go], nu=1, np=0, control_lower=-1.0, control_upper=1.0)
    nlp = MultipleShooting(ocp, RK4)
    v = np.array([0.0, 0.3, 0.6, 0.6, 0.3, 0.0])
    motion = Guess([np.stack([np.linspace(0, 1, 6), v], axis=1)], [np.zeros((6, 1))], [],
                   [2.0])
    r = regrid(nlp, motion)
    assert [s.tolist() for s in r.split] == [[1, 3]]
    assert r.reasons == {"control": 0, "bound": 0, "extremum": 0, "path": 2, "curvature": 0}
    assert r.intervals == (9,)
    v[4] = 0.7                                      # over the limit at node 4
    r = regrid(nlp, Guess([np.stack([np.linspace(0, 1, 6), v], axis=1)],
                          [np.zeros((6, 1))], [], [2.0]))
    assert [s.tolist() for s in r.split] == [[1, 3, 4]]

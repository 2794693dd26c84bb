"""Grid refinement and its error estimate (shooting.refinement) on problems whose
continuous-time optimum is known (tests/helpers/problems.py and the bang-bang minimum time of
test_regrid): the estimate of every accepted round bounds the true error, adaptive
refinement reaches 1e-4 in fewer intervals than a uniform grid, and an unrefined solve
says when its grid is too coarse.
"""

import math
import warnings

import numpy as np
import pytest
from problems import (
    brachistochrone,
    brachistochrone_guess,
    brachistochrone_optimum,
    hypersensitive,
    hypersensitive_guess,
    hypersensitive_optimum,
)
from test_regrid import RK4, TIGHT, min_time, still

from shooting import EXACT, ShootingOptions, solve_ocp
from shooting.refinement import DiscretizationWarning, error_estimate

RK8 = ShootingOptions("rk8", 4)
SOLVER = EXACT.__class__(hessian_approximation="exact", warm_start_mu=1e-6, tolerance=1e-10,
                         constraint_tolerance=1e-10)


def test_error_estimate_is_the_geometric_tail_of_the_last_change():
    """v_k - v_inf for v_k = 1 + 3^-k: the ratio 1/3 is observed, the tail is exact; one
    change alone counts as its own tail (r = 1/2); fewer than two values: no estimate."""
    v = [1.0 + 3.0**-k for k in range(5)]
    assert error_estimate(v) == pytest.approx(3.0**-4 / v[-1], rel=1e-12)
    assert error_estimate(v[:2]) == pytest.approx((v[0] - v[1]) / v[1], rel=1e-12)
    assert math.isinf(error_estimate(v[:1]))


def _honest(r, optimum):
    """Every accepted round's estimate bounds its true error (relative to max(|J|, 1))."""
    for rd in r.rounds:
        if rd["accepted"] and rd["error"] is not None:
            true = abs(rd["value"] - optimum) / max(abs(rd["value"]), 1.0)
            assert true <= rd["error"] * 1.05 + 1e-12, (rd, true)


def test_bang_bang_minimum_time_converges_with_an_honest_estimate():
    """Minimum time s'' = u, |u| <= 1: from 4 intervals to 1e-4 of T* = 2 (the switch
    between nodes resolved by trisection); every estimate bounds the true error; a
    uniform grid of as many intervals is more than 100 times worse."""
    r, cert = solve_ocp(min_time(4), still(4), RK4, TIGHT, refine_intervals=10,
                        discretization_tolerance=1e-4)
    assert r.success and cert.success
    assert abs(r.objective - 2.0) <= r.discretization_error * 2.0 <= 2e-4
    _honest(r, 2.0)
    n = r.solution.intervals[0]
    u, cu = solve_ocp(min_time(n), still(n), RK4, TIGHT, estimate_discretization=False)
    assert abs(u.objective - 2.0) > 100 * abs(r.objective - 2.0), (n, u.objective)


def test_hypersensitive_boundary_layers_converge_with_an_honest_estimate():
    """The hypersensitive problem's boundary layers (smooth controls: the curvature
    criterion): adaptive rounds from 8 uniform intervals to 1e-4 of J*, every estimate
    bounding the true error, in fewer intervals than the uniform grid that reaches it."""
    optimum = hypersensitive_optimum()
    r, cert = solve_ocp(hypersensitive(8), hypersensitive_guess(8), RK8, SOLVER,
                        refine_intervals=12, discretization_tolerance=1e-4)
    assert r.success and cert.success, cert.reasons
    assert abs(r.objective - optimum) / optimum <= 1e-4, (r.objective, optimum, r.rounds)
    _honest(r, optimum)
    n = r.solution.intervals[0]
    assert sum(rd["reasons"]["curvature"] for rd in r.rounds[1:]) > 0
    u, _ = solve_ocp(hypersensitive(n), hypersensitive_guess(n), RK8, SOLVER,
                     estimate_discretization=False)
    assert abs(u.objective - optimum) / optimum > 1e-4, (n, u.objective, optimum)


def test_brachistochrone_converges_to_the_cycloid_time():
    """The brachistochrone's smooth control: refined to 1e-6 of the cycloid's T*, with an
    honest estimate at every round."""
    optimum = brachistochrone_optimum()
    r, cert = solve_ocp(brachistochrone(6), brachistochrone_guess(6), RK8, SOLVER,
                        refine_intervals=8, discretization_tolerance=1e-6)
    assert r.success and cert.success, cert.reasons
    assert abs(r.objective - optimum) <= 1e-6 * optimum, (r.objective, optimum, r.rounds)
    _honest(r, optimum)


def test_a_coarse_grid_is_reported_and_warned_about():
    """Without refinement a solve still says how far its optimum is from J*: the
    hypersensitive problem on 6 uniform intervals warns, and its estimate is within a
    factor of the true error (the bisected grid's re-solve, warm)."""
    optimum = hypersensitive_optimum()
    with pytest.warns(DiscretizationWarning, match="continuous-time value"):
        r, cert = solve_ocp(hypersensitive(6), hypersensitive_guess(6),
                            ShootingOptions("rk8", 16), SOLVER)
    assert cert.success, cert.reasons
    assert r.success and r.solution.intervals == (6,)
    true = abs(r.objective - optimum) / max(r.objective, 1.0)
    assert true > 1e-2 and r.discretization_error >= 0.5 * true
    with warnings.catch_warnings():
        warnings.simplefilter("error", DiscretizationWarning)
        fine, _ = solve_ocp(min_time(4), still(4), RK4, TIGHT, refine_intervals=10,
                            discretization_tolerance=1e-5)
    assert fine.discretization_error <= 1e-5
    assert np.isfinite(fine.discretization_error)


def test_a_round_on_a_lower_branch_restarts_the_estimate_there(monkeypatch):
    """The bang-bang problem with the branch check made to see a jump at round 1 (its
    value below round 0's: a lower optimum): the sequence restarts there, round 1 marked,
    the estimate made from rounds 1 on (so never from round 0's value) and still honest;
    a second jump, past ``branch_restarts`` = 1, ends the refinement with the round before
    it kept."""
    import shooting.refinement as rf

    real = rf._branch_change
    for jumps in (1, 2):
        calls = []

        def fake(nlp, a, b, calls=calls, jumps=jumps):
            calls.append(1)
            return 10.0 if len(calls) <= jumps else real(nlp, a, b)

        monkeypatch.setattr(rf, "_branch_change", fake)
        r, _ = solve_ocp(min_time(4), still(4), RK4, TIGHT, refine_intervals=10,
                         discretization_tolerance=1e-4)
        rounds, reason = r.rounds, r.refinement
        assert rounds[1].get("restart") and rounds[1]["accepted"], rounds[1]
        assert rounds[1]["value"] < rounds[0]["value"]
        assert "lower" in reason
        if jumps == 1:
            assert r.success and abs(r.objective - 2.0) <= r.discretization_error * 2.0
            assert r.discretization_error <= 1e-4
            assert rounds[1]["error"] is None       # one value of the new branch: no bar
            _honest(r, 2.0)
        else:
            assert not rounds[2]["accepted"] and r.objective == rounds[1]["value"]
            assert "the round before it is kept" in reason


# the monoped's PEA/SEA sequence at v = 1.025 (benchmarks/convergence.py): round 2 changed
# the COT by 0.08 of round 1's change, round 3 by 1.8 times round 2's
PEA_SEA = [0.190153016, 0.189112467, 0.189027983, 0.188877037, 0.188830232, 0.188815624]


def test_a_single_sharp_drop_is_not_trusted_for_a_stop():
    """The estimate at PEA/SEA's round 2 (1.1e-4) would have stopped a 1e-3 refinement
    that three more rounds moved by 1.1e-3: a change below ratio[0] of the one before is
    settled only when the change before it was as sharp (two in a row: a fast contraction,
    as SEA/SEA's 1.4e-3, 1.3e-4, 1.3e-5)."""
    from shooting.refinement import settled

    assert error_estimate(PEA_SEA[:3]) <= 1e-3
    assert abs(PEA_SEA[-1] - PEA_SEA[2]) / PEA_SEA[2] > 1e-3
    assert not settled(PEA_SEA[:3])
    assert settled(PEA_SEA[:4]) and settled(PEA_SEA)
    assert settled([0.184734, 0.183354, 0.183223, 0.183210])
    assert not settled([0.184734, 0.183354, 0.183223])
    assert settled(PEA_SEA[:2]) and settled(PEA_SEA[:1])
    v = [1.0 + 3.0**-k for k in range(5)]                # a steady r = 1/3
    assert all(settled(v[:k]) for k in range(1, 6))


def _scripted_refinement(values, history=(), tolerance=1e-3, rounds=6, confirm=False):
    """:func:`refine` on the bang-bang problem with its measured values replaced by
    ``values`` (round 0 first): the stopping rule alone decides where it stops."""
    from shooting.condensing import transcribe
    from shooting.refinement import RefinementOptions, refine, with_steps
    from shooting.regrid import on_grids
    from shooting.result import Result
    from shooting.solve import solve

    ocp = min_time(4)
    nlp = transcribe(ocp, RK4)
    res = solve(nlp, still(4), TIGHT)
    assert res.success
    seen = []

    def build(grids, steps):
        return transcribe(on_grids(ocp, grids), with_steps(RK4, steps))

    def resolve(problem, start):
        return problem, solve(problem, start, TIGHT)

    def measure(problem, r):
        seen.append(values[len(seen)])
        return seen[-1], Result(success=True, simulation=None)

    opt = RefinementOptions(tolerance=tolerance, max_rounds=rounds, floor=1.0,
                            confirm=confirm)
    return refine(nlp, res, build, resolve, measure, opt, history=history)[-1]


def test_a_stop_on_a_sharp_drop_waits_for_the_next_round():
    """Scripted on PEA/SEA's sequence (scaled to 1), a 1e-3 refinement goes past round 2
    (estimate 1.1e-4, unsettled) to round 4, where the estimate is 1e-3 or below, settled;
    with one round left after round 2 it ends unconverged and says why."""
    vals = [v / PEA_SEA[0] for v in PEA_SEA]
    rec = _scripted_refinement(vals)
    assert len(rec.rounds) == 5 and rec.converged and rec.error <= 1e-3
    assert [rd["value"] for rd in rec.rounds] == vals[:len(rec.rounds)]
    short = _scripted_refinement(vals, rounds=2)
    assert not short.converged and short.error <= 1e-3
    assert "unconfirmed" in short.reason


def test_a_refinement_goes_on_from_its_history():
    """A refinement started on a refined grid with its earlier values as history: the
    first round's estimate uses the whole sequence (so one round suffices where a fresh
    sequence would need two), and the record's :func:`sequence` reads it back whole;
    :func:`converged` judges a record by today's rule."""
    from shooting.refinement import converged, sequence

    hist = [1.0, 0.99]
    rec = _scripted_refinement([0.9899, 0.98989], history=hist, rounds=1)
    assert rec.history == hist and rec.converged
    doc = rec.to_dict()
    assert sequence(doc) == [1.0, 0.99, 0.9899, 0.98989]
    assert converged(doc, 1e-3) and not converged(doc, 1e-7)
    fresh = _scripted_refinement([0.9899, 0.98989], rounds=1)
    assert fresh.error > rec.error
    # a record written before the rule: its estimate met the tolerance on a single drop
    old = {"error": 1.1e-4, "rounds": [{"value": v, "accepted": True} for v in PEA_SEA[:3]]}
    assert not converged(old, 1e-3)


def test_a_confirmed_stop_bisects_the_kept_grid_and_goes_on_when_it_gains():
    """With ``confirm``, a settled stop is followed by a round on the kept grid with every
    interval bisected; scripted so that it gains more than the estimate, the rounds go on
    and the next stop is confirmed again (a bisection: twice the kept intervals). A real
    refinement of the bang-bang problem ends on its confirming bisection, honest."""
    from shooting.refinement import converged

    vals = [1.0, 0.99, 0.9899, 0.98989, 0.985, 0.98499, 0.984989, 0.9849889, 0.98498889]
    rec = _scripted_refinement(vals, rounds=10, confirm=True)
    kinds = [next(iter(rd["reasons"])) if rd["reasons"] else None for rd in rec.rounds]
    assert kinds[4] == "confirm" and kinds[-1] == "confirm", kinds
    assert kinds.count("confirm") == 2
    assert rec.converged and rec.confirmation == "bisected grid"
    for j, k in enumerate(kinds):
        if k == "confirm":
            assert sum(rec.rounds[j]["intervals"]) == 2 * sum(rec.rounds[j - 1]["intervals"])
    doc = rec.to_dict()
    assert converged(doc, 1e-3, confirm=True)
    assert not converged({**doc, "confirmation": None}, 1e-3, confirm=True)
    assert converged({**doc, "confirmation": None}, 1e-3)
    plain = _scripted_refinement(vals, rounds=10)
    assert len(plain.rounds) == 4 and plain.confirmation is None
    r, _ = solve_ocp(min_time(4), still(4), RK4, TIGHT, refine_intervals=10,
                     discretization_tolerance=1e-4, confirm_discretization=True)
    assert "confirm" in r.rounds[-1]["reasons"] or "confirm" in r.refinement, r.refinement
    _honest(r, 2.0)

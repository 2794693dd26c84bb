"""The CI slice of `monoped-opt run`: the default problem (PEA hip, SEA leg, positive motor
work, v = 1.025) on a coarse grid (4/6/4 intervals), one start of the built-in guess,
the built-in homotopy, solved and certified.

What every converged result must satisfy (MODEL.md section 4, issue 7): the re-simulation
with events (touchdown, liftoff, apex located, not imposed) runs the phases in order and
reproduces the NLP's nodes to 1e-6 and its switching times; positive motor work =
damping + negative motor work + collision loss to 1e-5 of the positive work; constraints
hold; the exact COT of the re-simulation is within the smoothing's reach of the solver's
smoothed COT; the morphology lies inside MODEL.md's bounds.
"""

import math

import numpy as np
import pytest

from monoped.config import config_from_dict
from monoped.parameters import FREE_PARAMETERS
from monoped.solve import solve_stride


@pytest.fixture(scope="module")
def coarse_default():
    config = config_from_dict({
        "problem": {"intervals": {"descent": 4, "stance": 6, "ascent": 4},
                    "discretization": {"tolerance": 3e-3}},
        "solver": {"starts": [{"flight_time": 0.6, "k_alpha": 0.01}]},
    })
    best, candidates = solve_stride(config)
    return config, best


def test_the_refined_optimums_error_estimate_is_honest(coarse_default):
    """From 4/6/4 intervals the grid is refined until the COT's estimated distance from
    the continuous-time optimum is within 3e-3, every round certified; a re-solve on the
    final grid with every interval bisected (warm, the same branch) lands no lower than
    COT (1 - error) - 1e-4 COT: the estimate bounds what a finer grid still gains."""
    import numpy as np

    from monoped.discretization import StrideGrids
    from monoped.solve import (
        _physics,
        build_model,
        certificate_options,
        solver_options,
        stages_of,
    )
    from shooting.regrid import refined_steps, split_grid
    from shooting.transfer import onto_grid

    config, best = coarse_default
    rep = best.report
    rec = rep["discretization"]
    assert rec is not None and rec["converged"], rec
    err = rep["discretization_error"]
    assert 0.0 < err <= 3e-3
    rounds = rec["rounds"]
    assert len(rounds) >= 2 and all(r["certified"] for r in rounds[1:] if r["accepted"])
    assert sum(rep["intervals"].values()) > 14
    assert rounds[0]["value"] is None or rep["cot"] < rounds[0]["value"]
    model = build_model(config)
    hom = best.homotopy
    grids = StrideGrids(model, hom, lambda sol, c: _physics(config, model, sol, c),
                        stages_of(config)[-1], solver_options(config),
                        certificate_options(config), lambda m: None)
    fine = [split_grid(lay.taus, np.arange(lay.N), 2) for lay in hom.nlp.layouts]
    steps = tuple(tuple(int(n) for n in refined_steps(lay.taus, lay.steps, g))
                  for lay, g in zip(hom.nlp.layouts, fine, strict=True))
    new = grids.build(fine, steps)
    nlp, res = grids.resolve(new, onto_grid(hom.nlp, hom.result.solution, new))
    cot2, cert2 = grids.measure(nlp, res)
    assert cert2.success, cert2.reasons
    assert cot2 >= rep["cot"] * (1.0 - err) - 1e-4 * rep["cot"], (cot2, rep["cot"], err)


def test_coarse_default_problem_is_certified(coarse_default):
    """The coarse default problem is certified: phases, nodes, energy, drift, touchdown speed."""
    config, best = coarse_default
    rep = best.report
    assert rep["success"], rep["status"]
    assert rep["certified"], rep["certificate"]["reasons"]
    checks = rep["certificate"]["checks"]
    assert checks["phase_sequence"]["value"] == ["descent", "stance", "ascent"]
    assert checks["switching_times"]["value"] <= 1e-6
    assert rep["resimulation_max_error"] <= 1e-6
    assert rep["energy_balance_residual"] <= 1e-5
    assert rep["constraint_violation"] <= 1e-7
    assert rep["contact_drift"] <= 1e-9
    # the re-simulated foot lands descending, at least as fast as the NLP demands
    assert rep["touchdown_foot_velocity"] <= -config.problem.constraints.touchdown_speed + 1e-6


def test_coarse_default_optimum_is_physical(coarse_default):
    """Its optimum: COT within the smoothing bound, bounds held, losses = positive work."""
    config, best = coarse_default
    rep = best.report
    # smoothing 1e-3 of max(., 0) shifts the cost by at most eps/2 per joint and unit time
    bound = config.problem.smoothing * rep["stride_time"] / (config.problem.velocity *
                                                             rep["stride_time"])
    assert abs(rep["cot"] - rep["cot_smoothed"]) <= bound
    assert 0.0 < rep["cot"] < 1.0
    for fp in FREE_PARAMETERS:
        if fp.name in rep["parameters"]:
            assert fp.lower - 1e-9 <= rep["parameters"][fp.name] <= fp.upper + 1e-9
    losses = rep["losses"]
    assert all(v >= 0.0 for v in losses.values())
    positive = rep["positive_work"]["hip"] + rep["positive_work"]["leg"]
    assert math.isclose(positive, sum(losses.values()), rel_tol=1e-5)
    assert rep["costs"]["positive_motor_work"] == pytest.approx(
        positive / (config.problem.velocity * rep["stride_time"]), rel=1e-6)


def test_the_certificate_fails_a_stride_whose_books_do_not_close(coarse_default):
    """The energy balance (MODEL.md section 4: positive motor work = damping + negative
    work + collision over the periodic stride) is checked, not assumed: the same certified
    stride with 1 % of its positive work more leg damping in stance is not certified, the
    residual is that 1 %, and the reason names the energy balance."""
    import copy

    from monoped import kernels as kn
    from monoped.solve import _physics, build_model

    config, best = coarse_default
    model = build_model(config)
    solution = best.homotopy.result.solution
    rep = _physics(config, model, solution, best.certificate)
    assert rep["certified"] and rep["certificate"]["checks"]["energy_balance"]["passed"]
    positive = rep["positive_work"]["hip"] + rep["positive_work"]["leg"]
    broken = copy.deepcopy(best.certificate)
    broken.simulation.phases[1].q[kn.ACCOUNTING_NAMES.index("damping_leg")] += 0.01 * positive
    rep = _physics(config, model, solution, broken)
    check = rep["certificate"]["checks"]["energy_balance"]
    assert not rep["certified"] and not check["passed"]
    assert check["value"] == pytest.approx(0.01, abs=2e-5)
    assert any("energy balance" in r for r in rep["certificate"]["reasons"])


def test_the_certificate_fails_a_node_the_re_simulation_does_not_reach(coarse_default):
    """Node states: the certified solution with one stance node moved by 1e-3 (state-scale
    units) fails the node check at that node, the rest of the certificate unchanged."""
    from monoped import kernels as kn
    from monoped.solve import certificate_options
    from shooting.certificate import certify

    config, best = coarse_default
    nlp, solution = best.homotopy.nlp, best.homotopy.result.solution.copy()
    layout = nlp.layouts[1]
    solution.states[1][2, 0] += 1e-3 * np.broadcast_to(layout.phase.state_scale, (layout.nx,))[0]
    cert = certify(nlp, solution, certificate_options(config), quad=kn.accounting_quad,
                   nquad=kn.N_ACCOUNTING)
    check = cert.checks["node_states"]
    assert not cert.success and not check["passed"] and check["phase"] == "stance"
    assert check["value"] == pytest.approx(1e-3, rel=1e-2)
    assert cert.checks["phase_sequence"]["passed"]
    assert any("nodes" in r for r in cert.reasons)


def _side_by_side_config():
    from monoped.config import config_to_dict

    stages = config_to_dict(config_from_dict({}))["solver"]["homotopy"]
    stages[-1]["restart"] = False
    return config_from_dict({
        # a coarse grid on which both starts end infeasible in a few seconds: the
        # outcome, its report and its reasons travel back as they are
        "problem": {"intervals": {"descent": 3, "stance": 4, "ascent": 3},
                    "discretization": {"tolerance": None}},
        "solver": {"starts": [{"flight_time": 0.6, "k_alpha": 0.01},
                              {"flight_time": 0.9, "k_l": 50.0, "k_alpha": 0.01}],
                   "homotopy": stages},
    })


def _worker_fails(config, index):
    raise RuntimeError("a worker that cannot solve")


def test_a_start_whose_worker_fails_is_solved_here(monkeypatch):
    """A worker that raises (or dies) costs its start nothing but the time: the start is
    solved in this process, and the log says why."""
    from monoped import solve

    monkeypatch.setattr(solve, "_start_elsewhere", _worker_fails)
    lines = []
    best, cands = solve_stride(_side_by_side_config(), log=lines.append, processes=2)
    assert [c.label for c in cands] == ["start 1", "start 2"]
    assert any(ln.startswith("start 2: its worker process failed (RuntimeError: a worker")
               for ln in lines), lines
    assert "start 2:" in lines and cands[1].report["status"]


def test_starts_side_by_side_are_the_starts_one_after_another():
    """``processes=2`` solves the second start in a worker process while this one solves
    the first: the same candidates (labels, COTs and certificates to the last digit: the
    same code on the same machine), their lines logged in the same order, and the
    worker's NLP rebuilt here (a refinement and the sensitivities of it need one)."""
    config = _side_by_side_config()
    runs = {}
    for processes in (1, 2):
        lines = []
        best, cands = solve_stride(config, log=lines.append, processes=processes)
        runs[processes] = (lines, [(c.label, repr(c.report["cot"]), c.certified,
                                    c.report["certificate"]["reasons"]) for c in cands])
        assert len(cands) == 2
        other = cands[1]
        nlp = other.homotopy.nlp
        w = nlp.pack(other.homotopy.result.solution)
        assert np.isfinite(nlp.objective(w))
    assert runs[1][1] == runs[2][1]
    timed = ("it  f =", " s  steps", "), ")          # lines with seconds in them
    assert [ln for ln in runs[1][0] if not any(t in ln for t in timed)] == \
        [ln for ln in runs[2][0] if not any(t in ln for t in timed)]
    assert [ln.split()[:2] for ln in runs[1][0]] == [ln.split()[:2] for ln in runs[2][0]]

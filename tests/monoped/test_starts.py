"""The multi-start policy of `solve_stride`: every regular start runs; a fallback start runs
only when no start before it returned a certified optimum; the best certified one wins;
a restart stage is solved warm and afresh, and the homotopy goes on from the better.

The homotopy and the certificate are replaced by stand-ins that report a prescribed
outcome per start (the solver itself is tested in test_stride_solve.py)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import monoped.solve as ms
from monoped.config import config_from_dict


@pytest.fixture
def scripted(monkeypatch):
    """Start i (by its flight_time knob) is certified with COT cots[i], or not (None)."""
    ran: list[float] = []
    stages_seen: list[tuple] = []
    outcome: dict[float, float | None] = {}

    def run_homotopy(model, spec, guess, stages, solver, shoot, log=None, **options):
        ft = round(float(guess.durations[0] + guess.durations[2]), 6)
        ran.append(ft)
        stages_seen.append(tuple(stages))
        return SimpleNamespace(result=SimpleNamespace(success=True), nlp=None, stages=[],
                               seconds=0.0, success=True, flight=ft)

    def stride_report(config, model, hom, cert):
        cot = outcome[hom.flight]
        return {"certified": cot is not None, "cot": cot if cot is not None else float("nan"),
                "status": "Solve_Succeeded", "certificate": {"reasons": []}}

    monkeypatch.setattr(ms, "run_homotopy", run_homotopy)
    monkeypatch.setattr(ms, "_certify", lambda config, hom: None)
    monkeypatch.setattr(ms, "stride_report", stride_report)
    return ran, outcome, stages_seen


def test_a_warm_start_solves_the_last_stage_warm_once(scripted):
    """A warm start runs one start: the last stage, warm only, no restart."""
    ran, outcome, stages_seen = scripted
    cfg = config((0.6, False), (0.7, True))
    model = ms.build_model(cfg)
    spec = ms.base_spec(cfg, model)
    guess = ms.hop_guess(model, spec.velocity, spec.intervals)
    outcome[round(float(guess.durations[0] + guess.durations[2]), 6)] = 0.2
    doc = {"solution": guess.to_dict(ms.PHASE_NAMES), "velocity": 0.925}
    best, candidates = ms.solve_stride(cfg, warm_start=doc)
    assert len(ran) == 1 and best.label == "warm start" and best.report["cot"] == 0.2
    (stages,) = stages_seen
    last = ms.stages_of(cfg)[-1]
    assert last.restart and len(stages) == 1
    assert stages[0].name == last.name and not stages[0].restart


def config(*flight_times_and_fallback):
    return config_from_dict({"solver": {"starts": [
        {"flight_time": ft, "fallback": fb} for ft, fb in flight_times_and_fallback]}})


def flight(cfg, i):
    """The guessed flight time of start i (what the stand-in homotopy sees)."""
    model = ms.build_model(cfg)
    spec = ms.base_spec(cfg, model)
    knobs = ms.start_knobs(cfg.solver.starts[i], model, cfg)
    g = ms.hop_guess(model, spec.velocity, spec.intervals, knobs)
    return round(float(g.durations[0] + g.durations[2]), 6)


def test_a_fallback_start_is_skipped_once_a_start_is_certified(scripted):
    """A fallback start does not run once an earlier start is certified."""
    ran, outcome, _ = scripted
    cfg = config((0.6, False), (0.9, False), (0.7, True))
    f = [flight(cfg, i) for i in range(3)]
    outcome.update({f[0]: None, f[1]: 0.3, f[2]: 0.1})
    best, candidates = ms.solve_stride(cfg)
    assert ran == f[:2]
    assert best.report["cot"] == 0.3 and [c.label for c in candidates] == ["start 1", "start 2"]


def test_a_fallback_start_runs_when_no_start_is_certified_and_can_win(scripted):
    """A fallback start runs when no earlier start is certified, and can be the best."""
    ran, outcome, _ = scripted
    cfg = config((0.6, False), (0.7, True), (0.9, False))
    f = [flight(cfg, i) for i in range(3)]
    outcome.update({f[0]: None, f[1]: 0.2, f[2]: 0.25})
    best, candidates = ms.solve_stride(cfg)
    assert ran == f       # the fallback ran (start 1 failed); start 3 is a regular start
    assert best.label == "start 2" and best.report["cot"] == 0.2


def test_first_certified_stops_the_multi_start_at_its_first_certified_start(scripted):
    """A study's cold retry (first_certified) ends at the first certified start; a start
    that fails does not end it."""
    ran, outcome, _ = scripted
    cfg = config((0.6, False), (0.9, False), (0.7, False))
    f = [flight(cfg, i) for i in range(3)]
    outcome.update({f[0]: None, f[1]: 0.3, f[2]: 0.1})
    best, candidates = ms.solve_stride(cfg, first_certified=True)
    assert ran == f[:2] and best.label == "start 2"
    ran.clear()
    assert ms.solve_stride(cfg)[0].label == "start 3" and ran == f    # all by default


def _stand_in_attempts(monkeypatch, outcomes):
    """`solve_stage` replaced: the warm / restart solve of a stage ends with the given
    (success, objective); records which guesses it was handed."""
    import monoped.homotopy as mh

    seen = []

    def solve_stage(model, spec, stage, guess, solver, shoot, max_resolves, label,
                    previous=None):
        seen.append((label, guess.multipliers is None))
        ok, obj = outcomes[label]
        result = SimpleNamespace(success=ok, objective=obj, status_name="Solve_Succeeded"
                                 if ok else "Infeasible_Problem_Detected",
                                 constraint_violation=0.0, solution=guess)
        nlp = SimpleNamespace(layouts=[SimpleNamespace(n_steps=4)] * 3)
        return mh._Attempt(label, result, nlp, shoot, 10, 0, 0.0,
                           {"first_evaluation": 0.0, "evaluation": 0.0, "ipopt": 0.0}, 0.1)

    monkeypatch.setattr(mh, "solve_stage", solve_stage)
    monkeypatch.setattr(mh, "stage_spec", lambda base, stage, guess: base)
    return seen


@pytest.mark.parametrize("outcomes, chosen", [
    ({"warm": (True, 0.21), "restart": (True, 0.19)}, "restart"),
    ({"warm": (True, 0.19), "restart": (True, 0.21)}, "warm"),
    ({"warm": (False, 0.10), "restart": (True, 0.30)}, "restart"),
])
def test_a_restart_stage_goes_on_from_the_better_of_warm_and_afresh(monkeypatch, outcomes,
                                                                     chosen):
    """A restart stage is solved warm and afresh, and the better goes on."""
    import monoped.homotopy as mh
    from shooting.guess import Multipliers

    seen = _stand_in_attempts(monkeypatch, outcomes)
    cfg = config_from_dict({})
    model = ms.build_model(cfg)
    spec = ms.base_spec(cfg, model)
    guess = ms.hop_guess(model, spec.velocity, spec.intervals)
    guess.multipliers = Multipliers(np.zeros(1), np.zeros(1), np.zeros(1), 1e-9)
    hom = mh.run_homotopy(model, spec, guess, (mh.Stage("cost", restart=True),),
                          ms.solver_options(cfg), ms.shooting_options(cfg))
    assert seen == [("warm", False), ("restart", True)]   # afresh: no multipliers
    rec = hom.stages[-1]
    assert rec.chosen == chosen and rec.success
    assert rec.objective == outcomes[chosen][1] and rec.iterations == 20
    assert [a["start"] for a in rec.attempts] == ["warm", "restart"]


@pytest.fixture
def per_stage(monkeypatch):
    """`solve_stage` replaced: stage NAME ends with status STATUS[NAME] and constraint
    violation VIOLATION.get(NAME, 1e-7) (an objective of 1); records the stages solved."""
    import monoped.homotopy as mh

    solved, status, violation = [], {}, {}

    def solve_stage(model, spec, stage, guess, solver, shoot, max_resolves, label,
                    previous=None):
        solved.append(stage.name)
        name = status[stage.name]
        result = SimpleNamespace(success=name == "Solve_Succeeded", objective=1.0,
                                 status_name=name,
                                 constraint_violation=violation.get(stage.name, 1e-7),
                                 solution=guess)
        nlp = SimpleNamespace(layouts=[SimpleNamespace(n_steps=4)] * 3)
        return mh._Attempt(label, result, nlp, shoot, 500, 0, 0.0,
                           {"first_evaluation": 0.0, "evaluation": 0.0, "ipopt": 0.0}, 0.1)

    monkeypatch.setattr(mh, "solve_stage", solve_stage)
    monkeypatch.setattr(mh, "stage_spec", lambda base, stage, guess: base)
    cfg = config_from_dict({})
    model = ms.build_model(cfg)
    spec = ms.base_spec(cfg, model)
    guess = ms.hop_guess(model, spec.velocity, spec.intervals)

    def run(outcomes: dict[str, str], violations: dict[str, float] | None = None, **options):
        solved.clear()
        status.clear()
        status.update(outcomes)
        violation.clear()
        violation.update(violations or {})
        stages = tuple(mh.Stage(name) for name in outcomes)
        return mh.run_homotopy(model, spec, guess, stages, ms.solver_options(cfg),
                               ms.shooting_options(cfg), **options)

    return run, solved


def test_a_stage_out_of_iterations_hands_its_iterate_on_unless_it_is_the_last(per_stage):
    """A stage out of iterations hands on an iterate that evaluates; the last must converge."""
    run, solved = per_stage
    out, ok = "Maximum_Iterations_Exceeded", "Solve_Succeeded"
    hom = run({"limits": out, "cost": ok})
    assert solved == ["limits", "cost"] and hom.success
    assert [s.continued for s in hom.stages] == [True, False]
    hom = run({"limits": ok, "cost": out})          # the last stage must converge
    assert not hom.success and not hom.stages[-1].continued
    hom = run({"limits": out, "cost": ok}, continue_on_iteration_limit=False)
    assert solved == ["limits"] and not hom.success
    hom = run({"limits": out, "cost": ok}, {"limits": 1e-2})   # infeasible, but evaluates
    assert solved == ["limits", "cost"] and hom.success
    hom = run({"limits": out, "cost": ok}, {"limits": float("inf")})   # does not evaluate
    assert solved == ["limits"] and not hom.success and not hom.stages[0].continued


def test_an_infeasible_stage_ends_the_start(per_stage):
    """An infeasible stage ends its start, not continued."""
    run, solved = per_stage
    hom = run({"settle": "Infeasible_Problem_Detected", "cost": "Solve_Succeeded"})
    assert solved == ["settle"] and not hom.success and not hom.stages[0].continued


def test_of_failed_starts_the_one_that_got_furthest_is_reported():
    """Of failed starts, the one that passed the most stages is reported."""
    def failed(passed: int, label: str):
        stages = [SimpleNamespace(passed=True)] * passed + [SimpleNamespace(passed=False)]
        return ms.Candidate(label, SimpleNamespace(success=False, stages=stages), None,
                            {"certified": False, "cot": float("nan")})

    cands = [failed(0, "start 1"), failed(9, "start 3"), failed(2, "start 2")]
    assert min(cands, key=ms._rank).label == "start 3"


def test_a_warm_start_rebuilds_its_nlp_only_for_its_own_scheme():
    """Step counts mean an accuracy only for the scheme they were found with: an RK4
    result's counts and constraint samples (its NLP's rows, which its multipliers belong
    to) are kept by an RK4 run, dropped by an RK8 one (its own initial count, raised by
    the refinement as the tolerance needs)."""
    warm = {"n_steps": [[10, 27], 4, 149], "constraint_samples": {"per_interval": [3, 3, 6],
                                                                   "stride": 1},
            "config": {"problem": {"integrator": {"scheme": "rk4"}}}}
    rk4 = config_from_dict({"problem": {"integrator": {"scheme": "rk4",
                                                        "steps_per_interval": 4}}})
    rk8 = config_from_dict({})                     # the default: RK8 at 2 steps
    got = ms.warm_shooting(rk4, warm)
    assert got.n_steps == ((10, 27), 4, 149)
    assert got.path_samples == (3, 3, 6) and got.path_stride == 1
    assert ms.warm_shooting(rk8, warm) == ms.shooting_options(rk8)
    plain = ms.warm_shooting(rk4, {"n_steps": [27, 4, 149]})   # no samples recorded
    assert plain.n_steps == (27, 4, 149)
    assert plain.path_samples == ms.shooting_options(rk4).path_samples


def test_a_re_solve_on_a_finer_discretization_starts_warm_on_the_solutions_barrier(
        monkeypatch):
    """`solve_stage`'s re-solve on more steps (and `run_homotopy(resolve_of=...)`, the
    certificate's re-solve) hands Ipopt the solution's multipliers carried over to the
    new NLP, with mu_init the barrier parameter the solution ended on; the stage's first
    solve from another stage's solution starts at `warm_start_mu`. Ipopt is a stand-in."""
    import dataclasses

    import monoped.homotopy as mh
    from shooting.guess import Multipliers

    calls = []

    def solve(nlp, guess, opts):
        calls.append((nlp, guess, opts))
        sol = guess.copy()
        sol.multipliers = Multipliers(np.full(nlp.m, 0.5), np.zeros(nlp.n), np.zeros(nlp.n),
                                      3e-8)
        sol.layout = nlp.layout_key
        return SimpleNamespace(success=True, solution=sol, iterations=5, objective=1.0,
                               status_name="Solve_Succeeded", constraint_violation=0.0,
                               timing={"first_evaluation": 0.0, "evaluation": 0.0,
                                       "ipopt": 0.0})

    errors = iter([1.0, 0.0, 0.0])
    monkeypatch.setattr(mh, "solve", solve)
    monkeypatch.setattr(mh, "integration_error", lambda nlp, sol: [np.array([next(errors)])])
    monkeypatch.setattr(mh, "steps_for_tolerance", lambda nlp, err, tol: (4, 4, 12))
    cfg = config_from_dict({})
    model = ms.build_model(cfg)
    spec = ms.base_spec(cfg, model)
    guess = ms.hop_guess(model, spec.velocity, spec.intervals)
    solver = dataclasses.replace(ms.solver_options(cfg), warm_start_mu=1e-6)
    stage = mh.Stage("cost", integration_tolerance=1e-3)
    hom = mh.run_homotopy(model, spec, guess, (stage,), solver, ms.shooting_options(cfg))
    (first_nlp, first, first_opts), (finer_nlp, again, again_opts) = calls
    assert first.multipliers is None and first_opts.warm_start_mu == 1e-6
    assert again.layout == finer_nlp.layout_key != first_nlp.layout_key
    assert again_opts.warm_start_mu == 3e-8
    assert hom.stages[-1].resolves == 1
    calls.clear()
    mh.run_homotopy(model, spec, hom.result.solution, (stage,), solver,
                    ms.shooting_options(cfg, (6, 4, 14)), resolve_of=hom.nlp)
    (nlp, warm, opts), = calls
    assert warm.layout == nlp.layout_key and opts.warm_start_mu == 3e-8

"""The multi-start policy of `solve_stride`: every regular start runs; a fallback start runs
only when no start before it returned a certified optimum; the best certified one wins.

The homotopy and the certificate are replaced by stand-ins that report a prescribed
outcome per start (the solver itself is tested in test_stride_solve.py)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

import monoped.solve as ms
from monoped.config import config_from_dict


@pytest.fixture
def scripted(monkeypatch):
    """Start i (by its flight_time knob) is certified with COT cots[i], or not (None)."""
    ran: list[float] = []
    outcome: dict[float, float | None] = {}

    def run_homotopy(model, spec, guess, stages, solver, shoot, log=None):
        ft = round(float(guess.durations[0] + guess.durations[2]), 6)
        ran.append(ft)
        return SimpleNamespace(result=SimpleNamespace(success=True), nlp=None, stages=[],
                               seconds=0.0, success=True, flight=ft)

    def stride_report(config, model, hom, cert):
        cot = outcome[hom.flight]
        return {"certified": cot is not None, "cot": cot if cot is not None else float("nan"),
                "status": "Solve_Succeeded", "certificate": {"reasons": []}}

    monkeypatch.setattr(ms, "run_homotopy", run_homotopy)
    monkeypatch.setattr(ms, "_certify", lambda config, hom: None)
    monkeypatch.setattr(ms, "stride_report", stride_report)
    return ran, outcome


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
    ran, outcome = scripted
    cfg = config((0.6, False), (0.9, False), (0.7, True))
    f = [flight(cfg, i) for i in range(3)]
    outcome.update({f[0]: None, f[1]: 0.3, f[2]: 0.1})
    best, candidates = ms.solve_stride(cfg)
    assert ran == f[:2]
    assert best.report["cot"] == 0.3 and [c.label for c in candidates] == ["start 1", "start 2"]


def test_a_fallback_start_runs_when_no_start_is_certified_and_can_win(scripted):
    ran, outcome = scripted
    cfg = config((0.6, False), (0.7, True), (0.9, False))
    f = [flight(cfg, i) for i in range(3)]
    outcome.update({f[0]: None, f[1]: 0.2, f[2]: 0.25})
    best, candidates = ms.solve_stride(cfg)
    assert ran == f       # the fallback ran (start 1 failed); start 3 is a regular start
    assert best.label == "start 2" and best.report["cot"] == 0.2

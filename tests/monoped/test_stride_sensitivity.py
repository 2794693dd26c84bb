"""Sensitivities of a solved stride's optimal COT (monoped.sensitivity) against central
differences of re-solves, on the CI slice of the default problem (4/6/4 intervals, one
start; tests/monoped/test_stride_solve.py): dCOT*/dv (the velocity sets the periodicity shift
and the COT's 1 / v) and dCOT*/dm3 (a Table I mass, in the dynamics), each re-solve warm
from the optimum on its discretization. Slow: the homotopy to the optimum alone takes
about a minute.
"""

from dataclasses import replace

import pytest

from monoped.config import config_from_dict
from monoped.ocp import stride_ocp
from monoped.sensitivity import (
    cot_sensitivities,
    model_with,
    predict_velocity,
    velocity_tangent,
)
from monoped.solve import build_model, solve_stride, solver_options
from shooting.condensing import transcribe
from shooting.solve import solve

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def solved():
    config = config_from_dict({
        "problem": {"intervals": {"descent": 4, "stance": 6, "ascent": 4},
                    "discretization": {"tolerance": None}},
        "solver": {"starts": [{"flight_time": 0.6, "k_alpha": 0.01}]},
    })
    best, _ = solve_stride(config)
    assert best.certified, best.report["certificate"]["reasons"]
    return config, build_model(config), best.homotopy


def resolve(config, model, hom, spec):
    nlp = transcribe(stride_ocp(model, spec), hom.nlp.options)
    r = solve(nlp, hom.result.solution, replace(solver_options(config), tolerance=1e-9))
    assert r.success, r.message
    return r


def test_cot_sensitivities_match_resolves(solved):
    """dCOT*/dv and dCOT*/dm3 of a stride optimum match central differences of re-solves."""
    config, model, hom = solved
    sens = cot_sensitivities(model, hom, parameters=("m3",))
    check = sens["check"]
    assert check["stationarity"] < 1e-6
    assert check["envelope_vs_tangent"] < 1e-2
    h = 5e-3
    v = hom.spec.velocity
    up = resolve(config, model, hom, replace(hom.spec, velocity=v + h))
    down = resolve(config, model, hom, replace(hom.spec, velocity=v - h))
    assert sens["velocity"] == pytest.approx((up.objective - down.objective) / (2 * h),
                                             rel=1e-2)
    m3 = model.fixed.m3
    up = resolve(config, model_with(model, m3=m3 + h), hom, hom.spec)
    down = resolve(config, model_with(model, m3=m3 - h), hom, hom.spec)
    assert sens["parameters"]["m3"] == pytest.approx(
        (up.objective - down.objective) / (2 * h), rel=1e-2)


def test_velocity_tangent_predicts_the_next_optimum(solved):
    """The prediction at v + dv meets the new NLP's constraints (the periodicity shift
    moved by dv T) ten times better than the old optimum, which misses them at first order,
    and predicts the new optimal objective. (Not its distance to the new optimum: the
    optimum has nearly flat directions, a PEA offset beside a hip spring at its lower
    bound, along which re-solves drift.)"""
    config, model, hom = solved
    tangent = velocity_tangent(model, hom)
    dv = 0.02
    v1 = hom.spec.velocity + dv
    nlp1 = transcribe(stride_ocp(model, replace(hom.spec, velocity=v1)), hom.nlp.options)
    guess = predict_velocity(hom, tangent, v1)
    viol_pred = nlp1.violations(nlp1.pack(guess))[0].max()
    viol_old = nlp1.violations(hom.result.w)[0].max()
    assert viol_pred < 0.1 * viol_old
    target = resolve(config, model, hom, replace(hom.spec, velocity=v1))
    predicted = hom.result.objective + tangent.dobjective[0] * dv
    assert abs(predicted - target.objective) < 0.1 * abs(hom.result.objective -
                                                          target.objective)

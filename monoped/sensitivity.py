"""Sensitivities of a solved stride's optimal cost of transport: w.r.t. the velocity and
every fixed Table I parameter (MODEL.md sections 1-2), by :mod:`shooting.parametric`.

The stride NLP is rebuilt around the optimum with one parameter moved
(:func:`stride_family`: the velocity through ``StrideSpec.velocity``, which sets the
periodicity shift x(T) = x(0) + v T and the COT's 1 / v; a fixed parameter through
``Monoped(hip, leg, **fixed)``, which sets the kernels' data and, for l_min, l_max and the
SEA motor ranges, the state bounds), on the optimum's own discretization (the solved
NLP's step counts and constraint samples), so the layout is the same and Ipopt's
multipliers belong to it.

Two derivatives per parameter (:func:`cot_sensitivities`):

* ``velocity`` / ``parameters``: dCOT*/dtheta of the NLP's objective, the COT with
  max(., 0) smoothed, by the envelope theorem (exact for the problem that was solved);
* ``exact``: the COT with the exact max(., 0) (``smoothing = 0``, what the certificate
  reports from the re-simulation) differentiated along the optimum's tangent dw*/dtheta,
  by central differences of its NLP objective at w* +- h dw. It differs from the first
  by the smoothing's reach, and from the re-simulated COT's derivative by the
  integration error.

``check`` says how far both can be trusted: the KKT system's residual, singularity,
condition and inertia, the stationarity of Ipopt's multipliers, the weakly active
constraints (where the optimum is not differentiable), and the envelope derivative
against the objective differenced along the tangent.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from monoped.homotopy import HomotopyResult
from monoped.model import Monoped
from monoped.ocp import StrideSpec, stride_ocp
from monoped.parameters import FIXED_PARAMETER_NAMES
from shooting.condensing import transcribe
from shooting.guess import Guess
from shooting.layout import ShootingOptions
from shooting.nlp import Nlp
from shooting.parametric import (
    ParametricSensitivity,
    envelope_derivatives,
    parametric_sensitivity,
    predict,
)
from shooting.transcription import EvaluationError

VELOCITY = "velocity"


def model_with(model: Monoped, **values: float) -> Monoped:
    """``model`` with some fixed parameters replaced (the others kept, overrides and the
    damping reference included)."""
    return Monoped(model.hip, model.leg, damping=model.damping,
                   **{**model.fixed.as_dict(), **values})


def stride_family(model: Monoped, spec: StrideSpec, options: ShootingOptions,
                  names: Sequence[str]) -> tuple[np.ndarray, Callable[[np.ndarray], Nlp]]:
    """theta0 (the values of ``names``: ``"velocity"`` or fixed parameters) and
    ``make_nlp(theta)``, the stride NLP of theta on ``options``' discretization."""
    unknown = [n for n in names if n != VELOCITY and n not in FIXED_PARAMETER_NAMES]
    if unknown:
        raise ValueError(f"unknown sensitivity parameter(s) {unknown}")
    fixed = model.fixed.as_dict()
    theta0 = np.array([spec.velocity if n == VELOCITY else fixed[n] for n in names], float)

    def make_nlp(theta: np.ndarray) -> Nlp:
        values = dict(zip(names, np.asarray(theta, float).tolist(), strict=True))
        v = values.pop(VELOCITY, spec.velocity)
        m = model_with(model, **values) if values else model
        return transcribe(stride_ocp(m, replace(spec, velocity=v)), options)

    return theta0, make_nlp


def stride_sensitivity(model: Monoped, hom: HomotopyResult,
                       names: Sequence[str] = (VELOCITY,), **kwargs: Any
                       ) -> ParametricSensitivity:
    """The parametric sensitivity of the solved stride ``hom`` (its last stage's NLP and
    Ipopt solution) w.r.t. ``names``; ``kwargs`` go to
    :func:`shooting.parametric.parametric_sensitivity`."""
    sol = hom.result.solution
    if sol.multipliers is None:
        raise ValueError("the stride's solution carries no multipliers")
    theta0, make_nlp = stride_family(model, hom.spec, hom.nlp.options, names)
    return parametric_sensitivity(hom.nlp, hom.result.w, sol.multipliers, make_nlp, theta0,
                                  tuple(names), **kwargs)


def velocity_tangent(model: Monoped, hom: HomotopyResult, **kwargs: Any
                     ) -> ParametricSensitivity:
    """The tangent of the optimum w.r.t. the velocity (for :func:`predict_velocity`)."""
    return stride_sensitivity(model, hom, (VELOCITY,), **kwargs)


def predict_velocity(hom: HomotopyResult, tangent: ParametricSensitivity,
                     velocity: float) -> Guess:
    """The first-order prediction (primal and dual) of the optimum at ``velocity``, a
    warm start for the stride NLP at that speed on the same discretization."""
    dv = float(velocity) - float(tangent.theta[tangent.index(VELOCITY)])
    d = np.zeros(len(tangent.names))
    d[tangent.index(VELOCITY)] = dv
    return predict(hom.result.solution, tangent, d)


def exact_cot_rates(model: Monoped, hom: HomotopyResult,
                    sens: ParametricSensitivity) -> np.ndarray:
    """d(exact COT)/dtheta along the tangent, per parameter of ``sens`` (module docstring):
    central differences of the NLP objective with smoothing 0 at (w* +- h dw, theta +- h)."""
    _, make_exact = stride_family(model, replace(hom.spec, smoothing=0.0), hom.nlp.options,
                                  sens.names)
    out = np.full(len(sens.names), np.nan)
    for k in range(len(sens.names)):
        h = 1e-5 * max(1.0, abs(float(sens.theta[k])))
        f = []
        try:
            for s in (1.0, -1.0):
                t = sens.theta.copy()
                t[k] += s * h
                f.append(make_exact(t).evaluate(sens.w + s * h * sens.dw[:, k], False).f)
        except EvaluationError:
            continue
        out[k] = (f[0] - f[1]) / (2.0 * h)
    return out


def cot_sensitivities(model: Monoped, hom: HomotopyResult,
                      parameters: Sequence[str] = FIXED_PARAMETER_NAMES, exact: bool = True,
                      sens: ParametricSensitivity | None = None,
                      tangent_parameters: bool = True, **kwargs: Any) -> dict[str, Any]:
    """The sensitivities of the stride's optimal COT, a plain dict for result.json:
    ``velocity`` dCOT*/dv and ``parameters`` {name: dCOT*/dtheta} (the NLP's smoothed
    COT, envelope theorem), ``exact`` the same of the exact COT along the tangent (if
    ``exact``), ``check`` (module docstring). The objective must be a cost of transport
    (the last homotopy stage's, not the motor effort). ``tangent_parameters`` False: the
    tangent (and ``exact``, ``check``) for the velocity only, the parameters' rates by
    the envelope theorem alone (two evaluations of the NLP's values each: a study's
    every point). ``sens``: the sensitivity of these names, if computed already."""
    if not hom.objective_is_cost:
        raise ValueError("the stride's last stage did not optimize the cost of transport")
    names = (VELOCITY, *parameters) if tangent_parameters else (VELOCITY,)
    if sens is None or tuple(sens.names) != names:
        sens = stride_sensitivity(model, hom, names, **kwargs)
    d = dict(zip(names, sens.dobjective.tolist(), strict=True))
    if not tangent_parameters and parameters:
        theta0, make_nlp = stride_family(model, hom.spec, hom.nlp.options, parameters)
        rates = envelope_derivatives(hom.nlp, hom.result.w, hom.result.solution.multipliers,
                                     make_nlp, theta0)
        d.update(zip(parameters, rates.tolist(), strict=True))
    out: dict[str, Any] = {
        "velocity": d.pop(VELOCITY), "parameters": d,
        "objective": f"the NLP's COT, max(., 0) smoothed with width {hom.spec.smoothing:g}",
    }
    if exact:
        e = dict(zip(names, exact_cot_rates(model, hom, sens).tolist(), strict=True))
        out["exact"] = {"velocity": e.pop(VELOCITY), "parameters": e}
    tangent_gap = np.abs(sens.dobjective - sens.dobjective_tangent) / \
        np.maximum(np.abs(sens.dobjective), 1e-3)
    summary = sens.summary()
    out["check"] = {
        "method": "envelope theorem on the Lagrangian (central differences in theta at "
                  "the optimum); tangent from the KKT system with the exact Hessian, "
                  "strongly active bounds and inequalities held",
        "kkt_residual": sens.kkt_residual, "stationarity": sens.stationarity,
        "singular": sens.singular, "condition": sens.condition,
        "inertia": summary["inertia"],
        "second_order": sens.second_order, "dependent": sens.dependent,
        "envelope_vs_tangent": float(np.nanmax(tangent_gap)),
        "weakly_active": summary["weakly_active"], "active": summary["active"],
        "seconds": sens.seconds,
    }
    return out


__all__ = ["VELOCITY", "cot_sensitivities", "exact_cot_rates", "model_with",
           "predict_velocity", "stride_family", "stride_sensitivity", "velocity_tangent"]

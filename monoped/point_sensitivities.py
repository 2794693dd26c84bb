"""The ``sensitivities`` of a certified optimum's result.json, for `monoped-opt run` and
every point of a study alike.

dCOT*/dv from the optimum's tangent (one KKT factorization, :mod:`shooting.parametric`)
and dCOT*/dtheta for every fixed Table I parameter by the envelope theorem alone (two
evaluations of the NLP per parameter), both of the NLP's COT, with the exact COT's rates
along the tangent and the checks that say how far they can be trusted:
:func:`monoped.sensitivity.cot_sensitivities` with ``tangent_parameters=False``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from monoped.config import Config
from monoped.solve import Candidate, build_model
from shooting.parametric import ParametricSensitivity


def optimum_sensitivities(config: Config, best: Candidate
                          ) -> tuple[dict[str, Any], ParametricSensitivity | None]:
    """result.json's ``sensitivities`` of the optimum ``best`` of ``config`` and the
    velocity's sensitivity behind them (its tangent; None if the computation failed, the
    document then holding only ``error``: why)."""
    from monoped.sensitivity import cot_sensitivities, velocity_tangent

    model = build_model(config)
    hom = best.homotopy
    try:
        sens = velocity_tangent(model, hom)
        return cot_sensitivities(model, hom, sens=sens, tangent_parameters=False), sens
    except (ArithmeticError, ValueError, RuntimeError, np.linalg.LinAlgError) as err:
        return {"error": f"{type(err).__name__}: {err}"}, None


__all__ = ["optimum_sensitivities"]

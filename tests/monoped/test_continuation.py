"""The predictor of a study's continuation step (monoped/continuation.py): the donor's
optimum moved along its tangent only within the step the tangent is trusted for."""

import numpy as np

from monoped.continuation import predicted
from monoped.stride import PHASE_NAMES
from shooting.guess import Guess, Multipliers


def donor(trusted_step):
    """A donor document: an optimum at v = 1.0 and a tangent of ones."""
    def guess(value, mult):
        g = Guess([np.full((3, 2), value)] * 3, [np.full((3, 1), value)] * 3,
                  np.full(2, value), np.full(3, 0.5 if value == 0.0 else value))
        g.multipliers = Multipliers(np.full(4, mult), np.full(5, mult), np.full(5, mult))
        g.layout = "layout"
        return g.to_dict(PHASE_NAMES)

    tangent = guess(1.0, -10.0)
    tangent["trusted_step"] = trusted_step
    return {"solution": guess(0.0, 0.5), "tangent": tangent, "velocity": 1.0, "cot": 0.2,
            "cost": "positive_motor_work", "config": {}, "n_steps": None,
            "constraint_samples": None}


def test_a_trusted_tangent_moves_the_start_and_keeps_bound_multipliers_non_negative():
    """Within the trusted step the start is the optimum plus dv times the tangent (the
    constraints' multipliers too), the bound multipliers clipped at zero."""
    warm = predicted(donor(0.1), 1.05, use_tangent=True)
    g = Guess.from_dict(warm["solution"], PHASE_NAMES)
    np.testing.assert_allclose(g.states[1], 0.05)
    np.testing.assert_allclose(g.parameters, 0.05)
    np.testing.assert_allclose(g.multipliers.constraints, 0.0, atol=1e-12)
    assert np.all(g.multipliers.lower == 0.0) and g.layout == "layout"
    assert warm["source"].endswith("along its tangent") and warm["predictor"] == "tangent"


def test_an_untrusted_or_unwanted_tangent_leaves_the_optimum_as_it_is():
    """Past the trusted step (an active-set change, or no second-order conditions: 0),
    or with the previous-optimum predictor, the start is the donor's optimum."""
    for doc, v, use in ((donor(0.05), 1.1, True), (donor(0.0), 1.025, True),
                        (donor(0.1), 1.05, False)):
        warm = predicted(doc, v, use_tangent=use)
        assert warm["solution"] == doc["solution"]
        assert not warm["source"].endswith("along its tangent") and "predictor" not in warm

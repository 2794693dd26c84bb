"""A point of the small stride NLP near the built-in guess, shared by the tests of the
stride OCP (tests/monoped/test_stride_ocp.py) and of the shooting machinery that use the
monoped as their model (tests/shooting/test_condensing.py, test_shooting_adjoint.py,
tests/monoped/test_cli_faults.py): a helper module, not a test."""

import numpy as np

from monoped import Monoped
from monoped.guess import HopGuess, hop_guess
from monoped.ocp import StrideSpec, stride_ocp
from shooting.layout import ShootingOptions
from shooting.transcription import MultipleShooting

SMALL = (3, 4, 3)


def stride_point(hip, leg, friction=0.0, seed=0, n_steps=3, path_samples=None,
                 path_stride=None):
    """(model, lifted NLP, a point off the built-in guess) of the stride at v = 0.8 on
    the SMALL grid, RK4 with `n_steps` steps per interval."""
    model = Monoped(hip, leg)
    spec = StrideSpec(velocity=0.8, intervals=SMALL, smoothing=0.05, friction=friction,
                      objective="positive_electrical_work")
    nlp = MultipleShooting(stride_ocp(model, spec),
                           ShootingOptions("rk4", n_steps, path_samples=path_samples,
                                           path_stride=path_stride))
    guess = hop_guess(model, 0.8, SMALL, HopGuess(flight_time=0.5, k_alpha=3.0))
    rng = np.random.default_rng(seed)
    w = nlp.pack(guess)
    w += 1e-3 * rng.normal(size=w.size) / nlp.x_scaling   # off the guess's symmetries
    w[nlp.pcols] = np.maximum(w[nlp.pcols], 0.05)
    w[nlp.pcols[[4, 5]]] = 0.01 * (model.hip == "PEA"), 0.02 * (model.leg == "PEA")
    return model, nlp, w

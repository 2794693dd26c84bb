"""The stride of MODEL.md section 4 as a hybrid phase sequence for `shooting.simulate`.

descent flight --touchdown (foot height crosses 0 downward): plastic impact--> stance
--liftoff (lambda_y crosses 0 downward)--> ascent flight --apex (main body's vertical
velocity crosses 0 downward)--> end. This is what re-simulates a motion with events,
independently of the transcription that produced it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numba import njit

from monoped import kernels as kn
from monoped.model import Monoped
from shooting import ControlGrid, Guard, Jump, OdeSystem, Phase, Result, simulate

PHASE_NAMES: tuple[str, ...] = ("descent", "stance", "ascent")


@njit(cache=True)
def apex_guard(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
               out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """g = ydot of the main body; the apex is where it crosses zero downward."""
    iy = kn.n_coordinates(data) + kn.Q_Y
    out[0] = x[iy]
    if want_jac:
        jac[0, :] = 0.0
        jac[0, iy] = 1.0


def stride_phases(model: Monoped, mu: float | None = None, quad: Any = None,
                  nquad: int = 0) -> list[Phase]:
    """Descent, stance and ascent as `shooting.Phase`s, each ended by its guard.

    The stance contact constant c (MODEL.md section 3) is fixed from the state at
    touchdown, after the impact map (positions are unchanged by it). `quad` (with `nquad`
    outputs), e.g. `kernels.cost_exact_quad`, is integrated over every phase.
    """
    nq = model.nq
    common = {"nx": model.nx, "nu": model.nu, "quad": quad, "nquad": nquad}
    flight = OdeSystem(kn.flight_rhs, data=model.data, name="flight", **common)
    stance = OdeSystem(kn.stance_rhs, data=model.stance_data(0.0, mu), name="stance",
                       **common)

    def contact_at_entry(t: float, x: np.ndarray) -> np.ndarray:
        return model.stance_data(model.contact_constraints(x[:nq], 0.0)[0], mu)

    return [
        Phase(flight, Guard(kn.touchdown_guard, -1, name="touchdown"),
              Jump(kn.impact_jump, name="impact"), PHASE_NAMES[0]),
        Phase(stance, Guard(kn.liftoff_guard, -1, name="liftoff"), None, PHASE_NAMES[1],
              entry_data=contact_at_entry),
        Phase(flight, Guard(apex_guard, -1, name="apex"), None, PHASE_NAMES[2]),
    ]


def simulate_stride(model: Monoped, x0: Any, p: Any = None,
                    controls: Sequence[ControlGrid | None] | None = None, quad: Any = None,
                    nquad: int = 0, **options: Any) -> Result:
    """Simulate one stride from `x0` with guard-driven switching (see `shooting.simulate`).

    `controls` holds one `ControlGrid` per phase (times relative to the phase start);
    `options` go to `shooting.simulate` (method, rtol, max_phase_duration, ...).
    """
    phases = stride_phases(model, quad=quad, nquad=nquad)
    return simulate(phases, x0, model.parameter_vector(p), controls=controls,
                    switching="guard", **options)

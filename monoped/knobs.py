"""The plain-data knobs of the homotopy (:class:`Stage`) and of the built-in guess
(:class:`HopGuess`, :class:`Start`): each defined once, with its default and the bounds the
YAML schema validates it against. The library (:mod:`monoped.homotopy`,
:mod:`monoped.guess`) takes these objects, and the schema (:mod:`monoped.config`) builds
them from ``solver.homotopy`` and ``solver.starts`` as they are: no second class, no copy
between the two. A module of its own so that the schema reads them without importing the
solver stack."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Literal


def bounds(lo: float = -math.inf, hi: float = math.inf, *, open_lo: bool = False,
           doc: str = "") -> dict[str, Any]:
    """A field's metadata for the schema: the accepted range [lo, hi] ((lo, hi] with
    ``open_lo``) and its help text."""
    return {"bounds": (lo, hi, open_lo), "doc": doc}


@dataclass(frozen=True)
class PhaseIntervals:
    """Shooting intervals per phase of the stride (flight, stance, flight); iterates as
    the (descent, stance, ascent) triple the stride OCP takes."""

    descent: int = field(default=8, metadata=bounds(1, 1000))
    stance: int = field(default=12, metadata=bounds(1, 1000))
    ascent: int = field(default=8, metadata=bounds(1, 1000))

    def __iter__(self):  # noqa: ANN204 - a tuple's iterator
        return iter((self.descent, self.stance, self.ascent))


@dataclass(frozen=True)
class Stage:
    """One homotopy stage (:mod:`monoped.homotopy`). ``objective``: "cost" (the problem's) or
    "effort"; ``smoothing`` None keeps the problem's; ``parameters``/``durations``:
    "free" or "fixed" (at the stage's start values); ``intervals`` re-grids first;
    ``integration_tolerance`` is what the stage's solution must meet (the integration
    error estimate of :mod:`shooting.accuracy`, state-scale units), strict only where an
    optimum is handed out, loose where a stage only finds the way (inf: unchecked);
    ``tolerance`` and ``constraint_tolerance`` are Ipopt's ``tol`` and ``constr_viol_tol``
    for the stage (None: the solver's): a stage that only finds the way can stop once it is
    close, rather than polish an optimum the next stage moves away from; ``options``: any
    further Ipopt option for the stage, over ``solver.options``; ``restart`` also
    solves the stage afresh (default barrier, no multipliers) beside the warm solve and goes
    on from the better (the warm solve tends to stay in the previous stage's basin). A
    ``solver.homotopy`` entry of the YAML is one of these."""

    name: str = "stage"
    objective: Literal["cost", "effort"] = "cost"
    smoothing: float | None = field(default=None, metadata=bounds(0.0, 100.0, open_lo=True))
    parameters: Literal["free", "fixed"] = "free"
    durations: Literal["free", "fixed"] = "free"
    motor_limits: bool = True
    limit_scale: float = field(default=1.0, metadata=bounds(1.0, 1e6))
    limit_slack: float = field(default=0.0, metadata=bounds(0.0, 1e6))
    proximal_durations: float = field(default=0.0, metadata=bounds(0.0, 1e9))
    intervals: PhaseIntervals | None = None
    max_iterations: int | None = field(default=None, metadata=bounds(0, 1_000_000))
    tolerance: float | None = field(default=None, metadata=bounds(0.0, 1.0, open_lo=True))
    constraint_tolerance: float | None = field(default=None,
                                               metadata=bounds(0.0, 1.0, open_lo=True))
    options: dict[str, int | float | str] = field(default_factory=dict, hash=False)
    integration_tolerance: float = field(default=math.inf,
                                         metadata=bounds(0.0, math.inf, open_lo=True))
    restart: bool = False


@dataclass(frozen=True)
class HopGuess:
    """Knobs of the built-in guess (:mod:`monoped.guess`). ``k_alpha``/``ubar_*`` of None are
    derived from the hop's timing; a number overrides."""

    k_l: float = field(default=25.0, metadata=bounds(1e-4, 1000.0))
    flight_time: float = field(default=0.3, metadata=bounds(0.0, 10.0, open_lo=True))
    stance_fraction: float = field(default=0.8, metadata=bounds(0.0, 10.0, open_lo=True))
    leg_length: float = field(default=1.0, metadata=bounds(0.0, 10.0, open_lo=True))
    speed_margin: float = field(default=1.5, metadata=bounds(1.0, 100.0))
    k_alpha: float | None = field(default=None, metadata=bounds(1e-4, 1000.0))
    ubar_alpha: float | None = field(default=None, metadata=bounds(1e-4, 10.0))
    ubar_l: float | None = field(default=None, metadata=bounds(1e-4, 10.0))

    def but(self, **changes: float) -> HopGuess:
        return replace(self, **changes)


@dataclass(frozen=True)
class Start(HopGuess):
    """One start of the multi-start (a ``solver.starts`` entry of the YAML): the guess's
    knobs, and ``fallback``: tried only when no start before it returned a certified
    optimum."""

    fallback: bool = False


__all__ = ["HopGuess", "PhaseIntervals", "Stage", "Start", "bounds"]

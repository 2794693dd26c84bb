"""The plain-data knobs of the homotopy (:class:`Stage`) and of the built-in guess
(:class:`HopGuess`): one definition of each default, read by the library
(:mod:`monoped.homotopy`, :mod:`monoped.guess`) and by the YAML schema
(:mod:`monoped.config`, which adds only the bounds it validates against). A module of
its own so that the schema reads them without importing the solver stack."""

from __future__ import annotations

from dataclasses import dataclass, replace


@dataclass(frozen=True)
class Stage:
    """One homotopy stage (:mod:`monoped.homotopy`). ``objective``: "cost" (the problem's) or
    "effort"; ``smoothing`` None keeps the problem's; ``parameters``/``durations``:
    "free" or "fixed" (at the stage's start values); ``intervals`` re-grids first;
    ``integration_tolerance`` is what the stage's solution must meet (the integration
    error estimate of :mod:`shooting.accuracy`, state-scale units), strict only where an
    optimum is handed out, loose where a stage only finds the way; ``tolerance`` is Ipopt's
    ``tol`` for the stage (None: the solver's); ``restart`` also solves
    the stage afresh (default barrier, no multipliers) beside the warm solve and goes on
    from the better (the warm solve tends to stay in the previous stage's basin). Every
    default here is also the YAML's (``solver.homotopy`` entries,
    :class:`monoped.config.StageConfig`)."""

    name: str
    objective: str = "cost"
    smoothing: float | None = None
    parameters: str = "free"
    durations: str = "free"
    motor_limits: bool = True
    limit_scale: float = 1.0
    limit_slack: float = 0.0
    proximal_durations: float = 0.0
    intervals: tuple[int, int, int] | None = None
    max_iterations: int | None = None
    integration_tolerance: float = float("inf")
    restart: bool = False
    tolerance: float | None = None   # Ipopt's tol (None: the solver's)


@dataclass(frozen=True)
class HopGuess:
    """Knobs of the built-in guess (:mod:`monoped.guess`). ``k_alpha``/``ubar_*`` of None are
    derived from the hop's timing; a number overrides. Every default here is also the
    YAML's (``solver.starts`` entries, :class:`monoped.config.StartConfig`)."""

    k_l: float = 25.0
    flight_time: float = 0.3
    stance_fraction: float = 0.8
    leg_length: float = 1.0
    speed_margin: float = 1.5
    k_alpha: float | None = None
    ubar_alpha: float | None = None
    ubar_l: float | None = None

    def but(self, **changes: float) -> HopGuess:
        return replace(self, **changes)


__all__ = ["HopGuess", "Stage"]

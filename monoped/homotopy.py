"""The staged homotopy that takes the built-in guess to an optimum of the stride OCP.

A stage is plain data (:class:`Stage`, the YAML's ``solver.homotopy`` entries): which
objective, which parameters and durations are free, whether and how loosely the motor
limits hold, the smoothing of max(., 0), a grid. Each stage starts from the previous
stage's solution (primal, and dual where the NLP is the same), and after each solve the
integration error of the solution is estimated (:mod:`shooting.accuracy`): if it exceeds
the tolerance, the step counts are raised and the stage solved again, so no stage hands
on an optimum of the integrator's error.

Why these stages (the reasoning in full: docs/design.md, Homotopy):

* ``settle``: from the guessed hop, with the guessed morphology fixed, no motor limits and
  the motor effort as cost, the multiple-shooting gaps close; durations are free but held
  near the guess by a proximal term (fixed durations made the guessed hop infeasible;
  free ones drifted to other basins);
* ``limits10`` ... ``limits1``: morphology free, the true cost with max(., 0) smoothed
  wide (eps = 1), the motor limits loosened by a factor that shrinks to 1 (switched on at
  once, the limits made Ipopt report local infeasibility; an additive slack let a series
  motor's no-load speed go to zero);
* ``cost0.1``, ``cost0.01``, ``cost``: the smoothing of max(., 0) tightened to the
  problem's.

A stage before the last only finds the way: one that runs out of Ipopt iterations at a
last iterate that evaluates hands that iterate on (``continue_on_iteration_limit``,
recorded as ``continued``, with its constraint violation) rather than ending the start;
whether the way was found is the last stage's convergence and the certificate's to say.
A stage can run out while still feasible and improving slowly, or slightly infeasible
with the next stage closing the gaps; a feasibility threshold for going on rejected the
second kind without stopping a start whose stages all ran out.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from monoped.knobs import Stage
from monoped.model import Monoped
from monoped.ocp import EFFORT, StrideSpec, stride_ocp
from shooting.accuracy import integration_error, largest, steps_for_tolerance
from shooting.condensing import transcribe
from shooting.guess import Guess, resample
from shooting.layout import ShootingOptions
from shooting.nlp import Nlp
from shooting.solve import OcpResult, SolverOptions, solve


@dataclass
class StageRecord:
    """What one stage did."""

    name: str
    status: str
    success: bool
    iterations: int
    objective: float
    seconds: float
    n_steps: tuple[int | tuple[int, ...], ...]   # per phase: one count, or one per interval
    integration_error: float
    resolves: int
    objective_kind: str = "cost"
    first_evaluation: float = 0.0
    evaluation: float = 0.0
    ipopt: float = 0.0
    attempts: list[dict[str, Any]] = field(default_factory=list)   # restart stages
    chosen: str = "warm"
    continued: bool = False   # unconverged on its iteration limit, its last iterate passed on
    constraint_violation: float = float("nan")   # at the stage's last iterate

    @property
    def passed(self) -> bool:
        """The homotopy went on from this stage."""
        return self.success or self.continued

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__, n_steps=[n if isinstance(n, int) else list(n)
                                            for n in self.n_steps])


@dataclass
class HomotopyResult:
    """The last stage's result and transcription, and the record of every stage."""

    result: OcpResult
    nlp: Nlp
    spec: StrideSpec
    stages: list[StageRecord]
    seconds: float

    @property
    def success(self) -> bool:
        return bool(self.result.success) and all(s.passed for s in self.stages)

    @property
    def objective_is_cost(self) -> bool:
        """The last stage optimized the problem's cost (not the effort)."""
        return bool(self.stages) and self.stages[-1].objective_kind == "cost"

    @property
    def stages_first_evaluation(self) -> float:
        """Seconds of the stages' first evaluations (kernel loading or compiling)."""
        return sum(s.first_evaluation for s in self.stages)

    @property
    def evaluation_seconds(self) -> float:
        return sum(s.evaluation for s in self.stages)

    @property
    def ipopt_seconds(self) -> float:
        return sum(s.ipopt for s in self.stages)


def stage_spec(base: StrideSpec, stage: Stage, guess: Guess) -> StrideSpec:
    """The stride problem of one stage, starting from ``guess``."""
    grids = None if guess.grids is None else tuple(tuple(g.tolist()) for g in guess.grids)
    spec = replace(base, intervals=guess.intervals, grids=grids,
                   objective=EFFORT if stage.objective == "effort" else base.objective,
                   smoothing=base.smoothing if stage.smoothing is None else stage.smoothing,
                   motor_limits=base.motor_limits and stage.motor_limits,
                   limit_scale=stage.limit_scale, limit_slack=stage.limit_slack)
    if stage.parameters == "fixed":
        spec = replace(spec, parameter_lower=tuple(guess.parameters),
                       parameter_upper=tuple(guess.parameters))
    if stage.durations == "fixed":
        spec = replace(spec, durations=tuple((t, t) for t in guess.durations))
    return spec


@dataclass
class _Attempt:
    """One solve of a stage (with its accuracy re-solves)."""

    label: str
    result: OcpResult
    nlp: Nlp
    shoot: ShootingOptions
    iterations: int
    resolves: int
    error: float
    timing: dict[str, float]
    seconds: float

    def summary(self) -> dict[str, Any]:
        return {"start": self.label, "status": self.result.status_name,
                "objective": float(self.result.objective), "iterations": self.iterations,
                "seconds": self.seconds}


def solve_stage(model: Monoped, spec: StrideSpec, stage: Stage, guess: Guess,
                 solver: SolverOptions, shoot: ShootingOptions, max_resolves: int,
                 label: str, previous: Nlp | None = None,
                 continue_barrier: bool = False) -> _Attempt:
    """Solve one stage from ``guess``; re-solve on more steps until its integration error
    meets the stage's tolerance, each re-solve warm from the solution before it
    (:meth:`~shooting.nlp.Nlp.transfer`). ``previous``: the NLP ``guess`` solved, when this
    stage is its re-solve on another discretization (warm from it too);
    ``continue_barrier``: ``guess`` carries this NLP's multipliers already (an optimum
    moved onto a refined grid), and its barrier goes on from theirs as a re-solve's."""
    ts = time.perf_counter()
    iterations, resolves = 0, 0
    timing = {"first_evaluation": 0.0, "evaluation": 0.0, "ipopt": 0.0}
    while True:
        nlp = transcribe(stride_ocp(model, spec), shoot)
        if previous is not None:
            guess = nlp.transfer(previous, guess)
        if stage.proximal_durations > 0.0:
            nlp.set_proximal(guess, durations=stage.proximal_durations)
        opts = replace(solver, max_iterations=solver.max_iterations
                       if stage.max_iterations is None else stage.max_iterations,
                       tolerance=solver.tolerance if stage.tolerance is None
                       else stage.tolerance,
                       constraint_tolerance=solver.constraint_tolerance
                       if stage.constraint_tolerance is None else stage.constraint_tolerance,
                       options={**solver.options, **stage.options})
        if (previous is not None or continue_barrier) and guess.multipliers is not None \
                and guess.multipliers.mu is not None:
            # the same stage on more steps: its optimum moves by the integration error,
            # so the barrier goes on from where it ended; started at warm_start_mu (set
            # for the next stage's other problem) it walks away from the optimum and back
            opts = replace(opts, warm_start_mu=guess.multipliers.mu)
        result = solve(nlp, guess, opts)
        iterations += result.iterations
        for key in timing:
            timing[key] += result.timing[key]
        if not result.success:
            err = float("nan")
            break
        errors = integration_error(nlp.lifted, result.solution)
        err = largest(errors)
        if err <= stage.integration_tolerance or resolves >= max_resolves:
            break
        shoot = replace(shoot, n_steps=steps_for_tolerance(nlp.lifted, errors,
                                                           stage.integration_tolerance))
        guess, previous = result.solution, nlp
        resolves += 1
    return _Attempt(label, result, nlp, shoot, iterations, resolves, err, timing,
                    time.perf_counter() - ts)


def _better(a: _Attempt) -> tuple[bool, float]:
    obj = float(a.result.objective)
    return (not a.result.success, obj if math.isfinite(obj) else math.inf)


def run_homotopy(model: Monoped, base: StrideSpec, guess: Guess, stages: Sequence[Stage],
                 solver: SolverOptions, shooting: ShootingOptions, max_resolves: int = 3,
                 log: Callable[[str], None] | None = None,
                 continue_on_iteration_limit: bool = True,
                 resolve_of: Nlp | None = None) -> HomotopyResult:
    """Run ``stages`` from ``guess``; stops at the first stage that fails (a stage before
    the last that ran out of iterations goes on, module docstring). A ``restart``
    stage is solved twice, warm from the previous stage and afresh (Ipopt's default
    barrier, no multipliers), and the homotopy goes on from the better of the two.
    ``resolve_of``: the NLP ``guess`` is a solution of, when the first stage re-solves it
    on another discretization (it starts warm, as a re-solve on more steps does)."""
    t0 = time.perf_counter()
    records: list[StageRecord] = []
    shoot = shooting
    result = nlp = spec = None
    for k, stage in enumerate(stages):
        if stage.intervals is not None and tuple(stage.intervals) != guess.intervals:
            guess = resample(guess, tuple(stage.intervals))
        spec = stage_spec(base, stage, guess)
        attempts = [solve_stage(model, spec, stage, guess, solver, shoot, max_resolves,
                                 "warm", previous=resolve_of if k == 0 else None)]
        if stage.restart:
            cold = guess.copy()
            cold.multipliers, cold.layout = None, ""
            attempts.append(solve_stage(model, spec, stage, cold, solver, shoot,
                                         max_resolves, "restart"))
        best = min(attempts, key=_better)
        result, nlp, shoot = best.result, best.nlp, best.shoot
        n_steps = tuple(lay.n_steps or 0 for lay in nlp.layouts)
        timing = {k: sum(a.timing[k] for a in attempts) for k in best.timing}
        rec = StageRecord(stage.name, result.status_name, bool(result.success),
                          sum(a.iterations for a in attempts), float(result.objective),
                          sum(a.seconds for a in attempts), n_steps, best.error,
                          best.resolves, stage.objective, **timing,
                          attempts=[a.summary() for a in attempts] if stage.restart else [],
                          chosen=best.label,
                          continued=(not result.success and continue_on_iteration_limit
                                     and k < len(stages) - 1 and _ran_out(result)),
                          constraint_violation=float(result.constraint_violation))
        records.append(rec)
        if log is not None:
            if stage.restart:
                log("  " + "; ".join(f"{a.label}: {a.result.status_name}, f = "
                                     f"{a.result.objective:.6g}, {a.iterations} it"
                                     for a in attempts) + f" -> {best.label}")
            log(f"  stage {rec.name:<12} {rec.status:<28} {rec.iterations:5d} it  "
                f"f = {rec.objective:.6g}  {rec.seconds:6.2f} s  steps {steps_text(n_steps)}"
                f"  int.err {rec.integration_error:.1e}"
                + (f"  (unconverged, violation {rec.constraint_violation:.1e}: its last "
                   "iterate goes on)" if rec.continued else ""))
        if not rec.passed:
            break
        guess = result.solution
    return HomotopyResult(result, nlp, spec, records, time.perf_counter() - t0)


def _ran_out(result: OcpResult) -> bool:
    """Ipopt stopped on its iteration limit at a point that evaluates."""
    return (result.status_name == "Maximum_Iterations_Exceeded"
            and math.isfinite(result.constraint_violation)
            and math.isfinite(float(result.objective)))


def steps_text(n_steps: Sequence[int | Sequence[int]]) -> str:
    """Per phase the step count, or its range over the intervals: ``[4, 4-17, 6]``."""
    parts = [str(n) if isinstance(n, int) else f"{min(n)}-{max(n)}" for n in n_steps]
    return "[" + ", ".join(parts) + "]"


__all__ = ["HomotopyResult", "Stage", "StageRecord", "run_homotopy", "steps_text",
           "stage_spec"]


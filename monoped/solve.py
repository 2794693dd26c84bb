"""`monoped-opt run`: one configuration, cost and speed, solved and certified.

:func:`solve_stride` turns a validated `Config` into the stride OCP (`monoped.ocp`), runs the
homotopy (`monoped.homotopy`) from each multi-start guess (or one final stage from a warm
start), certifies every optimum by re-simulation with events (`shooting.certificate`) plus
the model's own checks, and keeps the best certified one. :func:`write_result` writes
``result.json`` (every number a reader needs, the motion included, so anyone can
re-simulate it with another model) and ``trajectory.npz``.

Model checks added to the generic certificate (MODEL.md section 4):

* ``energy_balance``: over the re-simulated periodic stride, positive motor work =
  damping + negative motor work + collision loss, residual relative to the positive work;
* ``contact_drift`` (reported): the largest |g(q)| of the rolling contact over stance;
* ``peak_friction_ratio`` (reported): the largest |lambda_x| / lambda_y over stance,
  where lambda_y is at least 1 % of its peak (it vanishes at liftoff);
* ``touchdown_foot_velocity`` (reported): the foot's vertical velocity just before the
  re-simulated touchdown (the NLP holds it at ``-touchdown_speed`` or below);
* the exact costs of transport, integrated with max(., 0) on the re-simulated motion.
"""

from __future__ import annotations

import contextlib
import json
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from monoped import kernels as kn
from monoped import signals
from monoped.config import Config
from monoped.discretization import fails_only_where_nodes_help, finer_discretization
from monoped.guess import HopGuess, hop_guess
from monoped.homotopy import HomotopyResult, Stage, run_homotopy, steps_text
from monoped.knobs import Start
from monoped.model import COST_NAMES, Monoped
from monoped.ocp import StrideSpec, stride_ocp
from monoped.parameters import FREE_PARAMETER_NAMES, active_free_parameters
from monoped.stride import PHASE_NAMES
from monoped.studyfolder import RESULT_FILE, TRAJECTORY_FILE
from shooting.certificate import CertificateOptions, certify
from shooting.condensing import transcribe
from shooting.guess import Guess
from shooting.hybrid import control_at
from shooting.layout import ShootingOptions
from shooting.nlp import Nlp
from shooting.refinement import sequence
from shooting.result import Result
from shooting.solve import OcpResult, SolverOptions
from shooting.transcription import EvaluationError

Log = Callable[[str], None]

# a warm step's checkpoints (iteration, constraint violation): still infeasible by more
# than this there, it stops (shooting.solve.SolverOptions.stall)
STALL = ((50, 1e-2), (100, 1e-4))


def _silent(msg: str) -> None:
    return None


def build_model(config: Config) -> Monoped:
    m = config.model
    return Monoped(m.hip, m.leg, damping=m.damping, **m.parameters)


def base_spec(config: Config, model: Monoped) -> StrideSpec:
    """The stride problem of a configuration (the last homotopy stage's)."""
    from monoped.ocp import default_parameter_bounds

    p = config.problem
    c = p.constraints
    lo, hi = default_parameter_bounds(model)
    names = list(FREE_PARAMETER_NAMES)
    for name, fp in config.model.free_parameters.items():
        i = names.index(name)
        if lo[i] == hi[i] == 0.0 and fp.lower is not None and fp.lower != 0.0:
            continue  # an offset the configuration does not have
        if fp.lower is not None:
            lo[i] = fp.lower
        if fp.upper is not None:
            hi[i] = fp.upper
    iv = p.intervals
    return StrideSpec(
        objective=p.cost, velocity=p.velocity, intervals=(iv.descent, iv.stance, iv.ascent),
        smoothing=p.smoothing, leg_length=c.leg_length, motor_position=c.motor_position,
        motor_force=c.motor_force, motor_velocity=c.motor_velocity,
        clearance=c.swing_clearance, touchdown_speed=c.touchdown_speed,
        friction=c.friction_coefficient if c.friction_cone else 0.0,
        parameter_lower=tuple(lo), parameter_upper=tuple(hi))


def stages_of(config: Config) -> tuple[Stage, ...]:
    """The homotopy's stages: the config's ``solver.homotopy`` entries are
    :class:`~monoped.knobs.Stage` objects themselves."""
    return tuple(config.solver.homotopy)


def solver_options(config: Config) -> SolverOptions:
    s = config.solver
    return SolverOptions(tolerance=s.tolerance, constraint_tolerance=s.constraint_tolerance,
                         max_iterations=s.max_iterations,
                         hessian_approximation=s.hessian_approximation,
                         print_level=s.print_level, warm_start_mu=s.warm_start_mu,
                         options=dict(s.options))


def shooting_options(config: Config, n_steps: Any = None) -> ShootingOptions:
    i = config.problem.integrator
    steps = i.steps_per_interval if n_steps is None else n_steps
    return ShootingOptions(method=i.scheme, n_steps=steps, rtol=i.rtol, atol=i.atol,
                           path_samples=config.problem.constraints.samples_per_interval,
                           path_stride=config.problem.constraints.sample_stride,
                           refine_per_interval=i.refine == "interval",
                           transcription=config.problem.transcription,
                           threads=config.solver.threads)


def certificate_options(config: Config) -> CertificateOptions:
    c = config.certificate
    return CertificateOptions(state_tolerance=c.state_tolerance, time_tolerance=c.time_tolerance,
                              constraint_tolerance=c.constraint_tolerance)


def start_knobs(start: Start, model: Monoped, config: Config) -> HopGuess:
    """The guess knobs of one start; an ``initial`` of the config's free parameters wins."""
    knobs: HopGuess = start
    fp = config.model.free_parameters
    for name, attr in (("k_l", "k_l"), ("k_alpha", "k_alpha"), ("ubar_alpha", "ubar_alpha"),
                       ("ubar_l", "ubar_l")):
        if name in fp and fp[name].initial is not None:
            knobs = knobs.but(**{attr: fp[name].initial})
    return knobs


@dataclass
class Candidate:
    """One start's outcome."""

    label: str
    homotopy: HomotopyResult
    certificate: Result | None
    report: dict[str, Any]

    @property
    def certified(self) -> bool:
        return bool(self.report.get("certified"))


@dataclass
class _Job:
    """One start of the multi-start: its guess, discretization and stages."""

    label: str
    guess: Guess
    shoot: ShootingOptions
    stages: tuple[Stage, ...]
    fallback: bool


def _cold_jobs(config: Config, model: Monoped, spec: StrideSpec) -> list[_Job]:
    """The config's starts from the built-in hop guess, each through every stage."""
    stages = stages_of(config)
    jobs = []
    for i, start in enumerate(config.solver.starts):
        guess = hop_guess(model, spec.velocity, spec.intervals,
                          start_knobs(start, model, config))
        jobs.append(_Job(f"start {i + 1}", guess, shooting_options(config), stages,
                         start.fallback))
    return jobs


def solve_stride(config: Config, warm_start: dict[str, Any] | None = None,
                 log: Log = _silent, warm_iterations: int | None = None,
                 first_certified: bool = False, processes: int = 1
                 ) -> tuple[Candidate, list[Candidate]]:
    """Solve and certify (module docstring); returns the best candidate and all of them.
    ``warm_iterations`` caps Ipopt's iterations of a warm start's stage (a study's
    predictor-corrector step: a step that does not converge soon is better halved).
    ``first_certified`` stops the multi-start at its first certified start (a study's
    retry of a point its neighbour's optimum did not reach: any certified optimum will
    do, the basin passes compare it with its neighbours). ``processes`` > 1: the starts
    that are not fallbacks run side by side, the first in this process and the others in
    worker processes (:func:`_side_by_side`); the outcome is the same as one after
    another, their lines are logged in the same order."""
    model = build_model(config)
    spec = base_spec(config, model)
    stages = stages_of(config)
    solver = solver_options(config)
    candidates: list[Candidate] = []
    if warm_start is not None:
        guess = Guess.from_dict(warm_start["solution"], PHASE_NAMES)
        # warm: the multipliers are the point of it, so the last stage does not restart
        final = replace(stages[-1], restart=False) if stages else Stage("cost")
        if warm_iterations is not None:
            final = replace(final, max_iterations=warm_iterations)
            # a study's step: one that is still far from feasible after tens of
            # iterations rarely converges later; it hands over (a half step, another
            # start) at a tenth of the cap's cost
            solver = replace(solver, stall=STALL)
        log(f"warm start from {warm_start.get('source', 'a result')} "
            f"(v = {warm_start.get('velocity')}), one stage")
        jobs = [_Job("warm start", guess, warm_shooting(config, warm_start), (final,), False)]
        # a start without multipliers may name Ipopt options (monoped.warmstart: the
        # barrier started small, next to the given point); the config's own options win
        if warm_start.get("ipopt"):
            solver = replace(solver, options={**warm_start["ipopt"], **solver.options})
    else:
        jobs = _cold_jobs(config, model, spec)
    elsewhere = [] if warm_start is not None or first_certified or processes < 2 else \
        [i for i, job in enumerate(jobs) if not job.fallback][1:]
    with _side_by_side(config, elsewhere, processes) as others:
        for i, job in enumerate(jobs):
            if (job.fallback or first_certified) and any(c.certified for c in candidates):
                continue

            def here(job: _Job = job) -> Candidate:
                return _solve_start(config, model, spec, job, solver, log)

            candidates.append(others[i](model, log, here) if i in others else here())
    best = min(candidates, key=_rank)
    if config.problem.discretization.tolerance is not None:
        # the best optimum whose certificate passed, or failed only where more nodes help
        best = min((c for c in candidates if _refinable(c)), key=_rank, default=best)
    if _refinable(best) and config.problem.discretization.tolerance is not None:
        # a warm start that is a refined optimum of this point goes on with its sequence
        best = _refined_grid(config, model, best, stages[-1] if stages else Stage("cost"),
                             solver, log, refinement_history(warm_start))
        candidates = [best if c.label == best.label else c for c in candidates]
    return best, candidates


def _solve_start(config: Config, model: Monoped, spec: StrideSpec, job: _Job,
                 solver: SolverOptions, log: Log) -> Candidate:
    """One start through its stages, certified (and re-solved on a finer discretization
    where its certificate failed on it), with its report."""
    log(f"{job.label}{' (fallback: no start so far is certified)' if job.fallback else ''}:")
    hom = run_homotopy(model, spec, job.guess, job.stages, solver, job.shoot, log=log,
                       continue_on_iteration_limit=config.solver.continue_on_iteration_limit)
    cert = _certify(config, hom)
    history = []
    final = job.stages[-1]
    # with a grid refinement to come, a failure between the samples is its to fix
    # (more nodes are more samples); without, the discretization of this grid is
    # refined in steps and samples
    refinements = 0 if config.problem.discretization.tolerance is not None else \
        config.certificate.refinements
    for _ in range(refinements):
        finer = finer_discretization(hom.nlp, cert)
        if finer is None:
            break
        history.append(_plain({k: v for k, v in cert.items() if k != "simulation"}))
        log(f"  certificate failed on the discretization ({'; '.join(cert.reasons)}):"
            f" steps {steps_text(finer.n_steps)}, constraint samples "
            f"{list(finer.path_samples or [])}, re-solving the last stage")
        # a re-solve of the optimum on the finer discretization, warm (its barrier
        # going on from the solution's, the samples' multipliers carried by position):
        # the optimum only has to close what slipped between the samples; started
        # afresh, Ipopt wandered off to other, worse optima
        tighter = replace(final, integration_tolerance=final.integration_tolerance / 10,
                          restart=False)
        more = run_homotopy(model, spec, hom.result.solution, (tighter,), solver, finer,
                            log=log, resolve_of=hom.nlp)
        more.stages = hom.stages + more.stages
        more.seconds += hom.seconds
        hom = more
        cert = _certify(config, hom)
    report = stride_report(config, model, hom, cert)
    report["certificate_history"] = history
    cand = Candidate(job.label, hom, cert, report)
    verdict = "certified" if cand.certified else \
        "NOT certified: " + "; ".join(report["certificate"]["reasons"])
    log(f"  -> {report['status']}, COT {report['cot']:.6g} ({verdict}), "
        f"{hom.seconds:.1f} s")
    return cand


@contextlib.contextmanager
def _side_by_side(config: Config, indices: list[int], processes: int
                  ) -> Iterator[dict[int, Callable[[Monoped, Log, Callable[[], Candidate]],
                                                  Candidate]]]:
    """The cold starts ``indices`` submitted to up to ``processes - 1`` worker processes
    (monoped.workers: they die with this one and leave signals to it); per index, the call
    ``wait(model, log, here)`` that waits for that start, logs its lines and makes its
    candidate here. A start whose worker failed is solved here instead (``here()``). The
    workers are shut down on leaving."""
    if not indices:
        yield {}
        return
    from monoped.workers import owned_pool

    pool = owned_pool(min(processes - 1, len(indices)))
    futures = {i: pool.submit(_start_elsewhere, config, i) for i in indices}

    def collect(i: int) -> Callable[[Monoped, Log, Callable[[], Candidate]], Candidate]:
        def wait(model: Monoped, log: Log, here: Callable[[], Candidate]) -> Candidate:
            try:
                lines, outcome = futures[i].result()
            except Exception as err:           # noqa: BLE001 - the start is solved here
                if isinstance(err, signals.Interrupted):
                    raise
                log(f"start {i + 1}: its worker process failed ({type(err).__name__}: "
                    f"{err}); solving it here")
                return here()
            for line in lines:
                log(line)
            return _candidate_of(model, *outcome)
        return wait

    try:
        yield {i: collect(i) for i in indices}
    except BaseException:
        pool.terminate()                 # no waiting for a start nobody will read
        raise
    pool.shutdown(wait=True, cancel_futures=True)


def _start_elsewhere(config: Config, index: int) -> tuple[list[str], tuple[Any, ...]]:
    """A worker's side of :func:`_side_by_side`: cold start ``index`` solved as
    :func:`_solve_start` does, its lines kept, its candidate as plain data (the NLP is
    rebuilt by the caller from its spec and options: its kernels are this process's)."""
    model = build_model(config)
    spec = base_spec(config, model)
    lines: list[str] = []
    cand = _solve_start(config, model, spec, _cold_jobs(config, model, spec)[index],
                        solver_options(config), lines.append)
    hom = cand.homotopy
    return lines, (cand.label, hom.result, hom.spec, hom.nlp.options, hom.stages,
                   hom.seconds, cand.certificate, cand.report)


def _candidate_of(model: Monoped, label: str, result: OcpResult, spec: StrideSpec,
                  shoot: ShootingOptions, stages: list[Any], seconds: float,
                  cert: Result | None, report: dict[str, Any]) -> Candidate:
    """A start solved in a worker as a candidate of this process (its NLP rebuilt)."""
    nlp = transcribe(stride_ocp(model, spec), shoot)
    return Candidate(label, HomotopyResult(result, nlp, spec, stages, seconds), cert, report)


def _refinable(cand: Candidate) -> bool:
    """A converged optimum whose certificate passed or failed only on checks a finer grid
    can pass (nodes, switching times, constraints between the samples), with a COT."""
    if cand.certificate is None or not cand.homotopy.result.success:
        return False
    return cand.certified or fails_only_where_nodes_help(cand.report)


def refinement_history(warm_start: dict[str, Any] | None) -> list[float]:
    """The refinement sequence a warm start ends (its record's values but the last, which
    the warm start's re-solve measures again), or none: only a start that carries its
    record (``discretization``: a study's re-refinement of a point from its own
    optimum) has one; a start from another speed or cost begins its own."""
    record = (warm_start or {}).get("discretization")
    return sequence(record)[:-1] if isinstance(record, dict) else []


def _refined_grid(config: Config, model: Monoped, cand: Candidate, stage: Stage,
                  solver: SolverOptions, log: Log, history: list[float]) -> Candidate:
    """The candidate on the grid its COT is converged in (`monoped.discretization`), with
    ``discretization_error`` and the rounds in its report; ``history``: the values of the
    refinement its grid came from."""
    from monoped.discretization import refine_stride

    log(f"{cand.label}: refining the grid to a COT within "
        f"{config.problem.discretization.tolerance:g} of the continuous-time optimum:")
    hom, cert, record = refine_stride(
        config, model, cand.homotopy, cand.certificate,
        lambda sol, c: _physics(config, model, sol, c), stage, solver,
        certificate_options(config), log, history)
    report = stride_report(config, model, hom, cert)
    report["certificate_history"] = cand.report.get("certificate_history", [])
    report["discretization_error"] = _plain(record.error) if math.isfinite(record.error) \
        else None
    report["discretization"] = _plain(record.to_dict())
    return Candidate(cand.label, hom, cert, report)


def result_scheme(doc: dict[str, Any]) -> str | None:
    """The integrator scheme a result.json was solved with (None: not recorded)."""
    return doc.get("config", {}).get("problem", {}).get("integrator", {}).get("scheme")


def warm_shooting(config: Config, warm_start: dict[str, Any]) -> ShootingOptions:
    """The shooting options of a warm start: the step counts and constraint samples its
    NLP had, where it was integrated with this config's scheme (the NLP is then the one
    its multipliers belong to, and their accuracy is known); else this config's own."""
    own = shooting_options(config)
    if not warm_start.get("n_steps") or \
            result_scheme(warm_start) not in (None, config.problem.integrator.scheme):
        return own
    samples = warm_start.get("constraint_samples") or {}
    return replace(own, n_steps=warm_start["n_steps"],
                   path_samples=samples.get("per_interval", own.path_samples),
                   path_stride=samples.get("stride", own.path_stride))


def _certify(config: Config, hom: HomotopyResult) -> Result | None:
    if not hom.result.success:
        return None
    return certify(hom.nlp, hom.result.solution, certificate_options(config),
                   quad=kn.accounting_quad, nquad=kn.N_ACCOUNTING)


def report_rank(report: dict[str, Any]) -> tuple[bool, float]:
    """Certified first, then the lowest exact COT (none or NaN last); smaller is better."""
    cot = report.get("cot")
    cot = math.inf if cot is None or not math.isfinite(cot) else cot
    return (not report.get("certified"), cot)


# a COT lower by less than this fraction is the same optimum to the solver's tolerance:
# a study keeps the result it has (no files rewritten, nothing handed on)
SAME_OPTIMUM = 1e-4


def lower_basin(new: tuple[bool, float], old: tuple[bool, float]) -> bool:
    """Is the rank ``new`` (`report_rank`) a better optimum than ``old``: certified where
    ``old`` is not, or a COT lower by more than ``SAME_OPTIMUM``?"""
    if new[0] != old[0]:
        return new[0] < old[0]
    return new[1] < old[1] * (1.0 - SAME_OPTIMUM) if math.isfinite(old[1]) else \
        math.isfinite(new[1])


def _rank(c: Candidate) -> tuple:
    """Certified optima first, then converged ones, lowest cost of transport first; of
    starts that failed, the one that got furthest through the homotopy (its reasons are
    the ones worth reporting)."""
    uncertified, cot = report_rank(c.report)
    reached = sum(1 for s in c.homotopy.stages if s.passed)
    return (uncertified, not c.homotopy.success, cot, -reached)


# -- the report -----------------------------------------------------------------------------


def stride_report(config: Config, model: Monoped, hom: HomotopyResult,
                  cert: Result | None) -> dict[str, Any]:
    """Everything result.json holds (module docstring and issue 7's list)."""
    r = hom.result
    sol = r.solution
    v = config.problem.velocity
    names = list(FREE_PARAMETER_NAMES)
    active = [fp.name for fp in active_free_parameters(model.hip, model.leg)]
    out: dict[str, Any] = {
        "configuration": {"hip": model.hip, "leg": model.leg},
        "cost": config.problem.cost,
        "velocity": v,
        "status": r.status_name,
        "success": bool(hom.success),
        "message": r.message,
        "cot_smoothed": float(r.objective) if hom.objective_is_cost else None,
        "parameters": {n: float(sol.parameters[names.index(n)]) for n in active},
        "apex_height": float(sol.states[0][0, kn.Q_Y]),
        "phase_durations": dict(zip(PHASE_NAMES, map(float, sol.durations), strict=True)),
        "stride_time": float(sol.durations.sum()),
        "iterations": int(sum(s.iterations for s in hom.stages)),
        "timing": {"compile": float(hom.stages_first_evaluation),
                   "evaluation": float(hom.evaluation_seconds),
                   "ipopt": float(hom.ipopt_seconds), "total": float(hom.seconds)},
        "stages": [s.to_dict() for s in hom.stages],
        # the kept NLP's (a refinement's last round may be one it rejected)
        "n_steps": [lay.n_steps or 0 for lay in hom.nlp.layouts],
        "constraint_samples": _samples(hom.nlp),
        "intervals": dict(zip(PHASE_NAMES, sol.intervals, strict=True)),
        "constraint_violation": float(r.constraint_violation),
        "binding": list(r.binding[:20]),
        # set by a grid refinement (`monoped.discretization`): the estimated relative
        # distance of the COT from the continuous-time optimum, and the rounds
        "discretization_error": None,
        "discretization": None,
        "coordinates": list(model.coordinates),
        "initial_state": sol.states[0][0].tolist(),
        "controls": {name: {"times": sol.node_times(i).tolist(),
                            "values": sol.controls[i].tolist()}
                     for i, name in enumerate(PHASE_NAMES)},
    }
    out.update(_physics(config, model, sol, cert))
    if cert is None:
        out["certificate"]["reasons"] = _solver_failure(hom)
    return out


def _samples(nlp: Nlp | None) -> dict[str, Any] | None:
    """The constraint samples of the NLP the result solves (a warm start rebuilds it)."""
    if nlp is None:
        return None
    return {"per_interval": nlp.options.path_samples, "stride": nlp.options.path_stride}


def _solver_failure(hom: HomotopyResult, worst: int = 3) -> list[str]:
    """Why no certificate was attempted: the stage that failed, Ipopt's status and the
    constraints furthest from feasible at its last iterate (for an infeasible speed, the
    ones that cannot be met together)."""
    failed = next((s for s in hom.stages if not s.passed), hom.stages[-1] if hom.stages
                  else None)
    where = (f"homotopy stage {hom.stages.index(failed) + 1} ({failed.name!r}) "
             f"stopped with {failed.status} after {failed.iterations} iterations"
             if failed is not None else f"Ipopt stopped with {hom.result.status_name}")
    reasons = [f"the solver did not converge: {where}"]
    w = hom.result.w
    if w is None or not np.all(np.isfinite(w)):
        return reasons
    try:
        vg, vx = hom.nlp.violations(w)
    except EvaluationError as err:
        return reasons + [f"its last iterate cannot be evaluated: {err}"]
    order = np.argsort(-vg)[:worst]
    named = [f"{hom.nlp.row_names[j]} by {vg[j]:.3g}" for j in order if vg[j] > 1e-6]
    if named:
        reasons.append("largest constraint violations at the last iterate: " + ", ".join(named))
    elif hom.result.binding:
        reasons.append("feasible at the last iterate; binding: " +
                       ", ".join(hom.result.binding[:worst]))
    return reasons


def _physics(config: Config, model: Monoped, sol: Guess, cert: Result | None) -> dict[str, Any]:
    """Exact costs, losses, energy balance and contact checks from the re-simulation."""
    nan = float("nan")
    empty = {"cot": nan, "costs": {}, "losses": {}, "positive_work": {},
             "electrical_losses": {}, "energy_balance_residual": nan,
             "resimulation_max_error": nan, "contact_drift": nan, "peak_friction_ratio": nan,
             "touchdown_foot_velocity": nan, "certified": False,
             "certificate": {"success": False, "checks": {},
                             "reasons": []}}   # no certificate: stride_report says why
    if cert is None:
        return empty
    sim = cert.simulation
    checks = {k: _plain(v) for k, v in cert.checks.items()}
    reasons = list(cert.reasons)
    if not checks["phase_sequence"]["passed"]:
        empty["certificate"] = {"success": False, "checks": checks, "reasons": reasons}
        empty["resimulation_max_error"] = float(checks["node_states"]["value"])
        return empty
    p = sol.parameters
    Q = np.sum([ph.q for ph in sim.phases], axis=0)
    acc = dict(zip(kn.ACCOUNTING_NAMES, map(float, Q), strict=True))
    v = config.problem.velocity
    T = float(sim.phases[-1].t1 - sim.phases[0].t0)
    weight = model.fixed.m1 + model.fixed.m2 + model.fixed.m3   # m_o g, g = 1
    td = sim.x_minus[0]
    _, collision = model.impact(td[:model.nq], td[model.nq:], p)
    losses = {"damping_hip": acc["damping_hip"], "damping_leg": acc["damping_leg"],
              "negative_work_hip": acc["negative_work_hip"],
              "negative_work_leg": acc["negative_work_leg"], "collision": float(collision)}
    positive = acc["positive_work_hip"] + acc["positive_work_leg"]
    residual = abs(positive - sum(losses.values())) / max(positive, 1e-12)
    tol = config.certificate.energy_tolerance
    checks["energy_balance"] = {"value": residual, "tolerance": tol,
                                "passed": bool(residual <= tol)}
    if residual > tol:
        reasons.append(f"the energy balance of the re-simulated stride is off by {residual:.3g}"
                       " of the positive motor work")
    drift, friction = _stance_checks(model, sim, sol)
    costs = {name: acc[name] / (weight * v * T) for name in COST_NAMES}
    success = all(c["passed"] for c in checks.values())
    return {
        "cot": costs[config.problem.cost], "costs": costs, "losses": losses,
        "losses_cot": {k: x / (weight * v * T) for k, x in losses.items()},
        "positive_work": {"hip": acc["positive_work_hip"], "leg": acc["positive_work_leg"]},
        "electrical_losses": {"hip": acc["electrical_losses_hip"],
                              "leg": acc["electrical_losses_leg"]},
        "energy_balance_residual": residual,
        "resimulation_max_error": float(checks["node_states"]["value"]),
        "contact_drift": drift, "peak_friction_ratio": friction,
        "touchdown_foot_velocity": model.foot_velocity(td[:model.nq], td[model.nq:]),
        "certified": bool(success),
        "certificate": {"success": bool(success), "checks": checks, "reasons": reasons},
    }


def _stance_checks(model: Monoped, sim: Result, sol: Guess) -> tuple[float, float]:
    stance = sim.phases[1]
    nq = model.nq
    c = model.contact_constraints(stance.x0[:nq], 0.0)[0]
    drift = 0.0
    lam = []
    for t, x in zip(stance.t_steps, stance.x_steps, strict=True):
        drift = max(drift, float(np.abs(model.contact_constraints(x[:nq], c)).max()))
        u = control_at(_grid(sol, 1), t - stance.t0, model.nu)
        lam.append(model.stance_acceleration(x[:nq], x[nq:], u, sol.parameters)[1])
    lam = np.array(lam)
    ok = lam[:, 1] >= 0.01 * lam[:, 1].max()
    ratio = float(np.max(np.abs(lam[ok, 0]) / lam[ok, 1])) if ok.any() else float("nan")
    return drift, ratio


def _grid(sol: Guess, i: int) -> Any:
    from shooting.hybrid import ControlGrid

    return ControlGrid(sol.node_times(i), sol.controls[i])


def _plain(obj: Any) -> Any:
    """JSON-ready: numpy scalars and arrays to Python numbers and lists."""
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj              # a NaN or Infinity: monoped.jsonio writes it as null, saying so


# -- files ----------------------------------------------------------------------------------


def write_text_atomic(path: Path, text: str) -> None:
    """Replace ``path`` in one step: readers (and a resume after kill -9) see the old file
    or the new one, never a torn one (`monoped.commit.replace_file`)."""
    from monoped.commit import replace_file

    replace_file(path, text)


def write_result(out: Path, best: Candidate, candidates: list[Candidate],
                 config_dict: dict[str, Any],
                 extra: dict[str, Any] | None = None,
                 files: dict[str, str | None] | None = None) -> dict[str, Any]:
    """``out/trajectory.npz``, the text ``files`` (name: text, e.g. the resolved config;
    None removes an older file of the name) and ``out/result.json``, written as one set
    (`monoped.outdir.write_files`: together or not at all, the json last, marking a
    finished result; no NaN or Infinity in it, `monoped.jsonio`); ``extra`` fields join
    the json. Returns the json's document."""
    from monoped.jsonio import finite
    from monoped.outdir import write_files

    out.mkdir(parents=True, exist_ok=True)
    sol = best.homotopy.result.solution
    trajectory = None       # no motion to show: never an older result's
    if best.certificate is not None:
        sim = best.certificate.simulation
        u = []
        for ph in sim.phases:
            grid = _grid(sol, ph.index)
            u.append(control_at(grid, ph.t_steps - ph.t0, 2))

        def trajectory(fh: Any) -> None:
            np.savez(fh, t=sim.t, x=np.asarray(sim.x), phase=sim.phase,
                     u=np.concatenate(u), t_events=sim.t_events,
                     coordinates=np.array(best.report["coordinates"]),
                     **{f"nodes_{n}": s for n, s in zip(PHASE_NAMES, sol.states, strict=True)},
                     **{f"controls_{n}": c for n, c in zip(PHASE_NAMES, sol.controls,
                                                           strict=True)})
    doc = dict(best.report)
    doc["starts"] = [{"label": c.label, "status": c.report["status"], "cot": c.report["cot"],
                      "certified": c.certified, "parameters": c.report["parameters"],
                      "seconds": c.homotopy.seconds} for c in candidates]
    doc["chosen_start"] = best.label
    doc["solution"] = sol.to_dict(PHASE_NAMES)
    doc["config"] = config_dict
    doc["written"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
    doc.update(extra or {})
    doc = finite(_plain(doc))
    write_files(out, {TRAJECTORY_FILE: trajectory,
                      **{name: None if text is None else text.encode()
                         for name, text in (files or {}).items()},
                      RESULT_FILE: json.dumps(doc, indent=1, allow_nan=False).encode()})
    return doc


__all__ = ["Candidate", "base_spec", "build_model", "solve_stride", "stride_report",
           "lower_basin", "report_rank", "write_result", "write_text_atomic"]


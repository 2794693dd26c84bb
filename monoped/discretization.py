"""The stride's optimum converged in its shooting grid, with the distance of its COT from
the continuous-time optimum (``problem.discretization``).

A certified optimum on the starting grid (8/12/8 intervals) is refined by
:func:`shooting.refinement.refine`: the intervals where a motor force switches between
its limits, where a bound arc starts or ends, or where the control bends are split, the
optimum is carried onto the new grid with its multipliers, and the last homotopy stage
is solved again from there (warm: tens of iterations, with the integration-accuracy
re-solves of every stage), until the estimated distance of the exact COT from its limit
is within ``tolerance``. Every round's optimum is certified like any other (the exact COT
comes from the certificate's re-simulation with events, and the energy balance must
close); a round that fails or moves to another gait ends the refinement with the round
before it kept, and the record says why.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from monoped import kernels as kn
from monoped.config import Config
from monoped.homotopy import HomotopyResult, Stage, StageRecord, solve_stage, steps_text
from monoped.model import Monoped
from monoped.ocp import StrideSpec, stride_ocp
from monoped.stride import PHASE_NAMES
from shooting.certificate import CertificateOptions, certify
from shooting.condensing import transcribe
from shooting.guess import Guess
from shooting.layout import ShootingOptions, phase_step_counts
from shooting.nlp import Nlp
from shooting.refinement import Discretization, RefinementOptions, refine, with_steps
from shooting.result import Result
from shooting.solve import OcpResult, SolverOptions
from shooting.transcription import MultipleShooting

Physics = Callable[[Guess, Result], dict[str, Any]]

# the certificate's checks a finer discretization (more steps, samples or nodes) can pass
REFINABLE = ("node_states", "sections", "path_constraints", "state_bounds",
             "switching_times")


def fails_only_where_nodes_help(report: dict[str, Any]) -> bool:
    """Did the certificate of ``report`` (a result document) fail, only on checks a finer
    grid can pass (``REFINABLE``: nodes, switching times, constraints between the
    samples), with a finite COT? What a run refines in place of a certified optimum."""
    checks = (report.get("certificate") or {}).get("checks") or {}
    failed = [k for k, c in checks.items() if not c.get("passed")]
    cot = report.get("cot")
    return bool(failed) and all(k in REFINABLE for k in failed) and \
        isinstance(cot, float | int) and math.isfinite(cot)


def finer_discretization(nlp: Nlp, cert: Result | None) -> ShootingOptions | None:
    """The shooting options of a re-solve when the certificate failed only where a finer
    discretization can help, else None: twice the steps in a phase whose nodes, switching
    time or section the re-simulation misses, twice the constraint samples everywhere
    when a path constraint or state bound fails between the samples."""
    if cert is None or cert.success:
        return None
    checks = cert.checks
    if any(not c["passed"] for k, c in checks.items() if k not in REFINABLE):
        return None
    failed = {k: c.get("phase") for k, c in checks.items() if not c["passed"]}
    lays = nlp.layouts
    if any(lay.steps is None for lay in lays):       # error-controlled: nothing to refine
        return None
    steps = [lay.steps.copy() for lay in lays]
    opt = nlp.options
    samples = None if opt.path_samples is None else \
        [int(nlp.lifted.phase_samples(i)) for i in range(len(lays))]
    stride = opt.path_stride

    def denser(i: int) -> None:            # twice the samples of phase i
        samples[i] *= 2
        steps[i] = np.maximum(steps[i], samples[i] + 1)

    if "switching_times" in failed:
        steps = [2 * n for n in steps]
        # the first phase to end off time ended by a guard between samples (lambda_y or
        # the foot's clearance grazing zero): sample its constraints more densely
        sw = checks["switching_times"]
        off = [i for i, (a, b) in enumerate(zip(sw.get("simulated", []), sw.get("nlp", []),
                                                strict=False))
               if abs(a - b) > sw["tolerance"]]
        if off and samples is not None:
            denser(off[0])
    else:
        for phase in {failed.get("node_states"), failed.get("sections")} & set(PHASE_NAMES):
            steps[PHASE_NAMES.index(phase)] *= 2
    # a constraint failing between the samples: every phase sampled twice as densely
    # (a re-solve moves the worst violation to another phase as often as not; samples
    # cost constraint rows only)
    if {"path_constraints", "state_bounds"} & failed.keys():
        stride = None if stride is None else max(1, stride // 2)
        for i in range(len(lays)):
            if samples is None:
                steps[i] *= 2
            else:
                denser(i)
    finer = replace(opt, n_steps=tuple(phase_step_counts(n) for n in steps),
                    path_samples=None if samples is None else tuple(samples),
                    path_stride=stride)
    return None if finer == opt else finer


def refinement_options(config: Config) -> RefinementOptions:
    d = config.problem.discretization
    return RefinementOptions(tolerance=d.tolerance, max_rounds=d.max_rounds,
                             max_intervals=d.max_intervals, confirm=d.confirm)


def spec_on(spec: StrideSpec, grids: list[np.ndarray]) -> StrideSpec:
    """``spec`` on per-phase grids (node times in normalized phase time)."""
    return replace(spec, intervals=tuple(int(g.shape[0] - 1) for g in grids),
                   grids=tuple(tuple(float(t) for t in g) for g in grids))


class StrideGrids:
    """The stride OCP of one optimum on other grids: build its NLP, solve it warm as the
    problem's own stage, measure its exact COT (the three callbacks of
    :func:`shooting.refinement.refine`). ``records`` are the solves' stage records.

    The specs and certificates are looked up by the identity of the NLP and result they
    belong to, and hold that object: an ``id`` is unique only among live objects, and a
    freed round's result handed its certificate to a later round at the same address."""

    def __init__(self, model: Monoped, hom: HomotopyResult, physics: Physics, stage: Stage,
                 solver: SolverOptions, certificate: CertificateOptions,
                 log: Callable[[str], None], refinements: int = 2) -> None:
        self.model, self.hom, self.physics = model, hom, physics
        self.stage = replace(stage, restart=False)
        self.solver, self.options, self.log = solver, certificate, log
        self.refinements = refinements
        self.specs: dict[int, tuple[Nlp, StrideSpec]] = {id(hom.nlp): (hom.nlp, hom.spec)}
        self.certs: dict[int, tuple[OcpResult, Result, dict[str, Any]]] = {}
        self.records: list[StageRecord] = []

    def build(self, grids: list[np.ndarray], steps: tuple[Any, ...]) -> MultipleShooting:
        spec = spec_on(self.hom.spec, grids)
        nlp = transcribe(stride_ocp(self.model, spec), with_steps(self.hom.nlp.options, steps))
        self.specs[id(nlp)] = (nlp, spec)
        return nlp

    def spec(self, nlp: Nlp) -> StrideSpec | None:
        """The stride spec ``nlp`` was built from (None: not built here)."""
        hit = self.specs.get(id(nlp))
        return hit[1] if hit is not None and hit[0] is nlp else None

    def certificate(self, result: OcpResult) -> Result | None:
        """The certificate measured of ``result`` here (None: not measured)."""
        hit = self.certs.get(id(result))
        return hit[1] if hit is not None and hit[0] is result else None

    def resolve(self, nlp: MultipleShooting, guess: Guess) -> tuple[MultipleShooting,
                                                                   OcpResult]:
        """Solve warm on ``nlp``'s grid; where the certificate then fails only on the
        discretization (nodes, switching times, constraints between the samples), again on
        more steps or samples (:func:`finer_discretization`), as a start's last stage."""
        spec = self.spec(nlp)
        assert spec is not None, "resolve takes an NLP built here"
        name = f"refine{len(self.records) + 1}"
        att = self._stage(spec, self.stage, guess, nlp.options, name, None)
        for _ in range(self.refinements):
            c, phys = self._certify(att.nlp, att.result)
            finer = None if phys["certified"] or not att.result.success else \
                finer_discretization(att.nlp, c)
            if finer is None:
                break
            tighter = replace(self.stage, integration_tolerance=self.stage.integration_tolerance
                              / 10.0)
            att = self._stage(spec, tighter, att.result.solution, finer, name, att.nlp)
        return att.nlp, att.result

    def _stage(self, spec: StrideSpec, stage: Stage, guess: Guess, shoot: ShootingOptions,
               name: str, previous: Nlp | None) -> Any:
        att = solve_stage(self.model, spec, stage, guess, self.solver, shoot, 3, name,
                           previous=previous, continue_barrier=previous is None)
        n_steps = tuple(lay.n_steps or 0 for lay in att.nlp.layouts)
        rec = StageRecord(name, att.result.status_name, bool(att.result.success),
                          att.iterations, float(att.result.objective), att.seconds, n_steps,
                          att.error, att.resolves, stage.objective, **att.timing)
        self.records.append(rec)
        self.specs[id(att.nlp)] = (att.nlp, spec)
        self.log(f"  stage {rec.name:<12} {rec.status:<28} {rec.iterations:5d} it  "
                 f"f = {rec.objective:.6g}  {rec.seconds:6.2f} s  intervals "
                 f"{'/'.join(str(lay.N) for lay in att.nlp.layouts)}  steps "
                 f"{steps_text(n_steps)}")
        return att

    def _certify(self, nlp: MultipleShooting, result: OcpResult
                 ) -> tuple[Result, dict[str, Any]]:
        hit = self.certs.get(id(result))
        if hit is None or hit[0] is not result:
            c = certify(nlp, result.solution, self.options, quad=kn.accounting_quad,
                        nquad=kn.N_ACCOUNTING)
            hit = (result, c, self.physics(result.solution, c))
            self.certs[id(result)] = hit
        return hit[1], hit[2]

    def measure(self, nlp: MultipleShooting, result: OcpResult) -> tuple[float, Result]:
        c, phys = self._certify(nlp, result)
        value = float(phys["cot"]) if phys["certified"] else math.nan
        return value, Result(success=bool(phys["certified"]), simulation=c.simulation,
                             reasons=phys["certificate"]["reasons"])

    def kept(self, nlp: MultipleShooting, result: OcpResult, seconds: float
             ) -> HomotopyResult:
        """The homotopy result of a solve made here (its stages followed by the rounds)."""
        out = self.hom if result is self.hom.result else HomotopyResult(
            result, nlp, self.spec(nlp) or self.hom.spec, self.hom.stages,
            self.hom.seconds)
        out.stages = list(self.hom.stages) + self.records
        out.seconds = self.hom.seconds + seconds
        return out


def refine_stride(config: Config, model: Monoped, hom: HomotopyResult, cert: Result,
                  physics: Physics, stage: Stage, solver: SolverOptions,
                  certificate: CertificateOptions, log: Callable[[str], None],
                  history: list[float] | None = None
                  ) -> tuple[HomotopyResult, Result, Discretization]:
    """Refine the grid of an optimum (module docstring), each round solved as ``stage``
    (the problem's own: the homotopy's last). ``physics(solution, certificate)`` is the
    model's report of a re-simulation (its ``cot`` and ``certified``). Returns the kept
    round's homotopy result (its stages followed by one record per round) and
    certificate, and the refinement's record. ``history``: the values of the refinement
    that made ``hom``'s grid, to go on with (:func:`shooting.refinement.refine`)."""
    t_start = time.perf_counter()
    grids = StrideGrids(model, hom, physics, stage, solver, certificate, log,
                        config.certificate.refinements)
    first = physics(hom.result.solution, cert)
    value = float(first["cot"]) if first["certified"] else math.nan
    nlp, result, _, record = refine(hom.nlp, hom.result, grids.build, grids.resolve,
                                    grids.measure, refinement_options(config), value,
                                    Result(success=bool(first["certified"]),
                                           simulation=cert.simulation), history or ())
    kept = grids.kept(nlp, result, time.perf_counter() - t_start)
    err = record.error
    log(f"  grid {'/'.join(str(lay.N) for lay in nlp.layouts)}: estimated distance of the "
        f"COT from the continuous-time optimum "
        f"{'unknown' if not math.isfinite(err) else f'{err:.2g}'} ({record.reason})")
    measured = grids.certificate(result)
    return kept, cert if measured is None else measured, record


__all__ = ["REFINABLE", "StrideGrids", "finer_discretization", "refine_stride",
           "refinement_options", "spec_on"]

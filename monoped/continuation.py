"""One point of a study, solved from plain data: a predictor-corrector step along the speed.

A study's unit of parallel work is one point (configuration, cost, speed) with the starts
it is given: a *donor* (a certified optimum of the same problem at a neighbouring speed,
primal and dual), *alternates* (certified optima of other costs at this speed: the
constraints do not depend on the cost, so their motions are feasible here; primal only),
and whether the built-in guess may be tried. :func:`solve_task` takes and returns plain
data (no files), so it runs in a local process, on a Dask worker or inline, and the
process that called it writes what comes back (:mod:`monoped.study`).

From a donor at speed v0 the step to v is predicted along the tangent of the donor's
optimum (d(solution, multipliers)/dv from its KKT system, :mod:`shooting.parametric`,
stored with the donor as ``tangent``) where the tangent is trusted for that step
(:func:`trusted_step`; else the donor's optimum as it is) and corrected by one warm
Ipopt stage capped at
``study.warm_iterations`` iterations, so a step that does not converge costs tens of
iterations, not the solver's 500. A failed step is halved (``study.step_halvings``
times): the midpoint is solved first, its own tangent computed, and the step resumed
from there. Then the alternates, then (if allowed) the full multi-start homotopy.
Every attempt is recorded; the best certified optimum comes back with its result
files' contents.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from monoped.config import Config, config_from_dict, config_to_dict
from monoped.solve import (
    Candidate,
    build_model,
    lower_basin,
    report_rank,
    solve_stride,
    write_result,
)
from monoped.stride import PHASE_NAMES
from monoped.studyfolder import TRAJECTORY_FILE
from shooting.guess import Guess, Multipliers
from shooting.parametric import ParametricSensitivity

TANGENT_RESIDUAL = 1e-3   # the relative residual of a tangent's KKT solve still used
TANGENT_STEPS = (0.1, 0.05, 0.025)   # the speed steps a tangent may be trusted for


def point_config(base: Config, configuration: str, cost: str, v: float) -> Config:
    """``base`` with the point's actuator layout, cost and speed."""
    hip, leg = configuration.split("/")
    return dataclasses.replace(
        base, model=dataclasses.replace(base.model, hip=hip, leg=leg),
        problem=dataclasses.replace(base.problem, cost=cost, velocity=v))


# -- where a start comes from ----------------------------------------------------------------
# An attempt's *origin* is plain data: ``kind`` (``cold``: the built-in guess; ``warm``: a
# neighbour's optimum at ``velocity``; ``cross``: another ``cost``'s optimum at this
# speed; ``committed``: the point's own committed motion.json; ``study``: another
# ``study`` folder's optimum; ``refine``: the point's optimum on the starting grid), the
# donor's ``cot`` (a donor improved since is a new start; for a neighbour's or another
# cost's optimum, its COT on the starting grid: :func:`coarse_cot`), and what only
# describes the attempt: ``pass`` (a basin pass), ``retry``, ``steps`` (the half steps on
# the way). A resume compares origins (:func:`start_key`), never the words
# :func:`origin_label` shows.
DESCRIPTIVE = ("pass", "retry", "steps")


def donor_cot(cot: float) -> float:
    """A donor's COT as origins hold it: 6 significant digits (a donor improved by less is
    the same start)."""
    return float(f"{cot:.6g}")


def coarse_cot(doc: Mapping[str, Any]) -> float:
    """The COT a start from the optimum ``doc`` is known by: that of its optimum on the
    starting grid where its grid was refined since (the first value of its refinement's
    record), else its own. The sweeps and basin passes fit a refined donor back onto the
    starting grid, so its refinement does not make it another start: a resume after the
    refinement phase would otherwise walk every failed speed again from the refined
    donors (minutes of steps that fail as before)."""
    record = doc.get("discretization")
    if isinstance(record, Mapping):
        history, rounds = record.get("history") or [], record.get("rounds") or []
        first = history[0] if history else \
            rounds[0].get("value") if rounds and isinstance(rounds[0], Mapping) else None
        if isinstance(first, int | float) and math.isfinite(first):
            return float(first)
    return float(doc["cot"])


def warm_origin(donor: Mapping[str, Any], **describe: Any) -> dict[str, Any]:
    """A start from a neighbour's optimum ``donor`` (a result or motion document)."""
    return {"kind": "warm", "velocity": float(donor["velocity"]),
            "cot": donor_cot(coarse_cot(donor)), **describe}


def start_key(origin: Mapping[str, Any] | None) -> str | None:
    """What makes two starts the same start (their origins without the descriptive
    keys), as a hashable text; None for a record without an origin."""
    if not isinstance(origin, Mapping):
        return None
    return json.dumps({k: v for k, v in origin.items() if k not in DESCRIPTIVE},
                      sort_keys=True)


_NUMBER = r"[-+0-9.eE]+"
_COT = rf"(?: \(COT (?P<cot>{_NUMBER})\))?"
# the labels of attempts written before origins were recorded, and the origin each names
_LEGACY = [(re.compile(pattern), kind) for pattern, kind in (
    (rf"warm from v = (?P<velocity>{_NUMBER}){_COT}", "warm"),
    (rf"from the (?P<cost>\w+) solution at this speed{_COT}", "cross"),
    (rf"its committed motion\.json{_COT}", "committed"),
    (rf"grid refinement(?: \(coarse COT (?P<cot>{_NUMBER})\))?", "refine"),
    (r"built-in guess", "cold"),
    (rf"from (?P<study>\S+){_COT}", "study"))]


def attempt_origin(record: Mapping[str, Any]) -> dict[str, Any] | None:
    """An attempt record's origin; for a record written before origins were recorded
    (attempts.json of an older study folder), the origin its label spelled out then (read
    once, so such a folder resumes without repeating its starts); None if neither."""
    if isinstance(record.get("origin"), Mapping):
        return dict(record["origin"])
    label = record.get("label")
    if not isinstance(label, str):
        return None
    text = label.removeprefix("retry: ").removeprefix("neighbour pass: ")
    text = re.split(r": half step to v = | via v = ", text)[0]
    for pattern, kind in _LEGACY:
        if (m := pattern.fullmatch(text)) is not None:
            origin: dict[str, Any] = {"kind": kind, **{
                k: float(v) if k in ("velocity", "cot") else v
                for k, v in m.groupdict().items() if v is not None}}
            return origin
    return None


def origin_label(origin: Mapping[str, Any]) -> str:
    """An attempt's start in words (progress lines, attempts.json's ``label``)."""
    kind = origin.get("kind")
    cot = f" (COT {origin['cot']:.6g})" if isinstance(origin.get("cot"), float | int) else ""
    if kind == "warm":
        text = f"warm from v = {origin['velocity']:g}{cot}"
    elif kind == "cross":
        text = f"from the {origin['cost']} solution at this speed{cot}"
    elif kind == "committed":
        text = f"its committed motion.json{cot}"
    elif kind == "study":
        text = f"from {origin['study']}{cot}"
    elif kind == "refine":
        text = "grid refinement" + (f" (coarse COT {origin['cot']:.6g})" if cot else "")
    else:
        text = "built-in guess"
    if origin.get("pass"):
        text = f"{origin['pass']} pass: {text}"
    if origin.get("retry"):
        text = f"retry: {text}"
    for step, v in origin.get("steps") or ():
        text += f": half step to v = {v:g}" if step == "half" else f" via v = {v:g}"
    return text


def _stepped(origin: Mapping[str, Any], step: str, v: float) -> dict[str, Any]:
    return {**origin, "steps": [*(origin.get("steps") or ()), [step, v]]}


def warm_document(doc: dict[str, Any], with_multipliers: bool = True) -> dict[str, Any]:
    """A result document as a warm start (primal and dual, or primal only)."""
    warm = {"solution": dict(doc["solution"]), "n_steps": doc.get("n_steps"),
            "constraint_samples": doc.get("constraint_samples"),
            "config": doc.get("config", {}), "velocity": doc.get("velocity"),
            "source": f"{doc.get('cost')} at v = {doc.get('velocity')}"}
    if doc.get("ipopt"):
        warm["ipopt"] = doc["ipopt"]
    if not with_multipliers:
        warm["solution"].pop("multipliers", None)
    return warm


# -- the predictor ------------------------------------------------------------------------


def tangent_document(cand: Candidate, config: Config,
                     sens: ParametricSensitivity | None = None) -> dict[str, Any] | None:
    """d(solution, multipliers)/dv of a converged candidate, as a solution document (the
    same keys as ``result.json``'s ``solution``, plus the KKT solve's relative residual),
    from ``sens`` (a sensitivity whose first parameter is the velocity) or computed; None
    where the KKT system at the optimum gives no usable tangent (its linear solve off by
    more than ``TANGENT_RESIDUAL``, or an evaluation failed)."""
    from monoped.sensitivity import velocity_tangent

    hom = cand.homotopy
    if not hom.result.success or hom.result.solution.multipliers is None:
        return None
    if sens is None:
        try:
            sens = velocity_tangent(build_model(config), hom)
        except (ArithmeticError, ValueError, RuntimeError, np.linalg.LinAlgError):
            return None
    if not sens.kkt_residual <= TANGENT_RESIDUAL or not np.all(np.isfinite(sens.dw[:, 0])):
        return None
    nlp = hom.nlp
    d = nlp.unpack(sens.dw[:, 0])
    dm = sens.dmultipliers
    d.multipliers = Multipliers(dm.constraints[:, 0], dm.lower[:, 0], dm.upper[:, 0], None)
    d.layout = nlp.layout_key
    doc = d.to_dict(PHASE_NAMES)
    doc["kkt_residual"] = float(sens.kkt_residual)
    doc["singular"] = bool(sens.singular)
    doc["second_order"] = sens.second_order
    doc["trusted_step"] = trusted_step(sens)
    return doc


def trusted_step(sens: ParametricSensitivity) -> float:
    """The largest speed step the tangent is trusted for: none unless the optimum meets
    the second-order conditions with its active set held (the KKT matrix's inertia), then
    the largest of ``TANGENT_STEPS`` up and down which the first-order step neither
    violates a dropped constraint nor releases a held one. Past an active-set change the
    tangent points the wrong way: on the default problem a 0.1 step predicted 23 rows
    violated, and started from the prediction the corrector took 121 iterations where
    the plain optimum took 30."""
    if sens.second_order is not True:
        return 0.0
    for dv in TANGENT_STEPS:
        if not any(v for d in (dv, -dv) for v in sens.changes(d).values()):
            return dv
    return 0.0


def predicted(donor: dict[str, Any], v: float, use_tangent: bool) -> dict[str, Any]:
    """The donor as a warm start for speed ``v``: its solution moved along its tangent by
    v - v_donor (bound multipliers kept non-negative) where the step is within the
    tangent's ``trusted_step``, else as it is."""
    warm = warm_document(donor)
    tangent = donor.get("tangent")
    dv = v - float(donor["velocity"])
    if not use_tangent or not tangent or abs(dv) > tangent.get("trusted_step", 0.0) + 1e-12:
        return warm
    base = Guess.from_dict(donor["solution"], PHASE_NAMES)
    rate = Guess.from_dict(tangent, PHASE_NAMES)
    out = Guess([s + dv * r for s, r in zip(base.states, rate.states, strict=True)],
                [c + dv * r for c, r in zip(base.controls, rate.controls, strict=True)],
                base.parameters + dv * rate.parameters, base.durations + dv * rate.durations)
    if base.multipliers is not None and rate.multipliers is not None and \
            base.layout == rate.layout:
        bm, rm = base.multipliers, rate.multipliers
        out.multipliers = Multipliers(bm.constraints + dv * rm.constraints,
                                      np.maximum(bm.lower + dv * rm.lower, 0.0),
                                      np.maximum(bm.upper + dv * rm.upper, 0.0), bm.mu)
        out.layout = base.layout
    elif base.multipliers is not None:
        out.multipliers, out.layout = base.multipliers, base.layout
    warm["solution"] = out.to_dict(PHASE_NAMES)
    warm["source"] += " along its tangent"
    warm["predictor"] = "tangent"
    return warm


# -- one point ----------------------------------------------------------------------------


@dataclasses.dataclass
class _Outcome:
    """One attempt: its record, and the candidate (for the best one's files)."""

    record: dict[str, Any]
    best: Candidate | None = None
    candidates: list[Candidate] = dataclasses.field(default_factory=list)
    config: Config | None = None

    @property
    def certified(self) -> bool:
        return bool(self.record["certified"])

    @property
    def converged(self) -> bool:
        return self.best is not None and bool(self.best.homotopy.result.success)


def _attempt(cfg: Config, warm: dict[str, Any] | None, origin: Mapping[str, Any],
             max_iterations: int | None, first_certified: bool = False) -> _Outcome:
    t0 = time.perf_counter()
    label, origin = origin_label(origin), dict(origin)
    try:
        best, cands = solve_stride(cfg, warm, warm_iterations=max_iterations,
                                   first_certified=first_certified)
    except Exception as err:  # noqa: BLE001 - one start's failure must not stop the point
        return _Outcome({"label": label, "origin": origin, "status": "error",
                         "certified": False, "cot": None,
                         "seconds": time.perf_counter() - t0, "iterations": 0,
                         "velocity": cfg.problem.velocity,
                         "reasons": [f"{type(err).__name__}: {err}"]})
    rep = best.report
    predictor = None if warm is None else warm.get("predictor", "previous")
    return _Outcome({"label": label, "origin": origin, "status": rep["status"],
                     "certified": rep["certified"],
                     "cot": rep["cot"], "seconds": time.perf_counter() - t0,
                     "iterations": rep["iterations"], "velocity": cfg.problem.velocity,
                     "reasons": rep["certificate"]["reasons"], "start": best.label,
                     "predictor": predictor}, best, cands, cfg)


def _donor_of(out: _Outcome, use_tangent: bool) -> dict[str, Any]:
    """An attempt's optimum as a donor document for the next step."""
    rep = out.best.report
    sol = out.best.homotopy.result.solution
    doc = {"solution": sol.to_dict(PHASE_NAMES), "n_steps": rep["n_steps"],
           "constraint_samples": rep["constraint_samples"], "config": config_to_dict(out.config),
           "velocity": out.config.problem.velocity, "cot": rep["cot"],
           "cost": out.config.problem.cost}
    if use_tangent:
        doc["tangent"] = tangent_document(out.best, out.config)
    return doc


def _continue(cfg: Config, donor: dict[str, Any], v: float, origin: Mapping[str, Any],
              halvings: int, cap: int, use_tangent: bool, log: list[_Outcome]) -> _Outcome:
    """The predictor-corrector step from ``donor`` to ``v`` (module docstring)."""
    out = _attempt(cfg, predicted(donor, v, use_tangent), origin, cap)
    log.append(out)
    if out.certified or halvings <= 0:
        return out
    v0 = float(donor["velocity"])
    mid_v = round(0.5 * (v0 + v), 12)
    mid_cfg = dataclasses.replace(cfg, problem=dataclasses.replace(cfg.problem,
                                                                   velocity=mid_v))
    mid = _continue(mid_cfg, donor, mid_v, _stepped(origin, "half", mid_v), halvings - 1,
                    cap, use_tangent, log)
    if not mid.converged:
        return out
    nxt = _donor_of(mid, use_tangent)
    again = _attempt(cfg, predicted(nxt, v, use_tangent), _stepped(origin, "via", mid_v),
                     cap)
    log.append(again)
    return again


def _fitted(doc: dict[str, Any], cfg: Config, origin: Mapping[str, Any],
            log: list[_Outcome], own_grid: bool = False) -> dict[str, Any] | None:
    """A start document fitted to the point's config (`monoped.warmstart.warm_start_for`:
    a committed motion's nodes re-simulated, a solution with other interval counts, of
    another study, interpolated onto this grid; with ``own_grid`` a motion stays on its
    own grid); None, with the attempt recorded as failed, where it does not fit. A
    solution with this grid's interval counts (this study's own) is handed on as it is."""
    from monoped.config import ConfigError
    from monoped.motion import is_motion
    from monoped.warmstart import warm_start_for

    iv = cfg.problem.intervals
    phases = (doc.get("solution") or {}).get("phases") or {}
    counts = tuple(len((phases.get(ph) or {}).get("states") or ()) - 1 for ph in PHASE_NAMES)
    if not is_motion(doc) and (own_grid or counts == (iv.descent, iv.stance, iv.ascent)):
        return doc
    try:
        return warm_start_for(doc, cfg, lambda message: None, own_grid=own_grid)
    except ConfigError as err:
        log.append(_Outcome({"label": origin_label(origin), "origin": dict(origin),
                             "status": "error", "certified": False,
                             "cot": None, "seconds": 0.0, "iterations": 0,
                             "velocity": cfg.problem.velocity, "reasons": [str(err)]}))
        return None


def solve_task(task: dict[str, Any]) -> dict[str, Any]:
    """Solve one point (module docstring). ``task``: ``config`` (a config document),
    ``source``, ``configuration``, ``cost``, ``velocity``; starts, each with its origin
    (the module's origins): ``committed`` [origin, the point's own committed motion.json]
    (tried first), ``donor`` (a result or a motion document, or None), its
    ``donor_origin`` and ``halvings`` (default ``study.step_halvings``), ``alternates``
    [[origin, document], ...], ``cold`` (may the built-in guess be tried),
    ``cold_origin``; ``stop_at_first``: stop at
    the first certified start (a sweep) or try every start (a basin pass); ``incumbent``:
    the point's result so far as [uncertified, COT] (nothing is returned that would not
    replace it). Returns
    ``attempts`` (one record per solve, intermediate half steps included) and ``best``:
    None, or {``result``: the result document, ``trajectory``: the trajectory file's
    bytes or None} of the best optimum of this task (certified first, lowest COT).
    ``refine``: a result document whose grid is to be refined (the config's
    ``problem.discretization``), warm from its optimum; ``refine_origin`` its origin."""
    config = config_from_dict(task["config"], source=task.get("source", "<task>"))
    v = float(task["velocity"])
    cfg = point_config(config, task["configuration"], task["cost"], v)
    s = config.study
    use_tangent = s.predictor == "tangent"
    stop = task.get("stop_at_first", True)
    log: list[_Outcome] = []
    finals: list[_Outcome] = []
    if task.get("refine") is not None:
        # the point's certified optimum, its grid refined (a warm re-solve on its own grid
        # first: a few iterations); a committed motion.json (a clean checkout's) is
        # re-simulated on its own grid, primal only
        origin = task.get("refine_origin", {"kind": "refine"})
        start = _fitted(task["refine"], cfg, origin, log, own_grid=True)
        if start is not None:
            start = warm_document(start)
            # a refined optimum refined again goes on with its sequence
            start["discretization"] = task["refine"].get("discretization")
            finals.append(_attempt(cfg, start, origin, None))
            log.append(finals[-1])
    if task.get("committed"):
        origin, doc = task["committed"]
        start = _fitted(doc, cfg, origin, log)
        if start is not None:
            out = _attempt(cfg, start, origin, s.warm_iterations)
            log.append(out)
            finals.append(out)
    donor = None if task.get("donor") is None or (stop and any(o.certified for o in finals)) \
        else _fitted(task["donor"], cfg, task["donor_origin"], log)
    if donor is not None:
        halvings = task.get("halvings", s.step_halvings)
        finals.append(_continue(cfg, donor, v, task["donor_origin"], halvings,
                                s.warm_iterations, use_tangent, log))
    for origin, doc in task.get("alternates", []):
        if stop and any(o.certified for o in finals):
            break
        # another cost's optimum, on its own grid (a refined one: onto this one)
        start = _fitted(doc, cfg, origin, log)
        if start is None:
            continue
        out = _attempt(cfg, warm_document(start, with_multipliers=False), origin,
                       s.warm_iterations)
        log.append(out)
        finals.append(out)
    if task.get("cold") and not any(o.certified for o in finals):
        # a seed tries every start (the chain's basin); a retry stops at its first
        # certified one
        out = _attempt(cfg, None, task.get("cold_origin", {"kind": "cold"}), None,
                       first_certified=task.get("donor") is not None)
        log.append(out)
        finals.append(out)
    candidates = [o for o in finals if o.best is not None]
    best = min(candidates, key=lambda o: report_rank(o.best.report), default=None)
    # the point's result so far (the caller's), as (uncertified, COT): no files for an
    # optimum that would not replace it (they cost a KKT factorization)
    incumbent = tuple(task.get("incumbent") or (True, math.inf))
    if best is not None and task.get("refine") is None and \
            not lower_basin(report_rank(best.best.report), incumbent):
        best = None
    return {"attempts": [o.record for o in log],
            "best": None if best is None else _files(best, use_tangent)}


def _files(out: _Outcome, use_tangent: bool) -> dict[str, Any]:
    """The result document (with the tangent and the sensitivities of a certified
    optimum: one KKT factorization for both) and the trajectory file's bytes, made in a
    scratch folder."""
    extra: dict[str, Any] = {"start": out.record["label"], "origin": out.record["origin"]}
    if out.certified:
        extra["sensitivities"], sens = _sensitivities(out)
        if use_tangent:
            extra["tangent"] = tangent_document(out.best, out.config, sens)
    with tempfile.TemporaryDirectory(prefix="monoped-point-") as tmp:
        folder = Path(tmp)
        doc = write_result(folder, out.best, out.candidates, config_to_dict(out.config),
                           extra=extra)
        npz = folder / TRAJECTORY_FILE
        trajectory = npz.read_bytes() if npz.exists() else None
    return {"result": doc, "trajectory": trajectory}


def _sensitivities(out: _Outcome) -> tuple[dict[str, Any], ParametricSensitivity | None]:
    """result.json's ``sensitivities`` of a certified optimum and the velocity's
    sensitivity behind them (:func:`monoped.point_sensitivities.optimum_sensitivities`)."""
    from monoped.point_sensitivities import optimum_sensitivities

    return optimum_sensitivities(out.config, out.best)


__all__ = ["attempt_origin", "coarse_cot", "donor_cot", "origin_label", "point_config",
           "predicted", "solve_task", "start_key", "tangent_document", "warm_document",
           "warm_origin"]

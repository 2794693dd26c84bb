"""`monoped-opt study`: configurations x costs x velocities, in one launch, resumable.

The problems of a study come in *chains*, one per (configuration, cost), along the speed
grid. This process (the client) plans and writes; the solves are *tasks*, one point each
(:func:`monoped.continuation.solve_task`: plain data in, plain data out), on any
``concurrent.futures``-style executor: a local process pool (``study.workers``), Dask
distributed (``study.scheduler``; workers need no shared file system: results travel
back and the client writes them) or in this process.

1. **Seeds.** Every chain is solved from the built-in guess (the full homotopy,
   multi-start) at the grid speed nearest ``study.start_velocity`` and at those nearest
   ``study.seed_velocities``. Each seed owns the speeds up to halfway to the next seed.
2. **Sweeps.** From each certified seed, a sweep up and one down its segment: each next
   speed is a predictor-corrector step from the last certified optimum (its tangent,
   a capped warm stage, halved on failure), then another cost's certified solution at
   that speed (the constraints do not depend on the cost), then the built-in guess (up
   to its first certified start). Once a speed has failed from the built-in guess too,
   the speeds after it get the warm starts only, until one is certified. After
   ``study.give_up_after`` failed speeds in a row past the sweep's first certified one
   (or, after a failed seed, once the sweep the other way has certified one: the basin
   passes carry its optimum on), the rest of the segment is reported as not attempted.
3. **Basins.** A sweep follows one basin of local optima. After the sweeps, every point
   is warm-started from each certified neighbour optimum it was not tried from (the same
   chain one grid step either way, primal and dual; the other costs at its speed, primal
   only), and from the certified optimum at the same point in each folder of
   ``study.basin_from`` (another study: a variant's base). The better certified optimum
   is kept, better meaning a COT lower by more than ``monoped.solve.SAME_OPTIMUM`` (less
   is the same optimum to the solver's tolerance, and replaces nothing; a task returns
   no files for it). The passes repeat while one
   improves (at most ``study.neighbour_passes`` times; 0: only failing or spiking
   points, once). The summary reports how many points such starts improved and by how
   much.

Every attempt of a point is kept in its ``attempts.json``; its best certified optimum
(lowest COT) is its ``result.json`` with ``trajectory.npz`` and, when certified, the
small ``motion.json`` (the optimal motion and morphology, for re-simulation with another
model), written as one set the moment it is known; one row is appended to
``index.csv``. A killed study loses at most the solves in flight: the same command
resumes (points with a ``result.json`` are not solved again). Only the motion.json
and attempts.json files are committed. A point that has a motion.json but no result.json
(a clean clone) is, when its grid was refined, its committed optimum: a resume solves it
no more on the starting grid and goes on with its refinement from it on its own grid
where that is not converged (:func:`committed_optimum`); an unrefined one is first
started from (its nodes re-simulated, onto this config's grid and model,
`monoped.warmstart`), then from the sweep's starts; ``study.basin_from`` reads another
study's result.json or, without it, its motion.json. ``index.csv`` is
rewritten at the end with one row per problem, ``summary.json`` and ``timing.json`` (the
launch's wall time, workers, cores, and every task's kind, dependency and seconds, from
which ``benchmarks/study.py`` projects the wall time on more workers) beside it. After
a change of code or config, ``study.retry_failed: true`` solves every point without a
certified result again (its attempts kept, the better result kept), and
``study.refine_unconverged: true`` refines again every certified point whose grid did not
converge.
"""

from __future__ import annotations

import dataclasses
import os
import statistics
import sys
import time
from collections.abc import Callable, Iterable
from concurrent.futures import (
    BrokenExecutor,
    CancelledError,
    Executor,
)
from pathlib import Path
from typing import Any

from monoped import signals
from monoped.commit import commit, replace_file
from monoped.config import COSTS, Config, ConfigError, config_to_dict
from monoped.continuation import (
    attempt_origin,
    coarse_cot,
    donor_cot,
    point_config,
    solve_task,
    start_key,
    warm_origin,
)
from monoped.discretization import fails_only_where_nodes_help
from monoped.jsonio import dumps
from monoped.motion import is_motion, load_motion
from monoped.pointfiles import (
    as_optimum,
    attempts_with,
    is_refined,
    load_result,
    motion_document,
    open_point,
    point_attempts,
    record_attempts,
    record_not_attempted,
    set_aside,
)
from monoped.readers import MOTION_KEYS, read_timing
from monoped.solve import lower_basin, report_rank, solve_stride
from monoped.studyfolder import (
    ATTEMPTS_FILE,
    INDEX_FILE,
    MOTION_FILE,
    RESOLVED_CONFIG_FILE,
    RESULT_FILE,
    STUDY_FILE,
    SUMMARY_FILE,
    TIMING_FILE,
    TRAJECTORY_FILE,
    StudyFolder,
)
from monoped.studyindex import (
    INDEX_FIELDS,
    append_index,
    index_row,
    index_text,
    read_index,
    write_index,
)
from monoped.taskqueue import InlineExecutor, Task, TaskQueue
from monoped.workers import owned_pool
from shooting.refinement import converged as grid_converged

Progress = Callable[[str], None]
Point = tuple[str, str, float]

SPIKE = 1.25   # a COT this many times both neighbours' is worth another start
COLD = {"kind": "cold"}          # a seed's start (a sweep's: with retry)
WAKE_S = 1.0    # how often a wait for the next finished task looks for a signal


def point_dir(out: Path, configuration: str, cost: str, v: float) -> Path:
    """The folder of a point of the study folder ``out`` (`monoped.studyfolder`)."""
    return StudyFolder(out).point(configuration, cost, v).path


def chains(config: Config) -> list[tuple[str, str, list[float]]]:
    s = config.study
    vs = sorted(s.velocity_values())
    return [(c, k, vs) for c in s.configurations for k in s.costs]


def segments(vs: list[float], seeds: list[float]) -> list[tuple[int, list[int], list[int]]]:
    """Per seed (grid index nearest each seed speed, duplicates merged): the seed, the
    indices it sweeps up and those it sweeps down, each up to halfway to the next seed."""
    idx = sorted({min(range(len(vs)), key=lambda i: abs(vs[i] - s)) for s in seeds})
    out = []
    for n, i in enumerate(idx):
        lo = 0 if n == 0 else (idx[n - 1] + i) // 2 + 1
        hi = len(vs) - 1 if n == len(idx) - 1 else (i + idx[n + 1]) // 2
        out.append((i, list(range(i + 1, hi + 1)), list(range(i - 1, lo - 1, -1))))
    return out


# -- the launch ---------------------------------------------------------------------------


@dataclasses.dataclass
class _Front:
    """A sweep along one segment of a chain: the grid indices left, in order, and the last
    certified optimum (the donor of the next step)."""

    configuration: str
    cost: str
    vs: list[float]
    indices: list[int]
    donor: dict[str, Any] | None = None
    donor_task: int | None = None
    failures: int = 0
    reached: bool = False
    cold_failed: bool = False       # the last failed speed failed from the built-in guess too
    # the sweep the other way from the same seed: once it has certified a point, the
    # basin passes can carry that optimum here, so this sweep's failures count too
    sibling: _Front | None = None


def donor_payload(doc: dict[str, Any]) -> dict[str, Any]:
    """What a task needs of a donor's result.json (the rest stays here); a committed
    motion.json whole (it is small; the task re-simulates its nodes)."""
    if is_motion(doc):
        return dict(doc)
    keys = ("solution", "tangent", "n_steps", "constraint_samples", "config", "velocity",
            "cot", "cost", "discretization")
    return {k: doc.get(k) for k in keys}


def cross_origin(cost: str, doc: dict[str, Any]) -> dict[str, Any]:
    """A start from another cost's optimum ``doc`` at this speed."""
    return {"kind": "cross", "cost": cost, "cot": donor_cot(coarse_cot(doc))}


def _descends_from(donor: dict[str, Any], here: dict[str, Any]) -> bool:
    """Was the donor's optimum warm-started from this point's optimum (the same basin,
    carried one speed on: nothing to gain)?"""
    if not here.get("certified"):
        return False
    origin = attempt_origin({"origin": donor.get("origin"), "label": donor.get("start")})
    return origin is not None and start_key(origin) == start_key(warm_origin(here))


def coarse_config(config: Config) -> Config:
    """``config`` on its starting grid: no refinement (the sweeps' and basin passes')."""
    return dataclasses.replace(config, problem=dataclasses.replace(
        config.problem, discretization=dataclasses.replace(config.problem.discretization,
                                                           tolerance=None)))


def _refinable(doc: dict[str, Any]) -> bool:
    """Is the point's optimum one a finer grid can certify: converged, its certificate
    failed only where more nodes help (`monoped.discretization`)? The refinement phase
    takes such a point as it takes a certified one."""
    return bool(doc.get("success")) and fails_only_where_nodes_help(doc)


def _converged(doc: dict[str, Any], tolerance: float, confirm: bool) -> bool:
    """Did the point's grid converge (an error estimate within ``tolerance``, settled
    under today's stopping rule: :func:`shooting.refinement.converged`)?"""
    err = doc.get("discretization_error")
    return isinstance(err, float | int) and err <= tolerance and \
        grid_converged(doc.get("discretization"), tolerance, confirm=confirm)


def _refine_origin(doc: dict[str, Any]) -> dict[str, Any]:
    """The origin of a grid refinement from the optimum ``doc``."""
    return {"kind": "refine", "cot": donor_cot(doc["cot"])}


def committed_optimum(folder: Path, config: Config) -> dict[str, Any] | None:
    """The point's committed motion.json as its optimum, where it has no result.json (a
    clean checkout's study folder), its grid refined and the study refining grids: the
    motion was committed certified, on the grid its record ends on, so the sweeps and
    basin passes take it as solved and the refinement goes on from it on its own grid
    (a re-solve there and, if the stop is not confirmed, the confirmation), instead of
    solving it again on the starting grid and refining all over. None otherwise (an
    unrefined motion is a start of the point's solve: :meth:`StudyRun._committed`)."""
    if config.problem.discretization.tolerance is None:
        return None
    motion = load_motion(folder)
    return None if motion is None or not is_refined(motion) else as_optimum(motion)


def committed_origin(doc: dict[str, Any]) -> dict[str, Any]:
    """A start from a point's own committed motion.json ``doc`` (with its COT: a motion
    committed since is a new start)."""
    return {"kind": "committed", "cot": donor_cot(doc["cot"])}


def _tried_cold(folder: Path) -> bool:
    """Was the point started from the built-in guess before (as a seed or a retry)?"""
    return _tried(folder, COLD)


def _tried(folder: Path, origin: dict[str, Any]) -> bool:
    """Was the point started from this start before (by a sweep or a pass, on the way of
    half steps or not)? Origins compared, not labels (`monoped.continuation`)."""
    key = start_key(origin)
    return any(start_key(attempt_origin(at)) == key for at in point_attempts(folder))


class StudyRun:
    """One launch of a study (module docstring): plans the tasks, hands them to
    ``pool``, and writes every result that comes back."""

    def __init__(self, config: Config, out: Path, pool: Executor, say: Progress) -> None:
        self.config, self.out, self.say = config, out, say
        self.source = config.source
        # the sweeps and basin passes run on the starting grid (a continuation step on a
        # refined grid made for the speed before it converged in 150 iterations or not at
        # all); each certified point's grid is refined after them (the refinement phase)
        self.refined_cd = config_to_dict(config)
        self.cd = config_to_dict(coarse_config(config))
        self.todo = chains(config)
        self.points = [(c, k, v) for c, k, vs in self.todo for v in vs]
        self.docs: dict[Point, dict[str, Any] | None] = {}
        self.queue = TaskQueue(pool)
        self.tasks: list[dict[str, Any]] = []
        self.produced: dict[Point, int] = {}
        self.gains: list[dict[str, Any]] = []
        self.records: list[dict[str, Any]] = []
        self.basin_starts = 0
        self.refining = 0
        self.inflight: set[tuple[Point, str]] = set()
        self.skipped_cross = 0
        self.foreign: dict[tuple[str, Point], dict[str, Any] | None] = {}
        self.everywhere = True
        self.t0 = time.perf_counter()
        for p in self.points:        # sound, or set aside (and solved again), before all
            self.docs[p] = self._open(p)
        # points solved, with a result or having failed every start (no result.json)
        self.settled = {p for p in self.points if self._doc(p) is not None or any(
            at.get("status") != "not attempted" for at in point_attempts(point_dir(out, *p)))}
        self.done_before = len(self.settled)
        self.compile_s = 0.0
        self.workers: int | None = None        # local pool's size (None: another executor)
        self.launches = 1
        timing = StudyFolder(out).timing
        if timing.exists():
            try:
                self.launches = read_timing(timing).get("launches", 0) + 1
            except ConfigError as err:
                say(f"{err}; set aside in {set_aside(out, (TIMING_FILE,))} (the count "
                    "of launches starts again)")

    # -- state ------------------------------------------------------------------------
    def _open(self, p: Point) -> dict[str, Any] | None:
        """The point's result.json, else its committed optimum (:func:`committed_optimum`:
        a clean checkout's refined motion.json), else None (to be solved)."""
        folder = point_dir(self.out, *p)
        doc = open_point(folder, p, self.say)
        return doc if doc is not None else committed_optimum(folder, self.config)

    def _doc(self, p: Point) -> dict[str, Any] | None:
        if p not in self.docs:
            self.docs[p] = self._open(p)
        return self.docs[p]

    def _certified(self, p: Point) -> dict[str, Any] | None:
        doc = self._doc(p)
        return doc if doc is not None and doc.get("certified") else None

    def _from_folder(self, src: str, p: Point) -> dict[str, Any] | None:
        """The certified optimum at ``p`` in another study's folder (``study.basin_from``):
        its result.json, else its committed motion.json (a clean clone's); None where it
        has neither."""
        if (src, p) not in self.foreign:
            folder = point_dir(Path(src), *p)
            try:
                doc = load_result(folder, p)
            except ConfigError as err:
                self.say(f"basin start from {src}: left out: {err}")
                doc = None
            self.foreign[src, p] = doc if doc is not None and doc.get("certified") and \
                doc.get("solution") else load_motion(folder)
        return self.foreign[src, p]

    def _committed(self, p: Point) -> dict[str, Any]:
        """A task's start from the point's own committed motion.json, where it has no
        result.json (a clean clone's study folder, resumed or re-run on another grid or
        model) and was not started from it before: {"committed": [origin, motion]},
        else {}."""
        folder = point_dir(self.out, *p)
        motion = load_motion(folder) if self._doc(p) is None else None
        if motion is None or _tried(folder, committed_origin(motion)):
            return {}
        return {"committed": [committed_origin(motion), motion]}

    def _finished(self, p: Point) -> bool:
        doc = self._doc(p)
        return doc is not None and not (self.config.study.retry_failed and
                                        not doc.get("certified"))

    # -- tasks ------------------------------------------------------------------------
    def _submit(self, kind: str, p: Point, fields: dict[str, Any], after: int | None,
                then: Callable[[], None] | None = None) -> None:
        c, k, v = p
        old = self._doc(p)
        task = {"config": self.refined_cd if kind == "refine" else self.cd,
                "source": self.source, "configuration": c, "cost": k,
                "velocity": v, "incumbent": None if old is None else list(report_rank(old)),
                **fields}
        fn = sys.modules[__name__].solve_task      # looked up late: a test's stand-in
        self.queue.submit(fn, task, kind, p, after, then)

    def _drain(self) -> None:
        """Handle the tasks as they finish (each may submit more) until none is left."""
        while self.queue:
            signals.raise_if_received()         # one an `except Exception` took for another
            for fut, task in self.queue.finished(WAKE_S):
                self._handle(fut, task)

    def _handle(self, fut: Any, task: Task) -> None:
        try:
            res = fut.result()
        except (signals.Interrupted, BrokenExecutor, CancelledError):
            raise                # not the point's failure: it stays to be solved
        except Exception as err:  # noqa: BLE001 - one task's failure must not stop a study
            res = {"attempts": [{"label": task.kind, "status": "error", "certified": False,
                                 "cot": None, "seconds": 0.0, "iterations": 0,
                                 "reasons": [f"{type(err).__name__}: {err}"]}], "best": None}
        p = task.point
        folder = point_dir(self.out, *p)
        records = res["attempts"]
        best = res.get("best")
        with signals.deferred():   # the point's record whole, then the signal
            if best is None or not self._keep(p, folder, best, task, records):
                record_attempts(folder, records)
        self.settled.add(p)
        self.records += records
        for record in records:
            self.say(attempt_line(p, record))
        self.tasks.append({"id": task.id, "kind": task.kind, "point": list(p),
                           "after": task.after,
                           "seconds": sum(r.get("seconds") or 0.0 for r in records),
                           "iterations": sum(r.get("iterations") or 0 for r in records),
                           "attempts": len(records),
                           "certified": any(r.get("certified") for r in records)})
        self._count()
        self.write_timing(finished=False)
        if task.then is not None:
            task.then()

    def _keep(self, p: Point, folder: Path, best: dict[str, Any], task: Task,
              records: list[dict[str, Any]]) -> bool:
        """Write the task's optimum if it beats the point's (certified first, then a COT
        lower by more than ``monoped.solve.SAME_OPTIMUM``: the same optimum again changes
        no file), with the task's attempts after it, as one set; False if it does not
        beat it (nothing written). A grid refinement of the point's own optimum also
        replaces it when it is no higher: the same optimum, with the record of a
        refinement that went on (its estimate, settled or not, is the newer one)."""
        doc = best["result"]
        old = self._doc(p)
        regrid = task.kind == "refine" and is_refined(doc) and (
            old is None or not is_refined(old) or
            not lower_basin(report_rank(old), report_rank(doc)))
        if old is not None and not lower_basin(report_rank(doc), report_rank(old)) and \
                not regrid:
            return False
        doc["attempts"] = len(point_attempts(folder)) + len(records)
        certified = bool(doc.get("certified"))
        commit(folder, {
            TRAJECTORY_FILE: best.get("trajectory"),
            MOTION_FILE: dumps(motion_document(doc)).encode() if certified else None,
            RESULT_FILE: dumps(doc).encode(),
            ATTEMPTS_FILE: attempts_with(folder, records)})
        self.docs[p] = doc
        self.produced[p] = task.id
        append_index(self.out, index_row(doc))
        if task.kind == "basin" and old is not None and old.get("certified") and certified:
            self.gains.append({"point": list(p), "before": old["cot"], "after": doc["cot"],
                               "percent": 100.0 * (old["cot"] - doc["cot"]) / old["cot"],
                               "start": doc.get("start")})
        return True

    def _count(self) -> None:
        done = len(self.settled)
        el = time.perf_counter() - self.t0
        if self.refining:
            left = self.queue.count("refine")
            self.say(f"{done}/{len(self.points)} points, {el:.0f} s, grids refined: "
                     f"{self.refining - left} of {self.refining}")
            return
        if self.basin_starts:   # in the basin passes the points left are past every reach
            left = self.queue.count("basin")
            self.say(f"{done}/{len(self.points)} points, {el:.0f} s, basin starts: "
                     f"{self.basin_starts - left} of {self.basin_starts} done")
            return
        self.say(f"{done}/{len(self.points)} points, {el:.0f} s, "
                 f"{self._left(len(self.points) - done, el, done - self.done_before)}")

    def _left(self, points_left: int, elapsed: float, done_now: int) -> str:
        """The sweeps' time left: the seeds in flight at the seeds' median cost, every
        other point without a result at the steps' (the seeds' until a step is done; a
        cold seed costs ten warm steps, so one rate for both misjudged it by hours), over
        the workers; before any task is timed, this launch's pace so far. The basin
        passes come after and are not in it."""
        if points_left == 0:
            return "all points have a result"
        med = {k: statistics.median(v) for k in ("seed", "step")
               if (v := [t["seconds"] for t in self.tasks if t["kind"] == k])}
        if not med:
            return f"~{elapsed / done_now * points_left:.0f} s left" if done_now > 0 \
                else "estimating time left"
        seeds = self.queue.count("seed")
        per = med.get("step", med.get("seed", 0.0))
        n = self.workers or self.queue.dask_workers() or 1
        est = (seeds * med.get("seed", per) + max(points_left - seeds, 0) * per) / max(n, 1)
        return f"~{est:.0f} s left in the sweeps"

    # -- sweeps -----------------------------------------------------------------------
    def sweeps(self) -> None:
        s = self.config.study
        seeds = ([s.start_velocity] if s.start_velocity is not None else []) + \
            list(s.seed_velocities)
        for c, k, vs in self.todo:
            for i, up, down in segments(vs, seeds or [vs[0]]):
                fronts = [_Front(c, k, vs, up), _Front(c, k, vs, down)]
                fronts[0].sibling, fronts[1].sibling = fronts[1], fronts[0]
                p = (c, k, vs[i])
                if self._finished(p) or not s.retry_failed and \
                        _tried_cold(point_dir(self.out, *p)):
                    self._start(fronts, p)      # solved, or failed every start before
                else:
                    self._submit("seed", p, {"cold": True, "cold_origin": COLD,
                                             **self._committed(p)},
                                 None, lambda fr=fronts, q=p: self._start(fr, q))
        self._drain()

    def _start(self, fronts: list[_Front], seed: Point) -> None:
        for front in fronts:
            self._account(front, seed)
            self._advance(front)

    def _account(self, front: _Front, p: Point) -> None:
        doc = self._certified(p)
        if doc is not None:
            front.donor, front.donor_task = doc, self.produced.get(p)
            front.failures, front.reached, front.cold_failed = 0, True, False
            return
        # a seed that failed leaves its sweeps without a donor: each speed is a cold
        # solve, and past the chain's reach each fails (two full homotopies)
        front.failures += front.reached or (front.sibling is not None and
                                            front.sibling.reached)
        doc = self._doc(p)
        if front.donor is None and doc is not None and doc.get("solution") and \
                doc.get("success"):
            # an optimum whose certificate failed narrowly (a seed's node deviation of
            # a few 1e-6) is still the best start of its neighbours, whose own
            # certificates decide; without it the chain would start cold at every speed
            front.donor, front.donor_task = doc, self.produced.get(p)

    def _advance(self, front: _Front) -> None:
        limit = self.config.study.give_up_after
        while front.indices:
            p = (front.configuration, front.cost, front.vs[front.indices[0]])
            if self._finished(p):
                front.indices.pop(0)
                self._account(front, p)
                continue
            if limit is not None and front.failures >= limit:
                self._not_attempted(front)
                return
            front.indices.pop(0)
            donor = front.donor
            # a resumed sweep does not repeat the starts an earlier launch made here and
            # failed (a point past the chain's reach has attempts but no result.json)
            folder = point_dir(self.out, *p)
            again = self.config.study.retry_failed
            if donor is not None and not again and _tried(folder, warm_origin(donor)):
                donor = None
            cold_before = not again and _tried_cold(folder)
            # past a speed that failed from the built-in guess too, the chain is most
            # likely past its reach: the next speeds get the warm steps only (a cold
            # retry, two full homotopies, at each of give_up_after infeasible speeds
            # would cost more than the rest of the chain)
            cold = (front.donor is None or not front.cold_failed) and not cold_before
            alternates = self._other_costs(p)
            committed = self._committed(p)
            if donor is None and not alternates and not cold and not committed:
                self._account(front, p)
                front.cold_failed |= cold_before
                continue
            fields: dict[str, Any] = {"alternates": alternates, "cold": cold,
                                      "cold_origin": {**COLD, "retry": True}
                                      if front.donor is not None else COLD,
                                      **committed}
            if donor is not None:
                fields.update(donor=donor_payload(donor), donor_origin=warm_origin(donor))

            def then(fr: _Front = front, q: Point = p, tried_cold: bool = cold) -> None:
                self._account(fr, q)
                if tried_cold and self._certified(q) is None:
                    fr.cold_failed = True
                self._advance(fr)

            self._submit("step", p, fields, front.donor_task, then)
            return

    def _not_attempted(self, front: _Front) -> None:
        for i in front.indices:
            p = (front.configuration, front.cost, front.vs[i])
            if self._doc(p) is None:
                record_not_attempted(point_dir(self.out, *p),
                                     f"sweep stopped: the {front.failures} speeds before "
                                     "failed in a row (study.give_up_after)")
        front.indices = []

    def _other_costs(self, p: Point, promising: bool = False) -> list[list[Any]]:
        """Certified optima of the other costs at this point's speed (any cost, also one
        outside this launch) it was not started from: [origin, donor payload]. With
        ``promising``, for a certified point only those whose motion, costed with this
        point's cost, is within ``study.cross_cost_within`` of its COT (the motion is
        feasible here: a lower one means this point sits in a worse basin)."""
        c, k, v = p
        folder = point_dir(self.out, *p)
        here = self._certified(p)
        within = self.config.study.cross_cost_within
        out = []
        for donor in COSTS:
            doc = None if donor == k else self._certified((c, donor, v))
            if doc is None or _tried(folder, cross_origin(donor, doc)):
                continue
            if promising and here is not None and within is not None:
                theirs = (doc.get("costs") or {}).get(k)
                if theirs is None or theirs > (1.0 + within) * here["cot"]:
                    self.skipped_cross += 1
                    continue
            out.append([cross_origin(donor, doc), donor_payload(doc)])
        return out

    # -- basins -----------------------------------------------------------------------
    def basins(self) -> None:
        """Neighbour passes (module docstring, 3.). A point that improves hands its new
        optimum on at once to the points it neighbours, so a lower basin travels along a
        chain (and across the costs) within one pass."""
        passes = self.config.study.neighbour_passes
        self.everywhere = passes > 0
        for src in self.config.study.basin_from:
            n = sum(1 for p in self.points if self._from_folder(src, p) is not None)
            self.say(f"basin starts from {src}: its certified optimum at {n} of "
                     f"{len(self.points)} points")
        for _ in range(max(passes, 1)):
            before = {p: report_rank(self._doc(p) or {}) for p in self.points}
            jobs = self._basin_jobs(self.points)
            if not jobs:
                return
            self.say(f"basin pass: {len(jobs)} starts from neighbour optima")
            self._submit_basins(jobs)
            self._drain()
            if not any(lower_basin(report_rank(self._doc(p) or {}), before[p])
                       for p in self.points):
                return

    def _submit_basins(self, jobs: list[tuple[Point, dict[str, Any], dict[str, Any]]]
                       ) -> None:
        for p, origin, fields in jobs:
            key = (p, start_key(origin))
            self.inflight.add(key)

            def then(q: Point = p, k: tuple = key, rank: tuple = report_rank(
                    self._doc(p) or {})) -> None:
                self.inflight.discard(k)
                if lower_basin(report_rank(self._doc(q) or {}), rank):
                    self._submit_basins(self._basin_jobs(self._neighbours(q)))

            self._submit("basin", p, fields, self.produced.get(p), then)
            self.basin_starts += 1

    def _chain_position(self, p: Point) -> tuple[list[float], int]:
        """The speeds of ``p``'s chain and ``p``'s index among them."""
        c, k, v = p
        vs = next(vs for cc, kk, vs in self.todo if (cc, kk) == (c, k))
        return vs, vs.index(v)

    def _neighbours(self, p: Point) -> list[Point]:
        """The points whose basin starts include ``p``'s optimum."""
        c, k, v = p
        vs, i = self._chain_position(p)
        same = [(c, k, vs[j]) for j in (i - 1, i + 1) if 0 <= j < len(vs)]
        return same + [q for q in self.points if q[0] == c and q[2] == v and q[1] != k]

    def _basin_jobs(self, targets: Iterable[Point]
                    ) -> list[tuple[Point, dict[str, Any], dict[str, Any]]]:
        jobs = []

        def new(p: Point, origin: dict[str, Any]) -> bool:
            return (p, start_key(origin)) not in self.inflight and \
                not _tried(point_dir(self.out, *p), origin)

        for p in targets:
            c, k, v = p
            vs, i = self._chain_position(p)
            here = self._doc(p) or {}
            if is_refined(here):
                continue        # past the basin passes: its grid refined (a resume's)
            spike = self._spike(vs, p, i)
            if not self.everywhere and here.get("certified") and not spike:
                continue
            for j in (i - 1, i + 1):
                nb = self._certified((c, k, vs[j])) if 0 <= j < len(vs) else None
                # a neighbour carried on from this optimum is in its basin, unless this
                # point stands out above both neighbours
                if nb is None or (_descends_from(nb, here) and not spike):
                    continue
                origin = warm_origin(nb, **{"pass": "neighbour"})
                if new(p, origin):
                    jobs.append((p, origin, {"donor": donor_payload(nb),
                                             "donor_origin": origin, "halvings": 0}))
            for src in self.config.study.basin_from:
                doc = self._from_folder(src, p)
                if doc is None:
                    continue
                origin = {"kind": "study", "study": str(src), "cot": donor_cot(doc["cot"])}
                if new(p, origin):
                    # another model's optimum at this speed: its tangent is not this one's
                    jobs.append((p, origin, {"donor": {**donor_payload(doc), "tangent": None},
                                             "donor_origin": origin, "halvings": 0}))
            jobs += [(p, o[0], {"alternates": [o]})
                     for o in self._other_costs(p, promising=not spike)
                     if (p, start_key(o[0])) not in self.inflight]
        return jobs

    # -- grids ------------------------------------------------------------------------
    def refine(self) -> None:
        """Every certified point's grid refined until its COT is converged in it
        (``problem.discretization``; `monoped.discretization`), warm from its optimum on
        the starting grid, and every point whose optimum failed its certificate only
        where more nodes help (:func:`_refinable`); one task per point, all
        independent."""
        tol = self.config.problem.discretization.tolerance
        if tol is None:
            return
        again = self.config.study.refine_unconverged
        todo = [p for p in self.points if (doc := self._doc(p)) is not None and
                (doc.get("certified") or _refinable(doc)) and
                (not is_refined(doc) or again and
                 not _converged(doc, tol, self.config.problem.discretization.confirm))]
        # a refinement that went on from this very optimum before and was not kept (it
        # landed higher) would land there again: tried again only with retry_failed
        tried = [p for p in todo if not self.config.study.retry_failed and
                 _tried(point_dir(self.out, *p), _refine_origin(self._doc(p)))]
        if tried:
            self.say(f"grids: {len(tried)} optima not refined again: their refinement from "
                     "the same optimum was tried before and not kept (study.retry_failed "
                     "tries it again)")
        todo = [p for p in todo if p not in tried]
        if not todo:
            return
        self.say(f"grids: refining {len(todo)} optima to a COT within {tol:g} of "
                 "the continuous-time optimum")
        self.refining = len(todo)
        for p in todo:
            doc = self._doc(p)
            self._submit("refine", p, {"refine": donor_payload(doc),
                                       "refine_origin": _refine_origin(doc)},
                         self.produced.get(p))
        self._drain()

    def _spike(self, vs: list[float], p: Point, i: int) -> bool:
        c, k, _ = p
        cots = []
        for j in (i - 1, i, i + 1):
            doc = self._certified((c, k, vs[j])) if 0 <= j < len(vs) else None
            cots.append(doc.get("cot") if doc is not None else None)
        lo, here, hi = cots
        return here is not None and lo is not None and hi is not None and \
            here > SPIKE * max(lo, hi)

    # -- the record -------------------------------------------------------------------
    def write_timing(self, finished: bool) -> None:
        """``timing.json`` (:meth:`timing`), rewritten after every task, so a killed launch
        keeps its record (``finished`` false)."""
        replace_file(StudyFolder(self.out).timing, dumps(self.timing(finished)).encode())

    def timing(self, finished: bool) -> dict[str, Any]:
        """How this folder's results were made (``launches``: every launch into it
        counted), this launch's wall time, workers and cores, and every task so far
        (kind, the task it started from, seconds) for ``benchmarks/study.py``'s
        projection to more workers."""
        kinds: dict[str, list[float]] = {}
        for t in self.tasks:
            kinds.setdefault(t["kind"], []).append(t["seconds"])
        # the sweeps' steps (and their half steps), not the basin passes' starts
        steps = [r for r in self.records if (r.get("origin") or {}).get("kind") == "warm"
                 and not r["origin"].get("pass")]
        failed = [r["seconds"] for r in steps if not r.get("certified")]
        doc = {"launches": self.launches, "finished": finished,
               "wall_s": time.perf_counter() - self.t0, "compile_s": self.compile_s,
               "workers": self.workers, "scheduler": self.config.study.scheduler,
               "cores": os.cpu_count(), "points": len(self.points),
               "per_kind": {k: {"tasks": len(v), "sum_s": sum(v),
                                "median_s": statistics.median(v)} for k, v in kinds.items()},
               "warm_step_median_s": statistics.median(r["seconds"] for r in steps)
               if steps else None,
               "failed_warm_step_median_s": statistics.median(failed) if failed else None,
               "tasks": self.tasks}
        return doc

    def basin_summary(self) -> dict[str, Any]:
        pct = [g["percent"] for g in self.gains]
        return {"starts": self.basin_starts, "improved": len({tuple(g["point"])
                                                              for g in self.gains}),
                "cross_cost_not_promising": self.skipped_cross,
                "largest_gain_percent": max(pct, default=0.0),
                "median_gain_percent": statistics.median(pct) if pct else 0.0,
                "gains": self.gains}


# -- the study ----------------------------------------------------------------------------


def make_executor(config: Config) -> Executor:
    """The study's executor: its local pool, or a client of ``study.scheduler`` (one
    that cannot be reached, or without Dask installed, is a `ConfigError`)."""
    scheduler = config.study.scheduler
    if scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise ConfigError(config.source, "study.scheduler", "Dask distributed installed "
                              "(pip install 'monoped-opt[cluster]')", scheduler) from None
        try:
            return Client(scheduler)
        except (OSError, TimeoutError) as err:
            raise ConfigError(config.source, "study.scheduler", "the address of a Dask "
                              "scheduler that answers", f"<{scheduler}: {err}>") from None
    return owned_pool(workers(config))


def workers(config: Config) -> int:
    return config.study.workers or os.cpu_count() or 1


def warm_up(config: Config, log: Progress | None = None) -> float:
    """Compile (or load) every kernel of every configuration of the study in this
    process, so that workers find a filled cache and never compile at the same time.
    ``log`` hears one line when the cache is cold."""
    from monoped.warmup import compile_all

    t = time.perf_counter()
    compile_all(log)                   # the bulk of it, on every core (monoped.warmup)
    for configuration in config.study.configurations:
        tiny = point_config(config, configuration, config.study.costs[0], 0.5)
        tiny = dataclasses.replace(tiny, solver=dataclasses.replace(
            tiny.solver, starts=tiny.solver.starts[:1],
            homotopy=[dataclasses.replace(tiny.solver.homotopy[0], max_iterations=1)]),
            problem=dataclasses.replace(tiny.problem, intervals=dataclasses.replace(
                tiny.problem.intervals, descent=2, stance=2, ascent=2)))
        solve_stride(tiny)
    return time.perf_counter() - t


def check_basin_from(config: Config, made: Iterable[str] = (),
                     key: str = "study.basin_from") -> None:
    """Raise `ConfigError` (at ``key``) unless every ``study.basin_from`` folder is
    another study's: one that exists, or one in ``made`` (the outputs of the studies a
    launch runs before this one: a variant may start from an earlier variant's optima)."""
    out = Path(config.study.output).resolve()
    earlier = {Path(m).resolve() for m in made}
    for i, src in enumerate(config.study.basin_from):
        where = Path(src).resolve()
        if where == out or not (where.is_dir() or where in earlier):
            raise ConfigError(config.source, f"{key}[{i}]", "the folder of another study",
                              src)


def run_study(config: Config, progress: Progress | None = None,
              executor: Executor | None = None) -> dict[str, Any]:
    """Run (or resume) the study of ``config``; returns a summary. Its folder is held
    (monoped.outdir) from the checks to the last file written."""
    from monoped import outdir

    out = Path(config.study.output)
    key = f"study.output of {config.source}"
    outdir.check_folder(out, key, (RESOLVED_CONFIG_FILE, INDEX_FILE, SUMMARY_FILE,
                                   STUDY_FILE))
    outdir.check_study_place(out, key)
    check_basin_from(config)
    say = progress or (lambda m: None)
    with outdir.claim(out, key) as lock:
        if lock.settled:
            say(f"{out}: {lock.settled}")
        outdir.check_study_identity(out, key, config)
        pool = make_executor(config) if executor is None else executor   # before any file
        try:
            outdir.record_study(out, config)
            return _launch(config, out, say, pool, own=executor is None)
        finally:
            if executor is None:
                pool.shutdown() if hasattr(pool, "shutdown") else pool.close()


def _launch(config: Config, out: Path, say: Progress, pool: Executor, own: bool
            ) -> dict[str, Any]:
    todo = chains(config)
    index_file = StudyFolder(out).index
    if index_file.exists():
        try:
            read_index(out)
            # an index of an older version's columns: rows appended to it now would have
            # more fields than its header (unreadable until the launch's last rewrite)
            with index_file.open() as fh:
                if fh.readline().rstrip("\r\n") != ",".join(INDEX_FIELDS):
                    write_index(out, todo)
        except ConfigError as err:
            say(f"{err}; rebuilt from the point folders")
            write_index(out, todo)
    total = sum(len(vs) for _, _, vs in todo)
    t0 = time.perf_counter()
    say(f"study: {len(todo)} chains, {total} problems, output {out}")
    compile_s = warm_up(config, say)
    say(f"kernels ready in {compile_s:.1f} s")
    run = StudyRun(config, out, pool, say)
    run.compile_s, run.workers = compile_s, workers(config) if own else None
    run.sweeps()
    t_sweeps = time.perf_counter() - t0
    run.basins()
    t_basins = time.perf_counter() - t0
    run.refine()
    index, rows = index_text(out, todo, say)
    launched = rows[:total]        # the index also keeps rows of chains not launched here
    wall = time.perf_counter() - t0
    summary = {"problems": total,
               "certified": sum(1 for r in launched if r["certified"] == "1"),
               "seconds": wall, "compile_seconds": compile_s,
               "sweeps_seconds": t_sweeps, "basins_seconds": t_basins - t_sweeps,
               "refinement_seconds": wall - t_basins, "solves": len(run.records),
               "retries": sum(1 for r in run.records
                              if (r.get("origin") or {}).get("retry") or
                              (r.get("origin") or {}).get("kind") == "cross"),
               "basins": run.basin_summary()}
    # the launch's record as one set: index, summary and timing agree
    commit(out, {INDEX_FILE: index.encode(), SUMMARY_FILE: dumps(summary).encode(),
                 TIMING_FILE: dumps(run.timing(finished=True)).encode()})
    b = summary["basins"]
    say(f"basins: {b['starts']} starts from neighbour optima improved {b['improved']} "
        f"points (largest gain {b['largest_gain_percent']:.2f} %)")
    say(f"done: {summary['certified']}/{total} certified in {wall:.0f} s "
        f"({summary['solves']} solves, {summary['retries']} retries)")
    return summary


def attempt_line(point: tuple[str, str, float], record: dict[str, Any]) -> str:
    """One attempt as a progress line, e.g. ``SEA/SEA electrical_losses v = 1.125 (warm
    from v = 1.025): certified, COT 0.03512, 22 s``."""
    configuration, cost, v = point
    if record.get("certified"):
        outcome = f"certified, COT {record['cot']:.4g}"
    else:
        reasons = record.get("reasons") or []
        outcome = f"{record.get('status')}" + (f" ({reasons[0]})" if reasons else "")
    its = record.get("iterations")
    return (f"{configuration} {cost} v = {v:g} ({record.get('label')}): {outcome}, "
            f"{record.get('seconds', 0.0):.0f} s" + (f", {its} it" if its else ""))


__all__ = ["MOTION_KEYS", "InlineExecutor", "StudyRun", "chains", "check_basin_from",
           "committed_origin", "motion_document", "point_dir", "run_study", "segments",
           "solve_task", "warm_up"]

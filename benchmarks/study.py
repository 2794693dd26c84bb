"""The study machinery timed on a slice, and the full study's wall time estimated from it
(or read from a finished study's own files).

    python benchmarks/study.py [--intervals 4 6 4] [--workers 2] [--out DIR] [--json PATH]
    python benchmarks/study.py --from results/paper [--json PATH]

Slice: PEA/SEA and PEA/PEA, positive motor work, v = 0.925, 1.025, 1.125 (the CI slice's
configurations, one speed more), through `monoped-opt study`'s own code (`run_study`),
`--workers` chains at a time, from an empty output folder. Printed (and written with
--json): wall time, time per cold solve (a chain's first point) and per warm step (the
others), how many points needed a retry, and the estimate for 228 problems on this
machine: (12 cold solves + 216 warm steps) x their mean times / workers, retries at the
slice's rate. With ``--from`` the same figures come from a study folder's
``attempts.json`` files instead (a real study's times, retries and certified count),
and from its ``timing.json`` (every task with its dependency and seconds) the wall time
projected for 1 to 64 workers (:func:`project_wall`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from monoped.config import config_from_dict, config_to_dict
from monoped.pointfiles import load_result
from monoped.study import run_study


def attempt_times(out: Path) -> dict[str, Any]:
    """Cold solves, warm steps and retries of every point of a study folder."""
    cold, warm, retries, points, certified = [], [], 0, 0, 0
    for path in sorted(out.glob("*/v*/attempts.json")):
        attempts = json.loads(path.read_text())
        points += 1
        # the point's own result decides: a certified half step solved another speed
        certified += bool((load_result(path.parent) or {}).get("certified"))
        for a in attempts:
            label = a.get("label", "")
            if label == "not attempted":
                continue
            (warm if "warm" in label or "solution at this speed" in label else cold).append(
                float(a.get("seconds") or 0.0))
        retries += sum(1 for a in attempts if a.get("label", "").startswith("retry"))
    return {"points": points, "certified": certified, "cold_s": cold, "warm_s": warm,
            "retries": retries}


def estimate(t: dict[str, Any], workers: int, problems: int = 228, chains: int = 12) -> float:
    mean = statistics.fmean
    cold = mean(t["cold_s"]) if t["cold_s"] else 0.0
    warm = mean(t["warm_s"]) if t["warm_s"] else cold
    rate = t["retries"] / max(t["points"], 1)
    return (chains * cold + (problems - chains) * (warm + rate * cold)) / workers


def project_wall(tasks: list[dict[str, Any]], workers: int) -> float:
    """The wall time of a launch's tasks (``timing.json``) on ``workers`` workers, by list
    scheduling in the order they became ready: a seed at once, a sweep step when the task
    it starts from is done, the basin tasks once every sweep is done (as the launch
    runs them); each task takes the seconds it took."""
    import heapq

    by_id = {t["id"]: t for t in tasks}
    sweep = [t for t in tasks if t["kind"] != "basin"]
    basin = [t for t in tasks if t["kind"] == "basin"]
    done: dict[int, float] = {}
    free = [0.0] * workers
    ready = [(0.0, t["id"]) for t in sweep if t["after"] not in by_id]
    waiting: dict[int, list[int]] = {}
    for t in sweep:
        if t["after"] in by_id:
            waiting.setdefault(t["after"], []).append(t["id"])
    heapq.heapify(ready)
    while ready:
        at, i = heapq.heappop(ready)
        start = max(at, heapq.heappop(free))
        done[i] = start + by_id[i]["seconds"]
        heapq.heappush(free, done[i])
        for j in waiting.pop(i, []):
            heapq.heappush(ready, (done[i], j))
    barrier = max(done.values(), default=0.0)
    for t in basin:
        start = max(barrier, heapq.heappop(free))
        heapq.heappush(free, start + t["seconds"])
    return max([barrier, *free])


def projection(timing: dict[str, Any]) -> dict[int, float]:
    """Projected wall seconds for 1 to 64 workers from a study's ``timing.json``."""
    return {w: project_wall(timing["tasks"], w) for w in (1, 2, 4, 8, 16, 32, 64)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--intervals", type=int, nargs=3, default=[4, 6, 4])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--from", dest="source", type=Path, default=None)
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args()
    report: dict[str, Any] = {}
    if a.source is not None:
        summary = a.source / "summary.json"
        if summary.exists():
            report["summary"] = json.loads(summary.read_text())
        t = attempt_times(a.source)
        timing = a.source / "timing.json"
        if timing.exists():
            doc = json.loads(timing.read_text())
            report.update({k: doc.get(k) for k in ("launches", "finished", "wall_s",
                                                   "workers", "cores", "per_kind",
                                                   "warm_step_median_s",
                                                   "failed_warm_step_median_s")})
            print(f"measured: {doc.get('launches')} launch(es), {doc.get('wall_s', 0) / 60:.1f}"
                  f" min wall on {doc.get('workers')} workers ({doc.get('cores')} cores)")
            if doc.get("tasks"):
                report["projection_s"] = projection(doc)
                for w, sec in report["projection_s"].items():
                    print(f"projected wall time on {w:2d} workers: {sec / 60:6.1f} min")
    else:
        out = a.out or Path(tempfile.mkdtemp(prefix="study-bench-"))
        d, s, asc = a.intervals
        base = config_to_dict(config_from_dict({}))
        config = config_from_dict({
            "problem": {"intervals": {"descent": d, "stance": s, "ascent": asc}},
            "solver": {"starts": base["solver"]["starts"][:1]},
            "study": {"velocities": [0.925, 1.025, 1.125],
                      "configurations": ["PEA/SEA", "PEA/PEA"],
                      "costs": ["positive_motor_work"], "output": str(out),
                      "workers": a.workers}})
        config = dataclasses.replace(config, source="benchmarks/study.py")
        t0 = time.perf_counter()
        report["summary"] = run_study(config, progress=print)
        report["wall_s"] = time.perf_counter() - t0
        t = attempt_times(out)
    report.update(points=t["points"], certified=t["certified"], retries=t["retries"],
                  cold_solves=len(t["cold_s"]), warm_steps=len(t["warm_s"]),
                  cold_mean_s=statistics.fmean(t["cold_s"]) if t["cold_s"] else None,
                  warm_mean_s=statistics.fmean(t["warm_s"]) if t["warm_s"] else None,
                  full_study_estimate_s=estimate(t, a.workers))
    print(f"points {t['points']}, certified {t['certified']}, retries {t['retries']}")
    print(f"cold solves {len(t['cold_s'])} (mean {report['cold_mean_s'] or 0:.1f} s), "
          f"warm steps {len(t['warm_s'])} (mean {report['warm_mean_s'] or 0:.1f} s)")
    print(f"estimated full study (228 problems, {a.workers} workers): "
          f"{report['full_study_estimate_s'] / 60:.1f} min")
    if a.json:
        a.json.write_text(json.dumps(report, indent=1, default=str))


if __name__ == "__main__":
    main()

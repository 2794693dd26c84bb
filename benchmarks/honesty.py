"""Are a study's error bars honest? Sampled optima re-solved on twice their grid (issue 29).

    python benchmarks/honesty.py [--study results/paper] [--sample 24] [--json PATH]

Each sampled certified point of the study (``--sample`` of them, spread evenly over its
points in index order, so over every chain) is taken from its result.json as a warm start
on its own grid (one stage, primal and dual, the grid refinement off), then every interval
of every phase is bisected, the optimum carried over (`shooting.transfer.onto_grid`) and
re-solved warm as a refinement round is, and certified. Its error bar is honest when the
bisected grid's exact COT is no lower than ``COT (1 - error) - 1e-4 COT`` (issue 29's
goal: a finer grid never gains more than the estimate says, to 1e-4).

Written per point: the committed COT and estimate, the warm re-solve's COT on its own
grid (it should repeat the committed one), the bisected grid's COT, the gain
``(COT - COT_bisected) / COT`` and the margin ``gain - error`` (honest: margin <= 1e-4),
intervals, iterations and seconds; and the counts.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from monoped.config import config_from_dict
from monoped.continuation import point_config, warm_document
from monoped.discretization import StrideGrids
from monoped.readers import read_index, read_result
from monoped.solve import (
    _physics,
    build_model,
    certificate_options,
    solve_stride,
    solver_options,
    stages_of,
)
from monoped.study import coarse_config, point_dir
from shooting.refinement import bisected, resolve_on

SLACK = 1e-4       # issue 29: a doubled grid may gain at most this much beyond the estimate


def sample(rows: list[dict[str, str]], n: int) -> list[tuple[str, str, float]]:
    """``n`` certified points spread evenly over the index's certified rows."""
    pts = [(r["configuration"], r["cost"], float(r["velocity"])) for r in rows
           if r.get("certified") == "1" and r.get("discretization_error")]
    if n >= len(pts):
        return pts
    return [pts[int(round(i * (len(pts) - 1) / max(n - 1, 1)))] for i in range(n)]


def one(base: Any, study: Path, point: tuple[str, str, float]) -> dict[str, Any]:
    configuration, cost, v = point
    doc = read_result(point_dir(study, configuration, cost, v) / "result.json")
    cot, err = float(doc["cot"]), float(doc["discretization_error"])
    cfg = coarse_config(point_config(base, configuration, cost, v))
    t = time.perf_counter()
    best, _ = solve_stride(cfg, warm_start=warm_document(doc))
    out: dict[str, Any] = {"configuration": configuration, "cost": cost, "velocity": v,
                           "cot": cot, "error": err, "intervals": sum(
                               best.homotopy.nlp.layouts[i].N for i in range(3)),
                           "resolved_cot": best.report.get("cot"),
                           "resolved_certified": best.certified}
    if not best.certified:
        out["seconds"] = time.perf_counter() - t
        return out
    model = build_model(cfg)
    hom = best.homotopy
    grids = StrideGrids(model, hom, lambda sol, c: _physics(cfg, model, sol, c),
                        stages_of(cfg)[-1], solver_options(cfg), certificate_options(cfg),
                        lambda m: None)
    nlp, res = resolve_on(hom.nlp, hom.result, bisected(hom.nlp), grids.build,
                          grids.resolve)
    cot2, cert2 = grids.measure(nlp, res)
    gain = (cot - cot2) / cot if math.isfinite(cot2) else None
    out.update({"bisected_cot": cot2 if math.isfinite(cot2) else None,
                "bisected_certified": bool(cert2.success),
                "bisected_intervals": int(sum(lay.N for lay in nlp.layouts)),
                "bisected_iterations": int(sum(r.iterations for r in grids.records)),
                "gain": gain, "margin": None if gain is None else gain - err,
                "honest": None if gain is None else gain - err <= SLACK,
                "seconds": time.perf_counter() - t})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--study", type=Path, default=Path("results/paper"))
    ap.add_argument("--sample", type=int, default=24)
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args()
    base = config_from_dict(json.loads((a.study / "config.resolved.json").read_text()),
                            source=str(a.study / "config.resolved.json"))
    base = dataclasses.replace(base, study=dataclasses.replace(base.study, output=str(a.study)))
    points = sample(read_index(a.study / "index.csv"), a.sample)
    rows = []
    for p in points:
        r = one(base, a.study, p)
        rows.append(r)
        print(json.dumps(r), flush=True)
    checked = [r for r in rows if r.get("honest") is not None]
    margins = [r["margin"] for r in checked]
    out = {"study": str(a.study), "sample": len(rows), "checked": len(checked),
           "honest": sum(1 for r in checked if r["honest"]), "slack": SLACK,
           "largest_margin": max(margins, default=None),
           "median_gain": float(np.median([r["gain"] for r in checked])) if checked
           else None, "points": rows}
    print(json.dumps({k: v for k, v in out.items() if k != "points"}), flush=True)
    if a.json:
        a.json.write_text(json.dumps(out, indent=1, default=float))


if __name__ == "__main__":
    main()

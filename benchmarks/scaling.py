"""Time per Ipopt iteration vs the number of shooting intervals (issue 9).

    python benchmarks/scaling.py [--from RESULT] [--intervals 10 20 40 80]
                                 [--iterations 15] [--json PATH]

The default problem's optimum (``--from`` a result.json of it, or a fresh solve on the
coarse 4/6/4 grid) is resampled to N intervals in every phase and the last homotopy stage
runs for a fixed number of Ipopt iterations from there, with the same integrator steps
per interval at every N (so the integration work per interval is constant and only the
NLP grows). Per N: NLP size (variables, constraints, Jacobian and Hessian nonzeros),
seconds per iteration split into evaluation (functions, sensitivities, Hessian) and
Ipopt's own time, for the exact Hessian and for limited-memory quasi-Newton. The growth
exponent b of time per iteration ~ N^b is fitted by least squares on log-log.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np

from monoped.config import config_from_dict
from monoped.homotopy import Stage, run_homotopy
from monoped.solve import base_spec, build_model, shooting_options, solve_stride, solver_options
from monoped.stride import PHASE_NAMES
from shooting.guess import Guess, resample


def optimum(path: Path | None) -> Guess:
    if path is not None:
        return Guess.from_dict(json.loads(path.read_text())["solution"], PHASE_NAMES)
    config = config_from_dict({
        "problem": {"intervals": {"descent": 4, "stance": 6, "ascent": 4}},
        "solver": {"starts": [{"flight_time": 0.6, "k_alpha": 0.01}]}})
    best, _ = solve_stride(config)
    return best.homotopy.result.solution


def fit_exponent(ns: list[int], ts: list[float]) -> float:
    return float(np.polyfit(np.log(ns), np.log(ts), 1)[0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--from", dest="source", type=Path, default=None)
    ap.add_argument("--intervals", type=int, nargs="+", default=[10, 20, 40, 80])
    ap.add_argument("--iterations", type=int, default=15)
    ap.add_argument("--steps", type=int, default=4, help="RK4 steps per interval")
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args()
    config = config_from_dict({})
    model = build_model(config)
    spec = base_spec(config, model)
    sol = optimum(a.source)
    stage = Stage("cost", max_iterations=a.iterations)
    out: dict = {"steps_per_interval": a.steps, "iterations": a.iterations, "rows": []}
    print(f"{'N':>4} {'hessian':<15} {'n':>6} {'m':>7} {'nnz J':>8} {'s/it':>8} "
          f"{'eval s/it':>9} {'ipopt s/it':>10}")
    for hess in ("exact", "limited-memory"):
        per_it = []
        for n in a.intervals:
            guess = resample(sol, (n, n, n))
            opts = dataclasses.replace(solver_options(config), hessian_approximation=hess,
                                       max_iterations=a.iterations)
            shoot = shooting_options(config, (a.steps,) * 3)
            t = time.perf_counter()
            h = run_homotopy(model, spec, guess, (stage,), opts, shoot, max_resolves=0)
            wall = time.perf_counter() - t
            rec = h.stages[-1]
            its = max(rec.iterations, 1)
            nlp = h.nlp
            row = {"intervals": n, "hessian": hess, "n": nlp.n, "m": nlp.m,
                   "jacobian_nnz": int(nlp.jacobian_structure()[0].size),
                   "iterations": rec.iterations, "wall_s": wall,
                   "first_evaluation_s": rec.first_evaluation,
                   "s_per_iteration": (wall - rec.first_evaluation) / its,
                   "evaluation_s_per_iteration": rec.evaluation / its,
                   "ipopt_s_per_iteration": rec.ipopt / its, "status": rec.status}
            out["rows"].append(row)
            per_it.append(row["s_per_iteration"])
            print(f"{n:4d} {hess:<15} {nlp.n:6d} {nlp.m:7d} {row['jacobian_nnz']:8d} "
                  f"{row['s_per_iteration']:8.4f} {row['evaluation_s_per_iteration']:9.4f} "
                  f"{row['ipopt_s_per_iteration']:10.4f}")
        b = fit_exponent(a.intervals, per_it) if len(a.intervals) > 1 else math.nan
        out[f"exponent_{hess}"] = b
        print(f"  time per iteration ~ N^{b:.2f} ({hess})")
    if a.json:
        a.json.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

"""The COT against the shooting grid: uniform refinement against adaptive (issue 29).

    python benchmarks/convergence.py [--velocity 1.025] [--cost positive_motor_work]
                                     [--configurations PEA/PEA PEA/SEA SEA/PEA SEA/SEA]
                                     [--factors 1 2 3 4 6 7] [--tolerance 1e-4] [--json PATH]

For each configuration: the optimum on the starting grid (8/12/8, the homotopy from the
built-in guess, best certified start), then

* **uniform**: the same optimum carried onto grids of ``factor`` times the intervals of
  every phase (8/12/8, 16/24/16, ... 56/84/56), each warm from the one before (primal and
  dual, `shooting.transfer.onto_grid`: the same branch), the exact COT on each; the
  observed order p from the last three (differences shrinking like N^-p) and the limit
  it extrapolates to;
* **adaptive**: `shooting.refinement.refine` from the starting optimum with the default
  marking, to ``--tolerance`` (tighter than a study's, to see the estimate converge):
  every round's intervals, COT, estimate, iterations and seconds.

Written: per configuration both sequences, the limit, each sequence's error against it,
and the uniform grid of equal error interpolated (intervals) for the adaptive one's
final error: how many intervals, iterations and seconds the adaptive grid saves.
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
from monoped.discretization import StrideGrids, refinement_options
from monoped.solve import (
    _physics,
    build_model,
    certificate_options,
    solve_stride,
    solver_options,
    stages_of,
)
from shooting.refinement import refine
from shooting.regrid import refined_steps
from shooting.result import Result
from shooting.transfer import onto_grid


def observed_order(n: list[float], cot: list[float]) -> tuple[float, float]:
    """From the last three (intervals, COT): the order p with differences ~ N^-p and the
    limit the sequence extrapolates to (Richardson with the observed p)."""
    (n0, n1, n2), (c0, c1, c2) = n[-3:], cot[-3:]
    d1, d2 = c0 - c1, c1 - c2
    if d1 == 0.0 or d2 == 0.0 or d1 * d2 < 0.0:
        return math.nan, c2
    # d ~ a N^-p between consecutive grids: solve (d1 / d2) = ((n0^-p - n1^-p) /
    # (n1^-p - n2^-p)) for p by bisection
    def ratio(p: float) -> float:
        return (n0**-p - n1**-p) / (n1**-p - n2**-p)

    lo, hi = 1e-3, 12.0
    target = d1 / d2
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if (ratio(mid) - target) * (ratio(lo) - target) > 0:
            lo = mid
        else:
            hi = mid
    p = 0.5 * (lo + hi)
    a = d2 / (n1**-p - n2**-p)
    return p, c2 - a * n2**-p


def one(configuration: str, cost: str, v: float, factors: list[int],
        tolerance: float) -> dict[str, Any]:
    hip, leg = configuration.split("/")
    config = config_from_dict({"model": {"hip": hip, "leg": leg},
                               "problem": {"cost": cost, "velocity": v,
                                           "discretization": {"tolerance": None}}})
    model = build_model(config)
    t = time.perf_counter()
    best, _ = solve_stride(config)
    out: dict[str, Any] = {"configuration": configuration, "cold_seconds":
                           time.perf_counter() - t, "cold_cot": best.report["cot"],
                           "certified": best.report["certified"]}
    if not best.homotopy.result.success:
        return out
    hom, cert = best.homotopy, best.certificate

    def grids_of() -> StrideGrids:
        return StrideGrids(model, hom, lambda sol, c: _physics(config, model, sol, c),
                           stages_of(config)[-1], solver_options(config),
                           certificate_options(config), lambda m: None)

    # uniform: factor f cuts every starting interval into f equal parts
    uni = []
    g = grids_of()
    nlp, res = hom.nlp, hom.result
    for f in factors:
        t = time.perf_counter()
        if f > 1:
            grids = [np.linspace(0.0, 1.0, lay0.N * f + 1) for lay0 in hom.nlp.layouts]
            steps = tuple(tuple(int(k) for k in refined_steps(lay.taus, lay.steps, gr))
                          for lay, gr in zip(nlp.layouts, grids, strict=True))
            new = g.build(grids, steps)
            nlp, res = g.resolve(new, onto_grid(nlp, res.solution, new))
        value, c = g.measure(nlp, res) if res.success else (math.nan, None)
        uni.append({"factor": f, "intervals": [lay.N for lay in nlp.layouts],
                    "cot": value, "certified": bool(c is not None and c.success),
                    "iterations": 0 if f == 1 else g.records[-1].iterations,
                    "seconds": time.perf_counter() - t})
    ns = [float(sum(r["intervals"])) for r in uni if math.isfinite(r["cot"])]
    cots = [r["cot"] for r in uni if math.isfinite(r["cot"])]
    p, limit = observed_order(ns, cots) if len(cots) >= 3 else (math.nan, math.nan)
    out["uniform"] = uni
    out["observed_order"] = p
    out["limit"] = limit
    # adaptive
    g = grids_of()
    t = time.perf_counter()
    opt = dataclasses.replace(refinement_options(config), tolerance=tolerance, max_rounds=8,
                              max_intervals=1200)
    first = _physics(config, model, hom.result.solution, cert)
    _, _, _, record = refine(hom.nlp, hom.result, g.build, g.resolve, g.measure, opt,
                             float(first["cot"]), Result(success=True,
                                                         simulation=cert.simulation))
    out["adaptive"] = {"rounds": record.rounds, "error_estimate": record.error,
                       "reason": record.reason, "seconds": time.perf_counter() - t}
    if math.isfinite(limit):
        for r in uni:
            r["error"] = (r["cot"] - limit) / limit
        for r in record.rounds:
            r["true_error"] = None if r["value"] is None else (r["value"] - limit) / limit
        final = record.rounds[record.kept]
        err = (final["value"] - limit) / limit
        # the uniform grid of that error: N where a N^-p = err (the fitted law)
        if err > 0.0 and math.isfinite(p):
            n_last, e_last = ns[-1], (cots[-1] - limit) / limit
            out["uniform_intervals_for_adaptive_error"] = n_last * (e_last / err) ** (1.0 / p)
        out["adaptive_intervals"] = sum(final["intervals"])
        out["adaptive_iterations"] = sum(r["iterations"] for r in record.rounds[1:])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--velocity", type=float, default=1.025)
    ap.add_argument("--cost", default="positive_motor_work")
    ap.add_argument("--configurations", nargs="+",
                    default=["PEA/PEA", "PEA/SEA", "SEA/PEA", "SEA/SEA"])
    ap.add_argument("--factors", nargs="+", type=int, default=[1, 2, 3, 4, 6, 7])
    ap.add_argument("--tolerance", type=float, default=1e-4)
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args()
    rows = []
    for configuration in a.configurations:
        r = one(configuration, a.cost, a.velocity, a.factors, a.tolerance)
        rows.append(r)
        print(json.dumps({k: v for k, v in r.items() if k not in ("uniform", "adaptive")}),
              flush=True)
        for u in r.get("uniform", []):
            print(f"  uniform {u['intervals']}: COT {u['cot']:.6f}, {u['iterations']} it, "
                  f"{u['seconds']:.1f} s", flush=True)
        for rd in r.get("adaptive", {}).get("rounds", []):
            print(f"  adaptive {rd['intervals']}: COT {rd['value']}, estimate "
                  f"{rd['error']}, {rd['iterations']} it, {rd['seconds']:.1f} s", flush=True)
    out = {"velocity": a.velocity, "cost": a.cost, "factors": a.factors,
           "tolerance": a.tolerance, "configurations": rows}
    if a.json:
        a.json.write_text(json.dumps(out, indent=1, default=float))


if __name__ == "__main__":
    main()

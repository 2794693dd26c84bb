"""Exact against limited-memory Hessian over every configuration x cost: the same NLP from
the same start, as a study's continuation meets it.

    python benchmarks/hessians.py --from results/cfg-lifted [--velocity 1.025] [--step 0.1]
                                  [--max-iterations 1000] [--jobs 1] [--out DIR] [--json PATH]

For each shipped configuration x cost config whose optimum at ``--velocity`` is certified
in ``--from`` (a `benchmarks/configurations.py` output folder), a warm-started speed step
to ``velocity + step`` (one stage, the donor's primal and dual solution and NLP rows) is
solved with ``solver.hessian_approximation`` exact and limited-memory, each through
`monoped-opt run` (its certificate included) with at most ``--max-iterations`` Ipopt
iterations. Prints a Markdown table: status, certified, COT, iterations, wall time per
Hessian, and how many of the configs each converged and certified.
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from configurations import ROOT, run_one

HESSIANS = ("exact", "limited-memory")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--from", dest="donors", type=Path, required=True)
    ap.add_argument("--velocity", type=float, default=1.025)
    ap.add_argument("--step", type=float, default=0.1)
    ap.add_argument("--max-iterations", type=int, default=1000)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "hessians")
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args()
    v = round(a.velocity + a.step, 6)
    jobs = []
    for cfg in sorted((ROOT / "configs").glob("*_*_*.yaml")):
        donor = a.donors / f"{cfg.stem}@{a.velocity}" / "result.json"
        if not donor.exists() or not json.loads(donor.read_text()).get("certified"):
            print(f"{cfg.stem}: no certified donor at v = {a.velocity} in {a.donors}, skipped")
            continue
        for hess in HESSIANS:
            jobs.append((f"{cfg.stem}@{v}-{hess}", cfg, v, hess, donor))

    def one(job: tuple) -> dict:
        name, cfg, vel, hess, donor = job
        doc = run_one(name, cfg, vel, a.out, (f"solver.hessian_approximation={hess}",
                                             f"solver.max_iterations={a.max_iterations}"),
                      warm_start=donor)
        doc["hessian"] = hess
        doc["config"] = cfg.stem
        print(f"{name}: {doc.get('status', 'no result')}, certified {doc.get('certified')}, "
              f"{doc.get('iterations')} it, {doc.get('wall') or 0:.1f} s", flush=True)
        return doc

    with ThreadPoolExecutor(max(1, a.jobs)) as pool:
        rows = list(pool.map(one, jobs))
    lines = [f"| config (v = {v:g}, warm from {a.velocity:g}) | exact: status, COT, it, s | "
             "limited-memory: status, COT, it, s |", "|---|---|---|"]
    by = {(r["config"], r["hessian"]): r for r in rows}

    def cell(r: dict) -> str:
        if "status" not in r:
            return "no result"
        cot = f"{r['cot']:.6g}" if isinstance(r.get("cot"), float) else "-"
        cert = "certified" if r.get("certified") else "not certified"
        return f"{r['status']}, {cert}, {cot}, {r.get('iterations')} it, {r['wall']:.1f} s"

    for c in sorted({r["config"] for r in rows}):
        lines.append(f"| {c} | {cell(by[c, 'exact'])} | {cell(by[c, 'limited-memory'])} |")
    summary = {h: {"runs": sum(r["hessian"] == h for r in rows),
                   "certified": sum(r["hessian"] == h and bool(r.get("certified"))
                                    for r in rows),
                   "iterations": sum(r.get("iterations") or 0 for r in rows
                                     if r["hessian"] == h),
                   "wall_s": sum(r.get("wall") or 0.0 for r in rows if r["hessian"] == h)}
               for h in HESSIANS}
    for h, s in summary.items():
        lines.append(f"| all ({h}) | {s['certified']} of {s['runs']} certified, "
                     f"{s['iterations']} it, {s['wall_s']:.0f} s | |")
    print("\n".join(lines))
    if a.json:
        a.json.write_text(json.dumps({"velocity": v, "donor_velocity": a.velocity,
                                      "summary": summary,
                                      "runs": [{k: r.get(k) for k in
                                                ("config", "hessian", "status", "certified",
                                                 "cot", "iterations", "wall")}
                                               for r in rows]}, indent=1))


if __name__ == "__main__":
    main()

"""`monoped-opt run`'s dCOT*/dv against the central difference of two warm re-solves.

    python benchmarks/run_sensitivity.py [--points FOLDER ...] [--h 0.01] [--jobs 2]
                                         [--out results/run-sensitivity] [--json PATH]

For each committed study point (a folder with its motion.json; default: one per
configuration of results/paper at v = 1.025, positive motor work, and one with
electrical losses), three runs of `monoped-opt run`: warm from the committed motion at
its speed v (its result.json has ``sensitivities``), then at v + h and v - h, each warm
from that result (primal and dual, the same grid and discretization: the NLP that the
sensitivity differentiates, so without the certificate's refinement, which would move a
re-solve onto another NLP). The central difference of the
re-solved COTs (the NLP's, ``cot_smoothed``, which the envelope theorem differentiates,
and the exact ``cot`` on the re-simulation) against the run's ``sensitivities.velocity``
(the goal of issue 31: within 3 %) and ``sensitivities.exact.velocity``; the number of
parameter sensitivities beside it. A table in Markdown; the runs are kept under --out
(an interrupted batch resumes).
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from configurations import ROOT, run_one

PAPER = ROOT / "results" / "paper"
POINTS = [PAPER / f"{c}_positive_motor_work" / "v1.025"
          for c in ("pea_pea", "pea_sea", "sea_pea", "sea_sea")] + \
    [PAPER / "pea_sea_electrical_losses" / "v0.825"]
GOAL = 0.03        # relative agreement of dCOT*/dv with the central difference


def runs_of(point: Path, h: float, out: Path) -> tuple[dict, dict, dict]:
    """The runs at v (warm from the motion), v + h and v - h (warm from the first)."""
    motion = json.loads((point / "motion.json").read_text())
    conf, cost, v = motion["configuration"], motion["cost"], float(motion["velocity"])
    sets = (f"model.hip={conf['hip']}", f"model.leg={conf['leg']}", f"problem.cost={cost}")
    name = f"{conf['hip']}_{conf['leg']}_{cost}_v{v:.3f}".lower()
    cfg = ROOT / "configs" / "default.yaml"
    center = run_one(name, cfg, v, out, sets, point)
    # the derivative is the NLP's, on the optimum's discretization: the re-solves stay on
    # it (no certificate refinement; certified or not, they say)
    same = (*sets, "certificate.refinements=0")
    up = run_one(f"{name}+{h:g}", cfg, v + h, out, same, out / name)
    down = run_one(f"{name}-{h:g}", cfg, v - h, out, same, out / name)
    return center, up, down


def compare(point: Path, h: float, runs: tuple[dict, dict, dict]) -> dict:
    center, up, down = runs
    row = {"point": str(point.relative_to(ROOT)) if point.is_relative_to(ROOT) else str(point),
           "certified": [bool(r.get("certified")) for r in runs]}
    sens = center.get("sensitivities") or {}
    row["n_parameters"] = len(sens.get("parameters") or {})
    row["dcot_dv"] = sens.get("velocity")
    row["dcot_dv_exact"] = (sens.get("exact") or {}).get("velocity")
    for key, name in (("cot_smoothed", "central_nlp"), ("cot", "central_exact")):
        a, b = up.get(key), down.get(key)
        row[name] = None if a is None or b is None else (a - b) / (2 * h)
    for mine, theirs in (("dcot_dv", "central_nlp"), ("dcot_dv_exact", "central_exact")):
        x, y = row[mine], row[theirs]
        row[f"{mine}_relative_error"] = None if x is None or not y else abs(x - y) / abs(y)
    err = row["dcot_dv_relative_error"]
    row["within_goal"] = bool(center.get("success") and up.get("success") and
                              down.get("success") and err is not None and err <= GOAL)
    row["iterations"] = [r.get("iterations") for r in runs]
    row["wall_s"] = [r.get("wall") for r in runs]
    return row


def table(rows: list[dict]) -> str:
    def f(x: float | None, fmt: str = ".5g") -> str:
        return "-" if x is None else format(x, fmt)

    lines = ["| point | dCOT*/dv (run) | central diff. (NLP COT) | rel. error | exact "
             "dCOT*/dv | central diff. (exact COT) | rel. error | parameters | within 3 % "
             "| iterations (v, v+h, v-h) | certified |", "|---" * 11 + "|"]
    for r in rows:
        lines.append(
            f"| {r['point']} | {f(r['dcot_dv'])} | {f(r['central_nlp'])} | "
            f"{f(r['dcot_dv_relative_error'], '.2%')} | {f(r['dcot_dv_exact'])} | "
            f"{f(r['central_exact'])} | {f(r['dcot_dv_exact_relative_error'], '.2%')} | "
            f"{r['n_parameters']} | {'yes' if r['within_goal'] else 'no'} | "
            f"{', '.join(map(str, r['iterations']))} | "
            f"{', '.join('yes' if c else 'no' for c in r['certified'])} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", type=Path, nargs="+", default=POINTS)
    ap.add_argument("--h", type=float, default=0.01)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "run-sensitivity")
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args()
    with ThreadPoolExecutor(a.jobs) as pool:
        runs = list(pool.map(lambda p: runs_of(p, a.h, a.out), a.points))
    rows = [compare(p, a.h, r) for p, r in zip(a.points, runs, strict=True)]
    print(table(rows))
    if a.json:
        a.json.write_text(json.dumps({"h": a.h, "goal": GOAL, "points": rows}, indent=1))


if __name__ == "__main__":
    main()

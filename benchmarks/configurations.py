"""Every shipped configuration x cost config at given speeds, solved by `monoped-opt run`'s
pipeline (built-in guess, multi-start, homotopy, certificate): one row per run.

    python benchmarks/configurations.py [--velocities 0.525 1.025] [--jobs 2]
                                        [--out results/configurations] [--json PATH]
                                        [--set problem.transcription=condensed ...]

Each run is a separate process (`monoped-opt run CONFIG --set problem.velocity=V`), `--jobs`
at a time, writing its result.json under --out; the table is built from those files (so
an interrupted batch resumes: finished runs are skipped). Prints a Markdown table: COT,
parameters, iterations, wall time, certificate.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHORT = {"k_alpha": "k_a", "k_l": "k_l", "ubar_alpha": "ub_a", "ubar_l": "ub_l",
         "u_off_alpha": "off_a", "u_off_l": "off_l"}


def runs(velocities: list[float]) -> list[tuple[str, Path, float]]:
    out = [("default", ROOT / "configs" / "default.yaml", 1.025)]
    for cfg in sorted((ROOT / "configs").glob("*_*_*.yaml")):
        for v in velocities:
            out.append((f"{cfg.stem}@{v}", cfg, v))
    return out


def run_one(name: str, cfg: Path, v: float, out: Path, overrides: tuple[str, ...] = (),
            warm_start: Path | None = None) -> dict:
    folder = out / name
    result = folder / "result.json"
    if not result.exists():
        folder.mkdir(parents=True, exist_ok=True)
        t = time.perf_counter()
        exe = Path(sys.executable).with_name("monoped-opt")
        with open(folder / "run.log", "w") as log:
            sets = [a for kv in (f"problem.velocity={v}", *overrides) for a in ("--set", kv)]
            warm = [] if warm_start is None else ["--warm-start", str(warm_start)]
            subprocess.run([str(exe), "run", str(cfg), "--out", str(folder), *sets, *warm],
                           stdout=log, stderr=subprocess.STDOUT, cwd=ROOT, check=False)
        (folder / "wall.txt").write_text(f"{time.perf_counter() - t:.2f}\n")
    doc = json.loads(result.read_text()) if result.exists() else {}
    wall = folder / "wall.txt"
    doc["wall"] = float(wall.read_text()) if wall.exists() else None
    doc["name"] = name
    return doc


def table(rows: list[dict]) -> str:
    head = ("| run | COT | status | certified | energy balance | re-simulation | parameters | "
            "iterations | wall s | winner | starts (COT) | note |")
    lines = [head, "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "status" not in r:
            lines.append(f"| {r['name']} | | no result | | | | | | | | | |")
            continue
        checks = " | ".join(f"{r[k]:.1e}" if isinstance(r.get(k), float) else "-"
                            for k in ("energy_balance_residual", "resimulation_max_error"))
        last = (r.get("stages") or [{}])[-1]
        winner = f"{r.get('chosen_start', '')}, last stage {last.get('chosen', 'warm')}"
        starts = ", ".join(f"{s['label']} " + (f"{s['cot']:.4g}" if s["certified"] else "-")
                           for s in r.get("starts", []))
        par = ", ".join(f"{SHORT[k]} {v:.4g}" for k, v in r["parameters"].items())
        note = "" if r["certified"] else "; ".join(r["certificate"]["reasons"])[:240]
        cot = "-" if r["cot"] is None else f"{r['cot']:.6g}"
        lines.append(f"| {r['name']} | {cot} | {r['status']} | "
                     f"{'yes' if r['certified'] else 'no'} | {checks} | {par} | "
                     f"{r['iterations']} | {r['wall']:.1f} | {winner} | {starts} | {note} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--velocities", type=float, nargs="+", default=[0.525, 1.025])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "configurations")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a config override for every run (as monoped-opt run --set)")
    a = ap.parse_args()
    todo = runs(a.velocities)
    with ThreadPoolExecutor(a.jobs) as pool:
        rows = list(pool.map(lambda r: run_one(*r, a.out, tuple(a.set)), todo))
    print(table(rows))
    if a.json:
        keep = ("name", "cot", "status", "certified", "parameters", "iterations", "wall",
                "phase_durations", "apex_height", "energy_balance_residual",
                "resimulation_max_error", "timing")
        a.json.write_text(json.dumps([{k: r.get(k) for k in keep} for r in rows], indent=1))


if __name__ == "__main__":
    main()

"""How a COT gap between configurations depends on the model choices docs/model.md had to
make where the paper is silent: each variant is a set of config overrides, solved for every
configuration warm-started from a study's optimum at that cost and speed (a
continuation in the model parameter), one `monoped-opt run` each.

    python benchmarks/sensitivity.py [--study results/paper] [--cost electrical_losses]
        [--velocity 0.825] [--configurations PEA/PEA PEA/SEA] [--jobs 2]
        [--variant NAME KEY=VALUE ...] [--out results/sensitivity] [--json PATH]

Without --variant, the built-in variants below. Prints a Markdown table: the COT of each
configuration per variant (certified or not), and the gap of each configuration over
the last one listed, in percent.
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from configurations import ROOT, run_one

# MODEL.md's choices where the paper is silent, and what else they could have been
VARIANTS: dict[str, tuple[str, ...]] = {
    "MODEL.md (base)": (),
    "leg damping x2 (zeta_l 0.4)": ("model.parameters.zeta_l=0.4",),
    # leg damping relative to the whole mass instead of the lower leg: b_l = 2 zeta
    # sqrt(k_l m_o), i.e. zeta_l x sqrt(m_o / m3) = 0.2 x sqrt(10)
    "leg damping ref. m_o": ("model.parameters.zeta_l=0.632",),
    "rotor inertia x0.1": ("model.parameters.j_unsc_alpha=0.0251",
                           "model.parameters.j_unsc_l=0.0251"),
    "rotor inertia x0.25": ("model.parameters.j_unsc_alpha=0.06275",
                            "model.parameters.j_unsc_l=0.06275"),
    "rotor inertia x0.5": ("model.parameters.j_unsc_alpha=0.1255",
                           "model.parameters.j_unsc_l=0.1255"),
    "rotor inertia x2": ("model.parameters.j_unsc_alpha=0.502",
                         "model.parameters.j_unsc_l=0.502"),
    "point foot (r_foot 0.01)": ("model.parameters.r_foot=0.01",),
}


def point(study: Path, configuration: str, cost: str, v: float) -> Path:
    """The study's point folder (its result.json, or in a clean clone its motion.json:
    either is a warm start)."""
    hip, leg = configuration.split("/")
    return study / f"{hip.lower()}_{leg.lower()}_{cost}" / f"v{v:.3f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--study", type=Path, default=ROOT / "results" / "paper")
    ap.add_argument("--cost", default="electrical_losses")
    ap.add_argument("--velocity", type=float, default=0.825)
    ap.add_argument("--configurations", nargs="+", default=["PEA/PEA", "PEA/SEA"])
    ap.add_argument("--variant", nargs="+", action="append", metavar=("NAME", "KEY=VALUE"),
                    help="a variant: its name, then its config overrides (repeatable)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "sensitivity")
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args()
    variants = {v[0]: tuple(v[1:]) for v in a.variant} if a.variant else VARIANTS
    todo = []
    for name, sets in variants.items():
        for conf in a.configurations:
            hip, leg = conf.split("/")
            warm = point(a.study, conf, a.cost, a.velocity)
            if not any((warm / f).exists() for f in ("result.json", "motion.json")):
                raise SystemExit(f"{warm}: no study result to warm-start {conf} from")
            tag = f"{name}|{conf}"
            folder = "".join(ch if ch.isalnum() else "_" for ch in tag)
            todo.append((tag, folder, (f"model.hip={hip}", f"model.leg={leg}",
                                       f"problem.cost={a.cost}", *sets), warm))
    cfg = ROOT / "configs" / "default.yaml"
    with ThreadPoolExecutor(a.jobs) as pool:
        docs = list(pool.map(lambda t: run_one(t[1], cfg, a.velocity, a.out, t[2], t[3]),
                             todo))
    cot = {t[0]: d for t, d in zip(todo, docs, strict=True)}
    ref = a.configurations[-1]
    head = " | ".join(a.configurations)
    gaps = " | ".join(f"{c} vs {ref}" for c in a.configurations[:-1])
    lines = [f"| variant ({a.cost}, v = {a.velocity}) | {head} | {gaps} |",
             "|---" * (1 + 2 * len(a.configurations) - 1) + "|"]
    rows = []
    for name in variants:
        got = [cot[f"{name}|{c}"] for c in a.configurations]
        cells = [f"{d['cot']:.5g}" + ("" if d.get("certified") else " (not certified)")
                 if d.get("cot") is not None else f"failed ({d.get('status', 'no result')})"
                 for d in got]
        base = got[-1].get("cot")
        gap = [f"{100 * (d['cot'] / base - 1):+.1f} %" if d.get("cot") and base else "-"
               for d in got[:-1]]
        lines.append(f"| {name} | " + " | ".join(cells + gap) + " |")
        rows.append({"variant": name, "overrides": list(variants[name]),
                     "cot": {c: d.get("cot") for c, d in zip(a.configurations, got,
                                                             strict=True)},
                     "certified": {c: bool(d.get("certified")) for c, d in
                                   zip(a.configurations, got, strict=True)}})
    print("\n".join(lines))
    if a.json:
        a.json.write_text(json.dumps({"cost": a.cost, "velocity": a.velocity,
                                      "variants": rows}, indent=1))


if __name__ == "__main__":
    main()

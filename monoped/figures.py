"""Figures and the comparison table of a study or a run (`monoped-opt plot`, `compare`).

From a study folder (its ``index.csv``):

* ``fig2_cot.{png,pdf}``: cost of transport vs speed, the four configurations, one panel
  per cost (the paper's Fig. 2); points without a certified optimum marked x at the
  bottom of their panel;
* ``fig3_losses.{png,pdf}``: the loss breakdown (damping hip/leg, negative work hip/leg,
  collision, as COT) per configuration and speed for the positive-work cost (Fig. 3);
* ``morphology.{png,pdf}``: the optimal stiffnesses, no-load speeds, apex height and
  offsets vs speed.

From a run folder (its ``result.json`` and ``trajectory.npz``): ``trajectories`` (joint
and motor coordinates, motor forces and powers over the stride, phases shaded) and
``gait.gif`` (a stick-figure animation). :func:`comparison` is the paper's table.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from monoped.study import read_index

CONFIG_ORDER = ("PEA/PEA", "PEA/SEA", "SEA/PEA", "SEA/SEA")
COST_ORDER = ("positive_motor_work", "electrical_losses", "positive_electrical_work")
COST_LABEL = {"positive_motor_work": "positive motor work",
              "electrical_losses": "electrical losses",
              "positive_electrical_work": "positive electrical work"}
STYLE = {"PEA/PEA": ("tab:blue", "o"), "PEA/SEA": ("tab:orange", "s"),
         "SEA/PEA": ("tab:green", "^"), "SEA/SEA": ("tab:red", "D")}
PAPER = {  # MODEL.md section 5: what the paper quotes
    ("positive_motor_work", 1.025): {"PEA/SEA": 0.197, "SEA/SEA": 0.197,
                                     "SEA/PEA": 0.197 * 1.1386, "PEA/PEA": 0.197 * 1.3168},
}
PAPER_GAPS = [
    ("positive_motor_work", 1.025, "SEA/PEA", "PEA/SEA", 13.86),
    ("positive_motor_work", 1.025, "PEA/PEA", "PEA/SEA", 31.68),
    ("positive_motor_work", 1.425, "SEA/SEA", "PEA/SEA", 38.72),
    ("electrical_losses", 0.825, "PEA/PEA", "PEA/SEA", 153.0),
]


def _f(x: str | None) -> float:
    try:
        return float(x) if x not in (None, "") else math.nan
    except ValueError:
        return math.nan


def _table(rows: list[dict[str, str]]) -> dict[tuple[str, str], list[dict[str, Any]]]:
    out: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        out.setdefault((r["configuration"], r["cost"]), []).append(r)
    for key in out:
        out[key].sort(key=lambda r: _f(r["velocity"]))
    return out


def _save(fig: Any, folder: Path, name: str) -> list[Path]:
    paths = []
    for ext in ("png", "pdf"):
        p = folder / f"{name}.{ext}"
        fig.savefig(p, dpi=150, bbox_inches="tight")
        paths.append(p)
    return paths


CLIP = 2.5   # Fig. 2's axis: this many times the median certified COT of the panel


def study_figures(folder: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_index(folder)
    if not rows:
        raise FileNotFoundError(f"{folder}: no index.csv of a study")
    tab = _table(rows)
    costs = [c for c in COST_ORDER if any(k[1] == c for k in tab)]
    configs = [c for c in CONFIG_ORDER if any(k[0] == c for k in tab)]
    paths: list[Path] = []
    fig, axes = plt.subplots(1, len(costs), figsize=(5 * len(costs), 4), squeeze=False)
    for ax, cost in zip(axes[0], costs, strict=True):
        cots = [_f(r["cot"]) for conf in configs for r in tab.get((conf, cost), [])
                if r["certified"] == "1"]
        # the slowest hops cost many times the rest: the axis ends at CLIP times the
        # median COT, and a point above it is drawn on the edge with its value
        top = CLIP * float(np.median(cots)) if cots else 1.0
        for row, conf in enumerate(configs):
            pts = tab.get((conf, cost), [])
            ok = [r for r in pts if r["certified"] == "1"]
            bad = [r for r in pts if r["certified"] != "1"]
            color, marker = STYLE[conf]
            ax.plot([_f(r["velocity"]) for r in ok], [min(_f(r["cot"]), top) for r in ok],
                    marker=marker, color=color, label=conf, ms=4)
            for r in ok:
                if _f(r["cot"]) > top:
                    ax.annotate(f"{_f(r['cot']):.3g}", (_f(r["velocity"]), top),
                                xytext=(4, -10 - 9 * row), textcoords="offset points",
                                color=color, fontsize=7)
            if bad:
                # one strip per configuration below zero, so that no configuration's
                # marks hide another's
                ax.plot([_f(r["velocity"]) for r in bad], [-0.05 * top * (row + 1)] * len(bad),
                        "x", color=color, ms=6)
        ax.set_ylim(bottom=-0.05 * top * (len(configs) + 1), top=1.02 * top)
        ax.set_title(COST_LABEL[cost])
        ax.set_xlabel("forward speed v [sqrt(g l_o)]")
        ax.set_ylabel("cost of transport [-]")
        ax.grid(alpha=0.3)
    axes[0][0].legend(title="hip/leg (x: no certified optimum)", loc="upper center")
    paths += _save(fig, folder, "fig2_cot")
    plt.close(fig)

    parts = ("damping_hip", "damping_leg", "negative_work_hip", "negative_work_leg",
             "collision")
    cost = "positive_motor_work"
    fig, axes = plt.subplots(1, len(configs), figsize=(4 * len(configs), 3.6), squeeze=False,
                             sharex=True, sharey=True)
    totals = [sum(_f(r[part]) for part in parts) / (_f(r["velocity"]) * _f(r["stride_time"]))
              for conf in configs for r in tab.get((conf, cost), []) if r["certified"] == "1"]
    top = CLIP * float(np.median(totals)) if totals else 1.0
    for ax, conf in zip(axes[0], configs, strict=True):
        pts = [r for r in tab.get((conf, cost), []) if r["certified"] == "1"]
        v = np.array([_f(r["velocity"]) for r in pts])
        bottom = np.zeros(len(pts))
        for part in parts:
            val = np.array([_f(r[part]) / (_f(r["velocity"]) * _f(r["stride_time"]))
                            for r in pts])
            ax.bar(v, val, width=0.07, bottom=bottom, label=part.replace("_", " "))
            bottom += val
        for x, total in zip(v, bottom, strict=True):
            if total > top:       # a bar past the axis: its total at the edge
                ax.annotate(f"{total:.3g}", (x, top), xytext=(4, -10),
                            textcoords="offset points", fontsize=7)
        ax.set_ylim(0.0, 1.02 * top)
        ax.set_title(conf)
        ax.set_xlabel("forward speed v [sqrt(g l_o)]")
    axes[0][0].set_ylabel("loss as COT [-]")
    axes[0][-1].legend(fontsize=7)
    paths += _save(fig, folder, "fig3_losses")
    plt.close(fig)

    quantities = [("k_alpha", "k_alpha [m_o g l_o/rad]"), ("k_l", "k_l [m_o g/l_o]"),
                  ("ubar_alpha", "ubar_alpha [sqrt(g l_o)]"), ("ubar_l", "ubar_l [sqrt(g l_o)]"),
                  ("apex_height", "apex height [l_o]"), ("u_off_l", "u_off_l [l_o]")]
    fig, axes = plt.subplots(len(costs), len(quantities),
                             figsize=(3.2 * len(quantities), 2.8 * len(costs)), squeeze=False)
    for i, cost in enumerate(costs):
        for j, (q, label) in enumerate(quantities):
            ax = axes[i][j]
            for conf in configs:
                pts = [r for r in tab.get((conf, cost), []) if r["certified"] == "1"]
                color, marker = STYLE[conf]
                ax.plot([_f(r["velocity"]) for r in pts], [_f(r[q]) for r in pts],
                        marker=marker, color=color, ms=3, label=conf)
            if q.startswith("k_"):
                ax.set_yscale("log")
            ax.set_title(f"{label}\n{COST_LABEL[cost]}", fontsize=8)
            ax.set_xlabel("v", fontsize=8)
    axes[0][0].legend(fontsize=6)
    paths += _save(fig, folder, "morphology")
    plt.close(fig)
    return paths


def comparison(folder: Path) -> str:
    """The paper's comparison (MODEL.md section 5) beside ours, as Markdown."""
    rows = read_index(folder)
    tab = _table(rows)

    def cot(conf: str, cost: str, v: float) -> float:
        for r in tab.get((conf, cost), []):
            if abs(_f(r["velocity"]) - v) < 1e-9 and r["certified"] == "1":
                return _f(r["cot"])
        return math.nan

    lines = ["| cost | v | " + " | ".join(CONFIG_ORDER) + " |",
             "|---|---|" + "---|" * len(CONFIG_ORDER)]
    for cost, v in (("positive_motor_work", 0.325), ("positive_motor_work", 1.025),
                    ("positive_motor_work", 1.425), ("electrical_losses", 0.825)):
        vals = [cot(c, cost, v) for c in CONFIG_ORDER]
        lines.append(f"| {COST_LABEL[cost]} | {v} | " + " | ".join(
            "-" if math.isnan(x) else f"{x:.4g}" for x in vals) + " |")
    lines += ["", "| comparison | paper | ours |", "|---|---|---|"]
    for cost, v, a, b, paper in PAPER_GAPS:
        ca, cb = cot(a, cost, v), cot(b, cost, v)
        ours = "-" if math.isnan(ca) or math.isnan(cb) else f"{100 * (ca / cb - 1):+.1f} %"
        lines.append(f"| {a} vs {b}, {COST_LABEL[cost]}, v = {v} | +{paper:.2f} % | {ours} |")
    lines += ["", "| configuration | highest certified speed per cost |", "|---|---|"]
    for conf in CONFIG_ORDER:
        best = []
        for cost in COST_ORDER:
            vs = [_f(r["velocity"]) for r in tab.get((conf, cost), []) if r["certified"] == "1"]
            best.append(f"{COST_LABEL[cost]}: {max(vs) if vs else '-'}")
        lines.append(f"| {conf} | " + "; ".join(best) + " |")
    lines += ["", "| cost | v | optimal configuration |", "|---|---|---|"]
    for cost in COST_ORDER:
        speeds = sorted({_f(r["velocity"]) for (c, k), rs in tab.items() if k == cost
                         for r in rs})
        for v in speeds:
            vals = {c: cot(c, cost, v) for c in CONFIG_ORDER}
            vals = {c: x for c, x in vals.items() if not math.isnan(x)}
            if vals:
                lines.append(f"| {COST_LABEL[cost]} | {v} | {min(vals, key=vals.get)} |")
    return "\n".join(lines)


def run_figures(folder: Path) -> list[Path]:
    """Trajectories and the gait animation of one run folder."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    doc = json.loads((folder / "result.json").read_text())
    npz = np.load(folder / "trajectory.npz")
    t, x, u, phase = npz["t"], npz["x"], npz["u"], npz["phase"]
    coords = list(doc["coordinates"])
    nq = len(coords)
    paths: list[Path] = []
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)

    def shade(ax: Any) -> None:
        for k in np.unique(phase):
            sel = t[phase == k]
            if k == 1:
                ax.axvspan(sel.min(), sel.max(), color="0.9", zorder=0)

    for name in coords[2:]:
        axes[0].plot(t, x[:, coords.index(name)], label=name)
    axes[0].set_ylabel("coordinates [l_o, rad]")
    axes[1].plot(t, x[:, 1], label="y (body)")
    axes[1].set_ylabel("height [l_o]")
    axes[2].plot(t, u[:, 0], label="F_alpha")
    axes[2].plot(t, u[:, 1], label="F_l")
    axes[2].set_ylabel("motor force [m_o g (l_o)]")
    w = np.stack([x[:, nq + coords.index(m if m in coords else j)] for m, j in
                  (("u_alpha", "alpha"), ("u_l", "l"))], axis=1)
    axes[3].plot(t, u[:, 0] * w[:, 0], label="P_alpha")
    axes[3].plot(t, u[:, 1] * w[:, 1], label="P_l")
    axes[3].set_ylabel("motor power [m_o g sqrt(g l_o)]")
    axes[3].set_xlabel("time [sqrt(l_o/g)] (stance shaded)")
    for ax in axes:
        shade(ax)
        ax.legend(fontsize=7, loc="upper right")
        ax.grid(alpha=0.3)
    conf = doc["configuration"]
    fig.suptitle(f"{conf['hip']}/{conf['leg']}, {doc['cost']}, v = {doc['velocity']}, "
                 f"COT {doc['cot']:.4g}")
    paths += _save(fig, folder, "trajectories")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.set_aspect("equal")
    ax.axhline(0.0, color="k", lw=1)
    ax.set_xlim(x[:, 0].min() - 1.2, x[:, 0].max() + 1.2)
    ax.set_ylim(-0.1, x[:, 1].max() + 0.4)
    body, = ax.plot([], [], "k-", lw=4)
    leg, = ax.plot([], [], "-", color="tab:blue", lw=2)
    foot, = ax.plot([], [], "o", color="tab:blue")
    frames = np.linspace(0, len(t) - 1, min(len(t), 80)).astype(int)

    def draw(i: int) -> tuple:
        q = x[i, :nq]
        phi, gam, ll = q[2], q[2] + q[3], q[4]
        bx = q[0] + 0.3 * np.array([-np.cos(phi), np.cos(phi)])
        by = q[1] + 0.3 * np.array([-np.sin(phi), np.sin(phi)])
        fx, fy = q[0] + ll * np.sin(gam), q[1] - ll * np.cos(gam)
        body.set_data(bx, by)
        leg.set_data([q[0], fx], [q[1], fy])
        foot.set_data([fx], [fy])
        return body, leg, foot

    anim = FuncAnimation(fig, draw, frames=frames, blit=True)
    gif = folder / "gait.gif"
    anim.save(gif, writer=PillowWriter(fps=20))
    plt.close(fig)
    paths.append(gif)
    return paths


__all__ = ["comparison", "run_figures", "study_figures"]

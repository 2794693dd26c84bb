"""Figures and the comparison table of a study or a run (`monoped-opt plot`, `compare`).

From a study folder (its ``index.csv``):

* ``fig2_cot.{png,pdf}``: cost of transport vs speed, the four configurations, one panel
  per cost (the paper's Fig. 2); local-optimum suspects ringed; speeds without a
  certified optimum marked x in a strip of their own under each panel (never on the COT
  axis);
* ``fig3_losses.{png,pdf}``: the loss breakdown (damping hip/leg, negative work hip/leg,
  collision, as COT) per configuration and speed for the positive-work cost (Fig. 3);
* ``morphology.{png,pdf}``: the optimal stiffnesses, no-load speeds, apex height and
  offsets vs speed.

From a run folder (its ``result.json`` and ``trajectory.npz``) or a committed study point
(its ``motion.json``, re-simulated): ``trajectories`` and ``gait.gif``
(`monoped.stride_plots`). :func:`comparison` is the paper's table.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from monoped.study import SPIKE, read_index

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
VELOCITY_LABEL = "forward speed v [sqrt(g l_o)]"


def local_optimum_suspects(points: list[tuple[float, float | None]]) -> list[int]:
    """Indices of the certified COTs above ``SPIKE`` times both certified neighbours'.

    ``points`` are (speed, COT or None when not certified) sorted by speed. A single
    point that far above both of its neighbours on a smooth speed sweep is most likely a
    worse local optimum than theirs (the study's criterion for another start), so the
    figures mark it rather than let it read as a feature of the configuration.
    """
    out = []
    for i in range(1, len(points) - 1):
        lo, here, hi = points[i - 1][1], points[i][1], points[i + 1][1]
        if here is not None and lo is not None and hi is not None \
                and here > SPIKE * max(lo, hi):
            out.append(i)
    return out


def _cot_points(pts: list[dict[str, Any]]) -> list[tuple[float, float | None]]:
    return [(_f(r["velocity"]), _f(r["cot"]) if r["certified"] == "1" else None)
            for r in pts]


def _off_scale_box(ax: Any, lines: list[tuple[str, str]]) -> None:
    """The values of the points above the axis, one coloured line each, in a framed box
    at the top of the panel, where the U-shaped curves leave room (stacked, so they
    never overlap each other)."""
    from matplotlib.offsetbox import AnchoredOffsetbox, TextArea, VPacker

    children = [TextArea("off scale:", textprops={"fontsize": 7})]
    children += [TextArea(text, textprops={"fontsize": 7, "color": color})
                 for text, color in lines]
    box = AnchoredOffsetbox(loc="upper center", child=VPacker(children=children, pad=0,
                            sep=1), frameon=True, borderpad=0.4, pad=0.3)
    box.patch.set_alpha(0.9)
    ax.add_artist(box)


def _fig2(plt: Any, tab: dict, costs: list[str], configs: list[str]) -> Any:
    """Fig. 2: COT vs speed per cost; below each panel a strip with one row per
    configuration marking its speeds without a certified optimum (not COT values)."""
    from matplotlib.lines import Line2D

    fig, axes = plt.subplots(2, len(costs), figsize=(5 * len(costs), 4.8), squeeze=False,
                             sharex="col", height_ratios=[4, 1], layout="constrained")
    for j, cost in enumerate(costs):
        ax, strip = axes[0][j], axes[1][j]
        cots = [_f(r["cot"]) for conf in configs for r in tab.get((conf, cost), [])
                if r["certified"] == "1"]
        # the slowest hops cost many times the rest: the axis ends at CLIP times the
        # median COT, a point above it is drawn on the edge and its value listed
        top = CLIP * float(np.median(cots)) if cots else 1.0
        off_scale: list[tuple[str, str]] = []
        for row, conf in enumerate(configs):
            pts = tab.get((conf, cost), [])
            color, marker = STYLE[conf]
            ok = [(v, c) for v, c in _cot_points(pts) if c is not None]
            ax.plot([v for v, _ in ok], [min(c, top) for _, c in ok], marker=marker,
                    color=color, ms=4, clip_on=False)
            off_scale += [(f"{conf} v = {v:g}: {c:.3g}", color) for v, c in ok if c > top]
            points = _cot_points(pts)
            for i in local_optimum_suspects(points):
                ax.plot(points[i][0], min(points[i][1], top), "o", ms=11, mfc="none",
                        mec="k", mew=1.2, clip_on=False)
            bad = [_f(r["velocity"]) for r in pts if r["certified"] != "1"]
            strip.plot(bad, [row] * len(bad), "x", color=color, ms=5)
        if off_scale:
            _off_scale_box(ax, off_scale)
        ax.set_ylim(0.0, top)
        ax.set_title(COST_LABEL[cost])
        ax.grid(alpha=0.3)
        strip.set_ylim(len(configs) - 0.5, -0.5)
        strip.set_yticks(range(len(configs)))
        strip.set_yticklabels(configs if j == 0 else [], fontsize=7)
        strip.grid(alpha=0.3, axis="x")
        strip.set_xlabel(VELOCITY_LABEL)
    axes[0][0].set_ylabel("cost of transport [-]")
    axes[1][0].set_ylabel("not certified", fontsize=8)
    handles = [Line2D([], [], color=STYLE[c][0], marker=STYLE[c][1], ms=4, label=c)
               for c in configs]
    handles.append(Line2D([], [], ls="none", marker="o", ms=9, mfc="none", mec="k",
                          label=f"local-optimum suspect (COT > {SPIKE:g}x both neighbours)"))
    handles.append(Line2D([], [], ls="none", marker="x", color="0.3",
                          label="no certified optimum (strip)"))
    fig.legend(handles=handles, loc="outside upper center", ncol=len(handles), fontsize=8,
               title="hip/leg", title_fontsize=8)
    return fig


def _fig3(plt: Any, tab: dict, configs: list[str]) -> Any:
    """Fig. 3: the loss breakdown as COT per configuration and speed (positive motor
    work), each part's energy per stride divided by the stride's distance."""
    parts = ("damping_hip", "damping_leg", "negative_work_hip", "negative_work_leg",
             "collision")
    cost = "positive_motor_work"
    fig, axes = plt.subplots(1, len(configs), figsize=(4 * len(configs), 3.6), squeeze=False,
                             sharex=True, sharey=True, layout="constrained")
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
            if total > top:       # a bar past the axis: its total beside the edge
                ax.annotate(f"{total:.3g}", (x, top), xytext=(4, -10),
                            textcoords="offset points", fontsize=7)
        ax.set_ylim(0.0, top)
        ax.set_title(conf)
        ax.set_xlabel(VELOCITY_LABEL)
        ax.grid(alpha=0.3, axis="y")
    axes[0][0].set_ylabel("loss as COT [-]")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside upper center", ncol=len(parts), fontsize=8,
               title=f"losses per distance, {COST_LABEL[cost]}", title_fontsize=8)
    return fig


MORPHOLOGY = [("k_alpha", "k_alpha [m_o g l_o/rad]"), ("k_l", "k_l [m_o g/l_o]"),
              ("ubar_alpha", "ubar_alpha [sqrt(g l_o)]"), ("ubar_l", "ubar_l [sqrt(g l_o)]"),
              ("apex_height", "apex height [l_o]"), ("u_off_l", "u_off_l [l_o] (PEA leg)")]


def _morphology(plt: Any, tab: dict, costs: list[str], configs: list[str]) -> Any:
    """The optimal free parameters and apex height vs speed: one column per quantity
    (its name and unit on top), one row per cost (named on the left)."""
    from matplotlib.lines import Line2D

    fig, axes = plt.subplots(len(costs), len(MORPHOLOGY), sharex=True, squeeze=False,
                             figsize=(2.9 * len(MORPHOLOGY), 2.3 * len(costs) + 0.6),
                             layout="constrained")
    for i, cost in enumerate(costs):
        for j, (q, label) in enumerate(MORPHOLOGY):
            ax = axes[i][j]
            for conf in configs:
                pts = [r for r in tab.get((conf, cost), []) if r["certified"] == "1"]
                color, marker = STYLE[conf]
                ax.plot([_f(r["velocity"]) for r in pts], [_f(r[q]) for r in pts],
                        marker=marker, color=color, ms=3)
            if q.startswith("k_"):
                ax.set_yscale("log")
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
            if i == 0:
                ax.set_title(label, fontsize=9)
            if i == len(costs) - 1:
                ax.set_xlabel(VELOCITY_LABEL, fontsize=8)
        axes[i][0].set_ylabel(COST_LABEL[cost], fontsize=9)
    handles = [Line2D([], [], color=STYLE[c][0], marker=STYLE[c][1], ms=4, label=c)
               for c in configs]
    fig.legend(handles=handles, loc="outside upper center", ncol=len(handles), fontsize=8,
               title="hip/leg (certified optima)", title_fontsize=8)
    return fig


def study_figures(folder: Path) -> list[Path]:
    """``fig2_cot``, ``fig3_losses`` and ``morphology`` (PNG and PDF) of a study folder."""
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
    for name, fig in (("fig2_cot", _fig2(plt, tab, costs, configs)),
                      ("fig3_losses", _fig3(plt, tab, configs)),
                      ("morphology", _morphology(plt, tab, costs, configs))):
        paths += _save(fig, folder, name)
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
    """Trajectories and the gait animation of a run folder or of a committed study point
    (`monoped.stride_plots`)."""
    from monoped.stride_plots import stride_figures

    return stride_figures(folder)


__all__ = ["comparison", "run_figures", "study_figures"]

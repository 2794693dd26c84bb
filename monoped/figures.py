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

from monoped.commit import replace_file
from monoped.study import SPIKE
from monoped.studyfolder import StudyFolder
from monoped.studyindex import read_index

CONFIG_ORDER = ("PEA/PEA", "PEA/SEA", "SEA/PEA", "SEA/SEA")
COST_ORDER = ("positive_motor_work", "electrical_losses", "positive_electrical_work")
COST_LABEL = {"positive_motor_work": "positive motor work",
              "electrical_losses": "electrical losses",
              "positive_electrical_work": "positive electrical work"}
# Okabe and Ito's colour-blind-safe palette (no green against red), one marker each
STYLE = {"PEA/PEA": ("#0072B2", "o"), "PEA/SEA": ("#E69F00", "s"),
         "SEA/PEA": ("#CC79A7", "^"), "SEA/SEA": ("#000000", "D")}
MARKER_SIZE = 6
PAPER = {  # what the paper quotes (its section III)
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


def save_figure(fig: Any, folder: Path, name: str) -> list[Path]:
    """``name``.png and .pdf, each replacing an older one in one step (never torn)."""
    paths = []
    for ext in ("png", "pdf"):
        p = folder / f"{name}.{ext}"
        replace_file(p, lambda fh, ext=ext: fig.savefig(fh, format=ext, dpi=150,
                                                        bbox_inches="tight"))
        paths.append(p)
    return paths


CLIP = 2.5   # Fig. 2's axis: this many times the median certified COT of the panel
VELOCITY_LABEL = "forward speed v [(g l_o)^0.5]"
PANEL_LETTERS = "abcdefgh"
PAPER_DX = 0.05     # the paper's values drawn this far right of their speed, beside ours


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
    """The values of the points above the axis (drawn as arrows at its top), one
    coloured line each, in a key where the curves leave most room (a legend placed by
    matplotlib's "best": the fewest data points under it)."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], ls="none", marker=r"$\uparrow$", color=color, ms=7,
                      label=text) for text, color in lines]
    ax.legend(handles=handles, loc="best", fontsize=7, title="above the axis (arrows)",
              title_fontsize=7, labelcolor="linecolor", framealpha=0.9, handlelength=0.8,
              borderpad=0.3, labelspacing=0.2)


def _up_arrow(ax: Any, x: float, top: float, color: str) -> None:
    """An arrow at the top edge of ``ax`` pointing out of it: a value above the axis."""
    ax.annotate("", xy=(x, top), xytext=(x, 0.9 * top),
                arrowprops={"arrowstyle": "-|>", "color": color, "lw": 1.6,
                            "shrinkA": 0, "shrinkB": 0}, annotation_clip=False)


def _speed_axis(ax: Any) -> None:
    ax.set_xticks([0.0, 0.5, 1.0, 1.5])
    ax.tick_params(labelsize=8)


def _fig2(plt: Any, tab: dict, costs: list[str], configs: list[str],
          label: str | None = None) -> Any:
    """Fig. 2: COT vs speed per cost, one lettered panel each. The axis ends at CLIP
    times the panel's median COT: a curve leaves it through the top edge, its points
    above are arrows there with their values listed (never markers on the edge). The
    paper's quoted values are stars beside ours; below each panel a strip with one row
    per configuration marks its speeds without a certified optimum (not COT values)."""
    from matplotlib.lines import Line2D

    fig, axes = plt.subplots(2, len(costs), figsize=(5 * len(costs), 5.2), squeeze=False,
                             sharex="col", height_ratios=[4, 1], layout="constrained")
    paper_drawn = False
    for j, cost in enumerate(costs):
        ax, strip = axes[0][j], axes[1][j]
        cots = [_f(r["cot"]) for conf in configs for r in tab.get((conf, cost), [])
                if r["certified"] == "1"]
        top = CLIP * float(np.median(cots)) if cots else 1.0
        quoted = PAPER.get((cost, 1.025), {}) if cost == COST_ORDER[0] else {}
        quoted = {c: x for c, x in quoted.items() if c in configs}
        if quoted:                     # the paper's values in view beside ours
            top = max(top, 1.1 * max(quoted.values()))
        off_scale: list[tuple[str, str]] = []
        for row, conf in enumerate(configs):
            pts = tab.get((conf, cost), [])
            color, marker = STYLE[conf]
            points = _cot_points(pts)
            ok = [(v, c) for v, c in points if c is not None]
            # the true values: the axes clip what lies above them
            ax.plot([v for v, _ in ok], [c for _, c in ok], marker=marker, color=color,
                    ms=MARKER_SIZE, lw=1.5)
            dx = 0.012 * (row - (len(configs) - 1) / 2)     # arrows side by side
            for v, c in ok:
                if c > top:
                    _up_arrow(ax, v + dx, top, color)
                    off_scale.append((f"{conf} v = {v:g}: {c:.3g}", color))
            for i in local_optimum_suspects(points):
                if points[i][1] <= top:
                    ax.plot(points[i][0], points[i][1], "o", ms=14, mfc="none", mec="k",
                            mew=1.2)
            paper = quoted.get(conf)
            if paper is not None:
                ax.plot(1.025 + PAPER_DX, paper, marker="*", ms=12, mfc="none", mec=color,
                        mew=1.3, ls="none")
                paper_drawn = True
            bad = [_f(r["velocity"]) for r in pts if r["certified"] != "1"]
            strip.plot(bad, [row] * len(bad), "x", color=color, ms=MARKER_SIZE, mew=1.5)
        if off_scale:
            _off_scale_box(ax, off_scale)
        ax.set_ylim(0.0, top)
        ax.set_title(f"({PANEL_LETTERS[j]}) {COST_LABEL[cost]}")
        ax.grid(alpha=0.3)
        strip.set_ylim(len(configs) - 0.5, -0.5)
        strip.set_yticks(range(len(configs)))
        strip.set_yticklabels(configs if j == 0 else [], fontsize=7)
        strip.grid(alpha=0.3, axis="x")
        strip.set_xlabel(VELOCITY_LABEL)
        _speed_axis(strip)
    axes[0][0].set_ylabel("cost of transport [-]")
    axes[1][0].set_ylabel("not certified", fontsize=8)
    handles = [Line2D([], [], color=STYLE[c][0], marker=STYLE[c][1], ms=MARKER_SIZE,
                      label=c) for c in configs]
    handles.append(Line2D([], [], ls="none", marker="o", ms=11, mfc="none", mec="k",
                          label=f"local-optimum suspect (COT > {SPIKE:g}x both neighbours)"))
    if paper_drawn:
        handles.append(Line2D([], [], ls="none", marker="*", ms=11, mfc="none", mec="0.3",
                              label="the paper's value (at v = 1.025, drawn beside it)"))
    handles.append(Line2D([], [], ls="none", marker="x", color="0.3", mew=1.5,
                          label="no certified optimum (strip)"))
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 4),
               fontsize=8, title="hip/leg", title_fontsize=8)
    if label:
        fig.suptitle(label, fontsize=10)
    return fig


LOSS_PARTS = ("damping_hip", "damping_leg", "negative_work_hip", "negative_work_leg",
              "collision")
LOSS_COLORS = ("#0072B2", "#56B4E9", "#D55E00", "#E69F00", "#CC79A7")


def _fig3(plt: Any, tab: dict, configs: list[str], label: str | None = None) -> Any:
    """Fig. 3: the loss breakdown as COT per configuration and speed (positive motor
    work), each part's energy per stride divided by the stride's distance; a speed
    without a certified optimum is an x on the axis (not an empty place that reads as
    zero loss), a bar past the axis has its total written on it."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    cost = "positive_motor_work"
    fig, axes = plt.subplots(1, len(configs), figsize=(4 * len(configs), 3.9), squeeze=False,
                             sharex=True, sharey=True, layout="constrained")
    totals = [sum(_f(r[part]) for part in LOSS_PARTS) / (_f(r["velocity"]) *
                                                          _f(r["stride_time"]))
              for conf in configs for r in tab.get((conf, cost), []) if r["certified"] == "1"]
    top = CLIP * float(np.median(totals)) if totals else 1.0
    for k, (ax, conf) in enumerate(zip(axes[0], configs, strict=True)):
        rows = tab.get((conf, cost), [])
        pts = [r for r in rows if r["certified"] == "1"]
        v = np.array([_f(r["velocity"]) for r in pts])
        bottom = np.zeros(len(pts))
        for part, color in zip(LOSS_PARTS, LOSS_COLORS, strict=True):
            val = np.array([_f(r[part]) / (_f(r["velocity"]) * _f(r["stride_time"]))
                            for r in pts])
            ax.bar(v, val, width=0.07, bottom=bottom, color=color)
            bottom += val
        for x, total in zip(v, bottom, strict=True):
            if total > top:       # a bar past the axis: its total on the bar
                ax.text(x, 0.97 * top, f"{total:.3g}", rotation=90, ha="center", va="top",
                        fontsize=7, color="k",
                        bbox={"boxstyle": "round,pad=0.15", "fc": "w", "ec": "none"})
        bad = [_f(r["velocity"]) for r in rows if r["certified"] != "1"]
        if bad:          # (an empty unclipped line would stretch the layout to the origin)
            ax.plot(bad, [0.0] * len(bad), "x", color="0.25", ms=7, mew=1.5, clip_on=False)
        ax.set_ylim(0.0, top)
        ax.set_title(f"({PANEL_LETTERS[k]}) {conf}")
        ax.set_xlabel(VELOCITY_LABEL)
        _speed_axis(ax)
        ax.grid(alpha=0.3, axis="y")
    axes[0][0].set_ylabel("loss as COT [-]")
    handles = [Patch(color=c, label=p.replace("_", " ")) for p, c in
               zip(LOSS_PARTS, LOSS_COLORS, strict=True)]
    handles.append(Line2D([], [], ls="none", marker="x", color="0.25", mew=1.5,
                          label="no certified optimum"))
    fig.legend(handles=handles, loc="outside upper center", ncol=len(handles), fontsize=8,
               title=f"losses per distance, {COST_LABEL[cost]}"
               + (f"; {label}" if label else ""), title_fontsize=8)
    return fig


# the morphology's columns: index.csv column, title (unit), log axis
MORPHOLOGY = [("k_alpha", "k_alpha [m_o g l_o / rad]", True),
              ("k_l", "k_l [m_o g / l_o]", True),
              ("ubar_alpha", "ubar_alpha [rad (g/l_o)^0.5]", False),
              ("ubar_l", "ubar_l [(g l_o)^0.5]", False),
              ("u_off_alpha", "u_off_alpha [rad] (PEA hip)", False),
              ("u_off_l", "u_off_l [l_o] (PEA leg)", False),
              ("apex_height", "apex height [l_o]", False)]


def parameter_bounds(folder: Path | None = None) -> dict[str, tuple[float, float]]:
    """The free parameters' bounds of a study (docs/model.md section 4, with the
    ``model.free_parameters`` of its config.resolved.json where it sets them)."""
    from monoped.parameters import FREE_PARAMETERS
    from monoped.readers import read_resolved

    bounds = {fp.name: (fp.lower, fp.upper) for fp in FREE_PARAMETERS}
    resolved = None if folder is None else StudyFolder(Path(folder)).resolved_config
    free = read_resolved(resolved)["model"].get("free_parameters", {}) \
        if resolved is not None and resolved.exists() else {}
    for name, fp in free.items():
        lo, hi = bounds.get(name, (-math.inf, math.inf))
        bounds[name] = (fp.get("lower", lo) if fp.get("lower") is not None else lo,
                        fp.get("upper", hi) if fp.get("upper") is not None else hi)
    return bounds


def _near(bound: float, values: list[float], log: bool) -> bool:
    """Is a bound within the data's reach (where an optimum at it would be seen)?"""
    if not values or not math.isfinite(bound):
        return False
    lo, hi = min(values), max(values)
    if log:
        return bound > 0 and lo / 3.0 <= bound <= hi * 3.0
    pad = 0.15 * max(hi - lo, 1e-9)
    return lo - pad <= bound <= hi + pad


def _log_axis(ax: Any, values: list[float]) -> None:
    """A log axis labelled in plain numbers where the values span a decade or more (at
    1, 2 and 5 of each decade over less than two, else at every decade); a linear one
    where they do not (a log axis over less would show one label or none)."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, LogLocator, NullFormatter

    pos = [v for v in values if v > 0]
    ratio = max(pos) / min(pos) if pos else math.inf
    if ratio < 10.0:
        return
    ax.set_yscale("log")
    if ratio < 100.0:
        lo, hi = min(pos) / 1.2, max(pos) * 1.2
        ticks = [m * 10.0 ** k for k in range(math.floor(math.log10(lo)),
                                              math.ceil(math.log10(hi)) + 1)
                 for m in (1.0, 2.0, 5.0) if lo <= m * 10.0 ** k <= hi]
        ax.yaxis.set_major_locator(FixedLocator(ticks))
    else:
        ax.yaxis.set_major_locator(LogLocator(base=10.0, numticks=6))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda y, _: f"{y:g}"))
    ax.yaxis.set_minor_formatter(NullFormatter())


def _morphology(plt: Any, tab: dict, costs: list[str], configs: list[str],
                bounds: dict[str, tuple[float, float]] | None = None,
                label: str | None = None) -> Any:
    """The optimal free parameters and apex height vs speed: one column per quantity
    that some certified optimum has (its name and unit on top, its bounds below them;
    a bound within the data's reach dashed, so an optimum at it is seen on it), one row
    per cost (named on the left)."""
    from matplotlib.lines import Line2D

    bounds = bounds or parameter_bounds()

    def values(q: str, cost: str, conf: str) -> list[tuple[float, float]]:
        return [(_f(r["velocity"]), _f(r[q])) for r in tab.get((conf, cost), [])
                if r["certified"] == "1" and math.isfinite(_f(r.get(q)))]

    columns = [c for c in MORPHOLOGY
               if any(values(c[0], k, conf) for k in costs for conf in configs)]
    fig, axes = plt.subplots(len(costs), len(columns), sharex=True, squeeze=False,
                             figsize=(2.7 * len(columns), 2.3 * len(costs) + 1.0),
                             layout="constrained")
    for i, cost in enumerate(costs):
        for j, (q, title, log) in enumerate(columns):
            ax = axes[i][j]
            seen = []
            for conf in configs:
                pts = values(q, cost, conf)
                color, marker = STYLE[conf]
                ax.plot([v for v, _ in pts], [y for _, y in pts], marker=marker,
                        color=color, ms=4)
                seen += [y for _, y in pts]
            if not seen:
                ax.text(0.5, 0.5, "no certified optimum\nhas it", ha="center", va="center",
                        transform=ax.transAxes, fontsize=8, color="0.4")
            if log:
                _log_axis(ax, seen + [b for b in bounds.get(q, ()) if _near(b, seen, log)])
            for b in bounds.get(q, ()):
                if _near(b, seen, log):
                    ax.axhline(b, ls="--", color="0.35", lw=1.0)
            ax.tick_params(labelsize=7)
            _speed_axis(ax)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
            if i == 0:
                lo_hi = bounds.get(q)
                sub = f"\nbounds [{lo_hi[0]:.3g}, {lo_hi[1]:.3g}]" if lo_hi else ""
                ax.set_title(title + sub, fontsize=8)
            if i == len(costs) - 1:
                ax.set_xlabel(VELOCITY_LABEL, fontsize=8)
        axes[i][0].set_ylabel(COST_LABEL[cost], fontsize=9)
    handles = [Line2D([], [], color=STYLE[c][0], marker=STYLE[c][1], ms=4, label=c)
               for c in configs]
    handles.append(Line2D([], [], ls="--", color="0.35", label="a bound of the parameter"))
    fig.legend(handles=handles, loc="outside upper center", ncol=len(handles), fontsize=8,
               title="hip/leg (certified optima)" + (f"; {label}" if label else ""),
               title_fontsize=8)
    return fig


def study_figures(folder: Path, rows: list[dict[str, str]] | None = None,
                  label: str | None = None) -> list[Path]:
    """``fig2_cot``, ``fig3_losses`` and ``morphology`` (PNG and PDF) of a study folder,
    from its index's ``rows`` (default: read, checked, from its index.csv); ``label`` says
    whose results they are (default: ours, the folder's name; `monoped.claims.study_label`
    adds a variant's model settings)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_index(folder) if rows is None else rows
    tab = _table(rows)
    costs = [c for c in COST_ORDER if any(k[1] == c for k in tab)]
    configs = [c for c in CONFIG_ORDER if any(k[0] == c for k in tab)]
    label = f"ours: {Path(folder).name}" if label is None else label
    paths: list[Path] = []
    figs = [("fig2_cot", lambda: _fig2(plt, tab, costs, configs, label))]
    if any(k[1] == "positive_motor_work" for k in tab):
        figs.append(("fig3_losses", lambda: _fig3(plt, tab, configs, label)))
    figs.append(("morphology", lambda: _morphology(plt, tab, costs, configs,
                                                   parameter_bounds(folder), label)))
    for name, draw in figs:
        fig = draw()
        paths += save_figure(fig, folder, name)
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


__all__ = ["comparison", "save_figure", "study_figures"]

"""The study figures (monoped/figures.py) drawn from a small fake study's index.csv:
every figure is written as PNG and PDF, no two texts overlap at the default size,
failed points sit in their own strip (never on the COT axis), and a local-optimum
suspect (a COT over SPIKE times both certified neighbours') is found and ringed."""

import itertools

import matplotlib
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from figure_checks import overlapping_texts  # noqa: E402

from monoped import figures  # noqa: E402
from monoped.study import SPIKE  # noqa: E402
from monoped.studyindex import append_index, read_index  # noqa: E402

SPEEDS = (0.025, 0.325, 0.625, 0.925, 1.225)
FAILED = ("PEA/PEA", "positive_motor_work", 1.225)
SPIKED = ("SEA/SEA", "electrical_losses", 0.625)


def fake_row(configuration, cost, v):
    """An index.csv row of a point with a plausible U-shaped COT (one spike, one failure)."""
    cot = 0.2 + 0.3 * (v - 0.7) ** 2 + (0.05 if configuration.startswith("SEA") else 0.0)
    if (configuration, cost, v) == SPIKED:
        cot *= 2.0 * SPIKE
    if v == 0.025:
        cot = 1.5          # the slowest hop, far above the rest: drawn off scale
    certified = (configuration, cost, v) != FAILED
    row = {"configuration": configuration, "cost": cost, "velocity": v,
           "status": "Solve_Succeeded" if certified else "Infeasible_Problem_Detected",
           "certified": int(certified), "stride_time": 1.0, "apex_height": 1.2,
           "k_alpha": 1.0, "k_l": 50.0 + 100 * v, "ubar_alpha": 3.0, "ubar_l": 1.0,
           "u_off_l": 0.05}
    parts = ("damping_hip", "damping_leg", "negative_work_hip", "negative_work_leg",
             "collision")
    row.update({part: cot * v / len(parts) for part in parts})
    if certified:
        row["cot"] = cot
    return row


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    for conf, cost, v in itertools.product(("PEA/PEA", "SEA/SEA"), figures.COST_ORDER,
                                           SPEEDS):
        append_index(out, fake_row(conf, cost, v))
    return out


def test_every_study_figure_is_written_as_png_and_pdf(study):
    """`monoped-opt plot` of a study folder writes fig2_cot, fig3_losses and morphology,
    each as a non-empty PNG and PDF."""
    paths = figures.study_figures(study)
    for name in ("fig2_cot", "fig3_losses", "morphology"):
        for ext in ("png", "pdf"):
            path = study / f"{name}.{ext}"
            assert path in paths and path.stat().st_size > 1000, path


@pytest.mark.parametrize("draw", ["fig2", "fig3", "morphology"])
def test_no_two_texts_overlap(study, draw):
    """No title, axis label, tick label, legend or value label overlaps another one."""
    tab = figures._table(read_index(study))
    configs, costs = ["PEA/PEA", "SEA/SEA"], list(figures.COST_ORDER)
    fig = {"fig2": lambda: figures._fig2(plt, tab, costs, configs),
           "fig3": lambda: figures._fig3(plt, tab, configs),
           "morphology": lambda: figures._morphology(plt, tab, costs, configs)}[draw]()
    try:
        assert overlapping_texts(fig) == []
    finally:
        plt.close(fig)


def test_failed_points_are_drawn_apart_from_the_cot_axis(study):
    """Fig. 2's COT axes hold only certified COTs (all >= 0); the failed speed is an x in
    the strip below its panel, on its configuration's row."""
    tab = figures._table(read_index(study))
    fig = figures._fig2(plt, tab, list(figures.COST_ORDER), ["PEA/PEA", "SEA/SEA"])
    try:
        cot_axes, strips = fig.axes[:3], fig.axes[3:6]
        for ax in cot_axes:
            for line in ax.get_lines():
                assert min(line.get_ydata(), default=0.0) >= 0.0
        marks = [(float(x), float(y)) for line in strips[0].get_lines()
                 for x, y in zip(line.get_xdata(), line.get_ydata(), strict=True)]
        assert marks == [(FAILED[2], 0.0)]
        assert all(not line.get_xdata().size for ax in strips[1:] for line in ax.get_lines())
    finally:
        plt.close(fig)


def test_local_optimum_suspects_need_both_certified_neighbours_above():
    """A COT over SPIKE times both neighbours' is a suspect; one neighbour failing, or a
    COT at SPIKE times a neighbour's, is not; the ends of a sweep never are."""
    base = [(0.1, 1.0), (0.2, 1.0), (0.3, 1.0)]
    assert figures.local_optimum_suspects(base) == []
    assert figures.local_optimum_suspects([(0.1, 1.0), (0.2, 1.3), (0.3, 1.0)]) == [1]
    assert figures.local_optimum_suspects([(0.1, 1.0), (0.2, SPIKE), (0.3, 1.0)]) == []
    assert figures.local_optimum_suspects([(0.1, None), (0.2, 9.0), (0.3, 1.0)]) == []
    assert figures.local_optimum_suspects([(0.1, 9.0), (0.2, 1.0), (0.3, 9.0)]) == []


def test_the_spike_of_the_fake_study_is_ringed(study):
    """Fig. 2 rings the fake study's spike: a black open circle at its speed and COT."""
    tab = figures._table(read_index(study))
    fig = figures._fig2(plt, tab, list(figures.COST_ORDER), ["PEA/PEA", "SEA/SEA"])
    try:
        ax = fig.axes[list(figures.COST_ORDER).index(SPIKED[1])]
        rings = [line for line in ax.get_lines() if line.get_mfc() == "none"]
        assert [float(r.get_xdata()[0]) for r in rings] == [SPIKED[2]]
    finally:
        plt.close(fig)


def test_the_overlap_check_sees_overlapping_texts():
    """The overlap check is not vacuous: two labels drawn at the same place are reported,
    a tick label outside the view is not."""
    fig, ax = plt.subplots()
    ax.set_xticks([0.5, 7.0], ["inside", "outside"])
    ax.set_xlim(0.0, 1.0)
    ax.text(7.0, 0.0, "outside", transform=ax.get_xaxis_transform())   # where it would be
    ax.text(0.2, 0.5, "first")
    ax.text(0.2, 0.5, "second")
    try:
        pairs = overlapping_texts(fig)
        assert [(a, b) for a, b, *_ in pairs] == [("first", "second")], pairs
    finally:
        plt.close(fig)


def _fig2(study, label=None):
    tab = figures._table(read_index(study))
    return figures._fig2(plt, tab, list(figures.COST_ORDER), ["PEA/PEA", "SEA/SEA"], label)


def test_points_above_the_axis_are_arrows_not_markers_on_its_edge(study):
    """Fig. 2 clips at CLIP times the median: the slowest hops (COT 1.5) are arrows at
    the top edge, one per point above it, and no line holds a value clamped to the edge
    (the fake plateau a clipped marker row made)."""
    fig = _fig2(study)
    try:
        for ax in fig.axes[:3]:
            top = ax.get_ylim()[1]
            ys = [y for line in ax.get_lines() for y in line.get_ydata()]
            assert top not in ys
            arrows = [a for a in ax.texts if getattr(a, "arrow_patch", None) is not None]
            above = [y for line in ax.get_lines() if line.get_marker() in ("o", "D")
                     and line.get_mfc() != "none" for y in line.get_ydata() if y > top]
            assert len(arrows) == len(above) > 0
            assert all(a.xy[1] == top for a in arrows)
    finally:
        plt.close(fig)


def test_fig2_letters_its_panels_names_its_study_and_draws_the_papers_values(study):
    """Panels (a), (b), (c); the study's label as the title; the paper's quoted COTs at
    v = 1.025 as stars beside ours, for the configurations shown."""
    fig = _fig2(study, "ours: paper-zeta0 (parameters.zeta_alpha: 0.0)")
    try:
        titles = [ax.get_title() for ax in fig.axes[:3]]
        assert [t[:4] for t in titles] == ["(a) ", "(b) ", "(c) "]
        assert "paper-zeta0" in fig.get_suptitle()
        stars = sorted(float(line.get_ydata()[0]) for line in fig.axes[0].get_lines()
                       if line.get_marker() == "*")
        quoted = figures.PAPER[("positive_motor_work", 1.025)]
        assert stars == sorted(quoted[c] for c in ("PEA/PEA", "SEA/SEA"))
        assert all(float(line.get_xdata()[0]) == 1.025 + figures.PAPER_DX
                   for line in fig.axes[0].get_lines() if line.get_marker() == "*")
    finally:
        plt.close(fig)


def _simulated(color, matrix):
    """An sRGB colour as a dichromat sees it (Machado, Oliveira and Fernandes 2009)."""
    import numpy as np
    from matplotlib.colors import to_rgb

    c = np.array(to_rgb(color))
    linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    out = np.clip(np.asarray(matrix) @ linear, 0.0, 1.0)
    return np.where(out <= 0.0031308, 12.92 * out, 1.055 * out ** (1 / 2.4) - 0.055)


DEUTAN = [[0.367322, 0.860646, -0.227968], [0.280085, 0.672501, 0.047413],
          [-0.011820, 0.042940, 0.968881]]
PROTAN = [[0.152286, 1.052583, -0.204868], [0.114503, 0.786281, 0.099216],
          [-0.003882, -0.048116, 1.051998]]


def closest_pair(colors, matrix):
    import numpy as np

    sims = [_simulated(c, matrix) for c in colors]
    return min(float(np.linalg.norm(a - b)) for a, b in itertools.combinations(sims, 2))


def test_the_configurations_colours_stay_apart_for_red_green_colour_blindness():
    """The four configurations' colours differ by more than 0.15 (sRGB distance) as
    deuteranopes and protanopes see them; matplotlib's default blue, orange, green and
    red (green against red) do not, so the check can fail."""
    ours = [figures.STYLE[c][0] for c in figures.CONFIG_ORDER]
    default = ["tab:blue", "tab:orange", "tab:green", "tab:red"]
    for matrix in (DEUTAN, PROTAN):
        assert closest_pair(ours, matrix) > 0.15
        assert closest_pair(default, matrix) < 0.15
    assert len({figures.STYLE[c][1] for c in figures.CONFIG_ORDER}) == 4   # and markers


def test_fig3_marks_uncertified_speeds_and_names_its_study(study):
    """Fig. 3: the failed speed is an x on PEA/PEA's axis (not a blank that reads as no
    loss), no x where every speed is certified; the study's label in the key."""
    tab = figures._table(read_index(study))
    fig = figures._fig3(plt, tab, ["PEA/PEA", "SEA/SEA"], "ours: paper-zeta0")
    try:
        marks = [[(float(x), float(y)) for line in ax.get_lines() if line.get_marker() == "x"
                  for x, y in zip(line.get_xdata(), line.get_ydata(), strict=True)]
                 for ax in fig.axes]
        assert marks == [[(FAILED[2], 0.0)], []]
        assert "paper-zeta0" in fig.legends[0].get_title().get_text()
    finally:
        plt.close(fig)


def test_morphology_draws_reached_bounds_and_only_columns_with_data(tmp_path):
    """A k_alpha at its lower bound (1e-4) has the bound dashed through it; u_off_alpha
    is a column where a PEA hip has it, no column is left without data (no u_off_l
    without a PEA leg); ubar_alpha is an angular speed."""
    for v in SPEEDS[1:]:
        row = fake_row("PEA/SEA", "positive_motor_work", v)
        row.update(k_alpha=1e-4, u_off_alpha=0.1, u_off_l="")
        append_index(tmp_path, row)
    tab = figures._table(read_index(tmp_path))
    fig = figures._morphology(plt, tab, ["positive_motor_work"], ["PEA/SEA"])
    try:
        titles = [ax.get_title().split("\n")[0] for ax in fig.axes]
        assert titles == ["k_alpha [m_o g l_o / rad]", "k_l [m_o g / l_o]",
                          "ubar_alpha [rad (g/l_o)^0.5]", "ubar_l [(g l_o)^0.5]",
                          "u_off_alpha [rad] (PEA hip)", "apex height [l_o]"]
        dashed = [float(line.get_ydata()[0]) for line in fig.axes[0].get_lines()
                  if line.get_linestyle() == "--"]
        assert dashed == [1e-4]
        assert overlapping_texts(fig) == []
    finally:
        plt.close(fig)

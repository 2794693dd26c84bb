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
from monoped.study import SPIKE, append_index, read_index  # noqa: E402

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

"""`monoped-opt plot` of a committed study point (monoped/stride_plots.py): from its
motion.json alone it writes trajectories (PNG, PDF) and gait.gif, re-simulated with its
study's model; the GIF's frames are evenly spaced in time and shown for equal times; the
trajectory figure shades and names every phase, draws the limits, keeps torque and force
on axes of their own, and no two of its texts overlap."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from figure_checks import overlapping_texts  # noqa: E402

from monoped.stride_plots import (  # noqa: E402
    FPS,
    frame_times,
    load_stride,
    trajectory_figure,
)

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = Path(sys.executable).with_name("monoped-opt")
COMMAND = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "monoped.cli"]
VARIANT = ROOT / "results" / "paper-zeta_alpha0"        # a variant: zeta_alpha = 0


def committed_point(tmp_path: Path, study: Path, configuration: str, cost: str,
                    v: float) -> Path:
    """A copy of a committed point as a clean clone has it: its motion.json in its
    folder, the study's config.resolved.json two folders up."""
    hip, leg = configuration.split("/")
    rel = Path(f"{hip.lower()}_{leg.lower()}_{cost}") / f"v{v:.3f}"
    folder = tmp_path / study.name / rel
    folder.mkdir(parents=True)
    shutil.copy(study / rel / "motion.json", folder / "motion.json")
    shutil.copy(study / "config.resolved.json", tmp_path / study.name / "config.resolved.json")
    return folder


@pytest.fixture(scope="module")
def point(tmp_path_factory):
    return committed_point(tmp_path_factory.mktemp("clone"), VARIANT, "SEA/SEA",
                           "positive_motor_work", 1.025)


def test_plot_draws_a_committed_point(point):
    """`plot` of a folder holding only a motion.json: exit 0, trajectories.png, .pdf and
    gait.gif written; every GIF frame shown for 1 / FPS s, one per `frame_times`."""
    from PIL import Image

    result = subprocess.run([*COMMAND, "plot", str(point)], capture_output=True, text=True,
                            cwd=ROOT, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    for name in ("trajectories.png", "trajectories.pdf", "gait.gif"):
        assert (point / name).stat().st_size > 1000, name
        assert f"written: {point / name}" in result.stdout
    with Image.open(point / "gait.gif") as gif:
        durations = []
        for i in range(gif.n_frames):
            gif.seek(i)
            durations.append(gif.info["duration"])
    assert len(durations) == len(frame_times(load_stride(point)))
    assert set(durations) == {round(1000 / FPS)}


def test_a_committed_point_is_resimulated_with_its_studys_model(point):
    """The variant's motion is re-simulated with the variant's model (zeta_alpha = 0 from
    its config.resolved.json), and its stride is the committed one: it ends where it
    started, moved on by v T."""
    stride = load_stride(point)
    resolved = json.loads((VARIANT / "config.resolved.json").read_text())
    assert stride.model.fixed.zeta_alpha == resolved["model"]["parameters"]["zeta_alpha"]
    motion = json.loads((point / "motion.json").read_text())
    T = sum(motion["phase_durations"].values())
    assert stride.t[-1] == pytest.approx(T, rel=1e-12)
    shift = np.zeros(stride.model.nx)
    shift[0] = motion["velocity"] * T
    assert np.abs(stride.x[-1] - stride.x[0] - shift).max() < 1e-7


def test_frames_are_evenly_spaced_in_time(point):
    """The GIF's frame times: equal steps from the stride's start to its end."""
    stride = load_stride(point)
    times = frame_times(stride)
    steps = np.diff(times)
    assert times[0] == stride.t[0] and times[-1] == stride.t[-1]
    assert np.allclose(steps, steps[0], rtol=1e-12, atol=0.0) and len(times) > 10


def test_the_trajectory_figure_shades_phases_draws_limits_and_keeps_texts_apart(point):
    """Every panel shades the three phases (the first names them); the leg-length panel
    draws l_min and l_max, the torque and force panels their limits; F_alpha and F_l
    are on different axes; no two texts overlap."""
    stride = load_stride(point)
    fig = trajectory_figure(plt, stride)
    try:
        for ax in fig.axes:
            assert len(ax.patches) == 3, ax.get_ylabel()
        names = [t.get_text() for t in fig.axes[0].texts]
        assert names == ["descent", "stance", "ascent"]
        lines = {line.get_label(): (ax, line) for ax in fig.axes for line in ax.get_lines()}
        assert lines["F_alpha (hip torque)"][0] is not lines["F_l (leg force)"][0]
        f = stride.model.fixed
        leg_ax = lines["l (leg length)"][0]
        levels = {round(float(line.get_ydata()[0]), 9) for line in leg_ax.get_lines()
                  if line.get_linestyle() == "--"}
        assert levels == {f.l_min, f.l_max}
        for key in ("F_alpha (hip torque)", "F_l (leg force)"):
            ax = lines[key][0]
            bounds = sorted(float(line.get_ydata()[0]) for line in ax.get_lines()
                            if line.get_linestyle() == "--")
            assert len(bounds) == 2 and bounds[0] == -bounds[1] > -np.inf
        assert overlapping_texts(fig) == []
    finally:
        plt.close(fig)

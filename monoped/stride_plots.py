"""One stride drawn: ``trajectories.{png,pdf}`` and ``gait.gif`` of a run folder or of a
committed study point (`monoped-opt plot FOLDER`).

:func:`load_stride` reads what a folder has: a run's ``result.json`` with its
``trajectory.npz`` (the certificate's re-simulation), or a study point's committed
``motion.json`` alone, re-simulated here (`monoped.motion.resimulate`) with the model of
its study (the ``config.resolved.json`` two folders up, a variant's parameters
included; without one, the default model of the motion's hip/leg layout).

* :func:`trajectory_figure`: joint angles, leg length (and SEA motor positions), the
  hip motor's torque and the leg motor's force on axes of their own, both motors' speeds
  over their limits, and the motor powers, over the stride; every phase shaded and
  named; the limits (l_min, l_max, |u| <= u_max, |F| <= c_lim P_max / ubar,
  |w| <= ubar (1 - c_lim): docs/model.md sections 2 and 4) dashed.
* :func:`gait_gif`: the monoped at frames evenly spaced in time (its body, the leg with
  its spring, the foot of radius r_foot, the hip spring, the motors), the phase and time
  written on each frame.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from monoped import kernels as kn
from monoped.commit import replace_file
from monoped.model import Monoped
from monoped.stride import PHASE_NAMES
from monoped.studyfolder import MOTION_FILE, RESULT_FILE, TRAJECTORY_FILE, StudyFolder

PHASE_COLOR = {"descent": "#dbe9f6", "stance": "#f6e3cf", "ascent": "#e3f1df"}
FRAME_DT = 0.04        # gait.gif: one frame every this much time [sqrt(l_o/g)] ...
FPS = 25               # ... shown at this rate: 1 s of playback per time unit


@dataclass
class Stride:
    """A stride to draw: dense times, states and controls with their phase index."""

    model: Monoped
    p: np.ndarray                  # free parameters (FREE_PARAMETER_NAMES order)
    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    phase: np.ndarray
    title: str

    @property
    def phase_spans(self) -> list[tuple[str, float, float]]:
        """(name, start, end) of each phase."""
        return [(PHASE_NAMES[k], float(self.t[self.phase == k].min()),
                 float(self.t[self.phase == k].max())) for k in np.unique(self.phase)]

    def coordinate(self, name: str) -> np.ndarray:
        return self.x[:, self.model.coordinates.index(name)]

    def rate(self, name: str) -> np.ndarray:
        return self.x[:, self.model.nq + self.model.coordinates.index(name)]

    def motor_speed(self, joint: str) -> np.ndarray:
        """w: the motor coordinate's rate (SEA), else the joint's (PEA)."""
        motor = f"u_{joint}"
        return self.rate(motor if motor in self.model.coordinates else joint)

    def limits(self, joint: str) -> tuple[float, float]:
        """(|F| limit, |w| limit) of a joint's motor at the stride's ubar (r = 1)."""
        f = self.model.fixed
        c_lim, p_max = getattr(f, f"c_lim_{joint}"), getattr(f, f"P_max_{joint}")
        ubar = self.p[self.model.parameter_names.index(f"ubar_{joint}")]
        return c_lim * p_max / ubar, ubar * (1.0 - c_lim)


def _title(doc: dict[str, Any]) -> str:
    conf = doc.get("configuration") or {}
    cot = doc.get("cot")
    cot_text = f", COT {cot:.4g}" if isinstance(cot, int | float) else ""
    return (f"{conf.get('hip')}/{conf.get('leg')}, {doc.get('cost')}, "
            f"v = {doc.get('velocity')}{cot_text}")


def _study_model(folder: Path, hip: str, leg: str) -> Monoped:
    """The model of the study a point folder belongs to (its config.resolved.json two
    folders up), with the point's hip/leg; the default model without one."""
    from monoped.config import config_from_dict
    from monoped.continuation import point_config
    from monoped.readers import read_resolved
    from monoped.solve import build_model

    resolved = StudyFolder.of_point(folder).resolved_config
    # its model only: what the re-simulation needs (other sections' keys change); a
    # damaged one is refused (the motion re-simulated with another model would be drawn)
    config = config_from_dict({"model": read_resolved(resolved)["model"]},
                              source=str(resolved)) if resolved.exists() else \
        config_from_dict({})
    return build_model(point_config(config, f"{hip}/{leg}", config.problem.cost, 1.0))


def _from_motion(folder: Path) -> Stride:
    from monoped.config import ConfigError
    from monoped.motion import is_motion, resimulate
    from monoped.readers import read_motion
    from shooting.hybrid import control_at

    doc = read_motion(folder / MOTION_FILE)       # its error names what is wrong
    if not is_motion(doc):
        raise ConfigError(doc["source"], None, "a study point's motion.json",
                          "<a result, not a motion>")
    conf = doc.get("configuration") or {}
    if conf.get("hip") not in ("PEA", "SEA") or conf.get("leg") not in ("PEA", "SEA"):
        raise ConfigError(doc["source"], "configuration", "hip and leg, PEA or SEA",
                          conf or "<missing>")
    model = _study_model(folder, conf["hip"], conf["leg"])
    sim, grids, p = resimulate(doc, model, doc["source"])
    u = np.concatenate([control_at(g, ph.t_steps - ph.t0, model.nu)
                        for g, ph in zip(grids, sim.phases, strict=True)])
    return Stride(model, p, np.asarray(sim.t), np.asarray(sim.x), u, np.asarray(sim.phase),
                  _title(doc) + " (re-simulated from motion.json)")


def _from_run(folder: Path) -> Stride:
    from monoped.config import ConfigError, config_from_dict
    from monoped.readers import read_result, read_trajectory
    from monoped.solve import build_model

    doc = read_result(folder / RESULT_FILE)
    model = build_model(config_from_dict({"model": doc["config"]["model"]},
                                         source=str(folder / RESULT_FILE))) \
        if isinstance(doc.get("config"), dict) and "model" in doc["config"] \
        else Monoped(doc["configuration"]["hip"], doc["configuration"]["leg"])
    arrays = read_trajectory(folder / TRAJECTORY_FILE)
    t, x, u, phase = (arrays[k] for k in ("t", "x", "u", "phase"))
    if x.shape[1] != model.nx or u.shape[1] != model.nu:
        raise ConfigError(str(folder / TRAJECTORY_FILE), "x", f"{model.nx} states and "
                          f"{model.nu} motor forces per sample ({model.hip}/{model.leg})",
                          f"<{x.shape[1]} and {u.shape[1]}>")
    sol = doc.get("solution") or {}
    p = np.asarray(sol["parameters"], float) if "parameters" in sol else \
        model.parameter_vector(doc.get("parameters") or {})
    return Stride(model, p, t, x, u, phase, _title(doc))


def load_stride(folder: Path) -> Stride:
    """The stride of a run folder (result.json and trajectory.npz) or, without them, of
    a committed study point (motion.json)."""
    folder = Path(folder)
    if (folder / RESULT_FILE).exists() and (folder / TRAJECTORY_FILE).exists():
        return _from_run(folder)
    return _from_motion(folder)


# -- trajectories -------------------------------------------------------------------------


def _shade(ax: Any, stride: Stride, names: bool) -> None:
    for name, t0, t1 in stride.phase_spans:
        ax.axvspan(t0, t1, color=PHASE_COLOR[name], zorder=0, lw=0)
        if names:
            ax.text((t0 + t1) / 2, 1.02, name, transform=ax.get_xaxis_transform(),
                    ha="center", va="bottom", fontsize=8)


def _bounds(ax: Any, t: np.ndarray, levels: list[float], label: str) -> None:
    for i, level in enumerate(levels):
        ax.plot([t[0], t[-1]], [level, level], "--", color="0.35", lw=0.9,
                label=label if i == 0 else None)


def trajectory_figure(plt: Any, stride: Stride) -> Any:
    """The figure of the module docstring (one panel per quantity, shared time axis)."""
    m, f, t = stride.model, stride.model.fixed, stride.t
    coords = m.coordinates
    sea_leg = "u_l" in coords
    panels = ["angles", "leg"] + (["leg motor"] if sea_leg else []) + \
        ["torque", "force", "speed", "power"]
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 1.7 * len(panels) + 0.8),
                             sharex=True, layout="constrained")
    ax = dict(zip(panels, axes, strict=True))
    a = ax["angles"]
    a.plot(t, stride.coordinate("alpha"), label="alpha (leg to body)")
    a.plot(t, stride.coordinate("phi"), label="phi (body pitch)")
    if "u_alpha" in coords:
        a.plot(t, stride.coordinate("u_alpha"), label="u_alpha (hip motor)")
        _bounds(a, t, [-f.u_max_alpha, f.u_max_alpha], "|u_alpha| limit")
    a.set_ylabel("angle [rad]")
    a = ax["leg"]
    a.plot(t, stride.coordinate("l"), color="tab:purple", label="l (leg length)")
    _bounds(a, t, [f.l_min, f.l_max], "l_min, l_max")
    a.set_ylabel("length [l_o]")
    if sea_leg:
        a = ax["leg motor"]
        a.plot(t, stride.coordinate("u_l"), color="tab:brown", label="u_l (leg motor)")
        _bounds(a, t, [-f.u_max_l, f.u_max_l], "|u_l| limit")
        a.set_ylabel("position [l_o]")
    for key, joint, j, unit, what in (("torque", "alpha", 0, "[m_o g l_o]", "hip torque"),
                                      ("force", "l", 1, "[m_o g]", "leg force")):
        a = ax[key]
        limit, _ = stride.limits(joint)
        a.plot(t, stride.u[:, j], color=f"C{j}", label=f"F_{joint} ({what})")
        _bounds(a, t, [-limit, limit], "|F| limit")
        a.set_ylabel(f"{key} {unit}")
    a = ax["speed"]
    for j, joint in enumerate(("alpha", "l")):
        _, limit = stride.limits(joint)
        a.plot(t, stride.motor_speed(joint) / limit, color=f"C{j}", label=f"w_{joint}")
    _bounds(a, t, [-1.0, 1.0], "limit")
    a.set_ylabel("speed / limit [-]")
    a = ax["power"]
    for j, joint in enumerate(("alpha", "l")):
        a.plot(t, stride.u[:, j] * stride.motor_speed(joint), color=f"C{j}",
               label=f"P_{joint} = F_{joint} w_{joint}")
    a.axhline(0.0, color="k", lw=0.6)
    a.set_ylabel("power [m_o g (g l_o)^0.5]")
    a.set_xlabel("time [(l_o/g)^0.5]")
    for i, a in enumerate(axes):
        _shade(a, stride, names=i == 0)
        a.grid(alpha=0.3)
        a.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)
        a.tick_params(labelsize=8)
        a.yaxis.label.set_size(9)
    a.set_xlim(t[0], t[-1])
    fig.align_ylabels(axes)
    fig.suptitle(stride.title, fontsize=10)
    return fig


# -- the gait -----------------------------------------------------------------------------


def frame_times(stride: Stride, dt: float = FRAME_DT) -> np.ndarray:
    """Frame times evenly spaced over the stride, about ``dt`` apart, both ends included."""
    t0, t1 = float(stride.t[0]), float(stride.t[-1])
    return np.linspace(t0, t1, max(2, int(math.ceil((t1 - t0) / dt)) + 1))


def _positions(stride: Stride, times: np.ndarray) -> np.ndarray:
    """The coordinates q at ``times`` (linear between the simulation's steps; positions
    are continuous through the impact)."""
    nq = stride.model.nq
    return np.stack([np.interp(times, stride.t, stride.x[:, j]) for j in range(nq)], axis=1)


def _phase_at(stride: Stride, tau: float) -> str:
    for name, _, t1 in stride.phase_spans:
        if tau <= t1 + 1e-12:
            return name
    return stride.phase_spans[-1][0]


def _zigzag(a: np.ndarray, b: np.ndarray, turns: int = 6, width: float = 0.04
            ) -> np.ndarray:
    """A spring drawn from point a to point b (x, y rows)."""
    d = b - a
    n = np.array([-d[1], d[0]]) / max(np.hypot(*d), 1e-12)
    s = np.linspace(0.0, 1.0, 2 * turns + 3)
    off = np.zeros_like(s)
    off[2:-2:2], off[3:-2:2] = width, -width
    return a + np.outer(s, d) + np.outer(off, n)


def _coil(center: np.ndarray, angle0: float, sweep: float, r0: float = 0.03,
          r1: float = 0.13) -> np.ndarray:
    """A spiral spring around ``center`` ending at ``angle0``, wound by the deflection
    ``sweep`` on top of two and a half turns."""
    s = np.linspace(0.0, 1.0, 120)
    ang = angle0 - (1.0 - s) * (5.0 * np.pi + sweep)
    r = r0 + (r1 - r0) * s
    return center + np.stack([r * np.cos(ang), r * np.sin(ang)], axis=1)


def gait_gif(plt: Any, stride: Stride, path: Path) -> Path:
    """``path`` (a GIF): the stride at `frame_times`, ``FPS`` frames a second."""
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.patches import Circle, Rectangle

    m, f = stride.model, stride.model.fixed
    times = frame_times(stride)
    q = _positions(stride, times)
    coords = m.coordinates
    fig, ax = plt.subplots(figsize=(8, 3.6), layout="constrained")
    ax.set_aspect("equal")
    lo, hi = q[:, kn.Q_X].min(), q[:, kn.Q_X].max()
    half = max(0.5 * (hi - lo) + 0.8, 1.8)        # a short hop in a frame as wide
    ax.set_xlim(0.5 * (lo + hi) - half, 0.5 * (lo + hi) + half)
    ax.set_ylim(-0.16, q[:, kn.Q_Y].max() + 0.35)
    ax.axhline(0.0, color="k", lw=1.2)
    ax.fill_between([-100, 100], -1.0, 0.0, color="0.85", zorder=0)
    ax.set_xlabel("x [l_o]")
    ax.set_ylabel("y [l_o]")
    ax.set_title(f"{stride.title}\n{m.hip} hip, {m.leg} leg: motors black (disc hip, square "
                 "leg), springs orange and red; a SEA motor in series with its spring, a PEA "
                 "motor beside it", fontsize=8)
    ax.plot(q[:, kn.Q_X], q[:, kn.Q_Y], ":", color="0.6", lw=0.8)     # the hip's path
    body = Rectangle((0, 0), 0.5, 0.12, color="0.25", zorder=3)
    ax.add_patch(body)
    upper, = ax.plot([], [], "-", color="tab:blue", lw=4, solid_capstyle="round", zorder=4)
    spring, = ax.plot([], [], "-", color="tab:orange", lw=1.5, zorder=4)
    lower, = ax.plot([], [], "-", color="tab:blue", lw=3, solid_capstyle="round", zorder=4)
    coil, = ax.plot([], [], "-", color="tab:red", lw=1.2, zorder=5)
    foot = Circle((0, 0), f.r_foot, color="tab:blue", zorder=4)
    ax.add_patch(foot)
    hip_motor = Circle((0, 0), 0.035, color="k", zorder=6)
    ax.add_patch(hip_motor)
    leg_motor = Rectangle((0, 0), 0.08, 0.08, color="k", zorder=6)
    ax.add_patch(leg_motor)
    label = ax.text(0.01, 0.97, "", transform=ax.transAxes, va="top", fontsize=9,
                    family="monospace")
    iu = coords.index("u_alpha") if "u_alpha" in coords else None
    il = coords.index("u_l") if "u_l" in coords else None
    off = {name: stride.p[m.parameter_names.index(name)] for name in ("u_off_alpha", "u_off_l")}
    h = 0.04                                            # half the leg motor's square

    def draw(i: int) -> tuple:
        x, y, phi, alpha, ll = q[i, :5]
        gam = phi + alpha
        e = np.array([np.sin(gam), -np.cos(gam)])
        side = np.array([-e[1], e[0]])
        hip = np.array([x, y])
        c, s = np.cos(phi), np.sin(phi)
        body.set_xy(hip + np.array([-0.25 * c + 0.06 * s, -0.25 * s - 0.06 * c]))
        body.set_angle(np.degrees(phi))
        a, b = hip + 0.3 * e, hip + (ll - 0.25) * e
        upper.set_data(*np.stack([hip, a]).T)
        lower.set_data(*np.stack([b, hip + ll * e]).T)
        foot.center = tuple(hip + ll * e)
        if il is not None:          # SEA leg: the motor in series, then the spring
            motor = a + h * e
            spring.set_data(*_zigzag(a + 2 * h * e, b).T)
        else:                       # PEA leg: the motor beside the spring
            motor = 0.5 * (a + b) + 0.09 * side
            spring.set_data(*_zigzag(a, b).T)
        leg_motor.set_xy(tuple(motor - h * (e + side)))
        leg_motor.set_angle(float(np.degrees(np.arctan2(side[1], side[0]))))
        # the hip spring, wound by its deflection from rest: alpha_o + offset (PEA), the
        # motor's angle (SEA)
        rest = f.alpha_o + (q[i, iu] if iu is not None else off["u_off_alpha"])
        spiral = _coil(hip, np.arctan2(e[1], e[0]), alpha - rest)
        coil.set_data(*spiral.T)
        hip_motor.center = tuple(hip)
        u_l = f"   u_l {q[i, il]:+.3f} l_o" if il is not None else ""
        label.set_text(f"{_phase_at(stride, times[i]):<8} t = {times[i]:.2f} (l_o/g)^0.5"
                       f"{u_l}")
        return body, upper, spring, lower, coil, foot, hip_motor, leg_motor, label

    anim = FuncAnimation(fig, draw, frames=len(times), blit=False)
    with tempfile.TemporaryDirectory(prefix="monoped-gif-") as tmp:   # Pillow wants a name
        anim.save(Path(tmp) / path.name, writer=PillowWriter(fps=FPS))
        replace_file(path, (Path(tmp) / path.name).read_bytes())    # never torn
    plt.close(fig)
    return path


def stride_figures(folder: Path) -> list[Path]:
    """``trajectories.{png,pdf}`` and ``gait.gif`` of a run folder or committed point."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from monoped.figures import save_figure

    stride = load_stride(folder)
    fig = trajectory_figure(plt, stride)
    paths = save_figure(fig, Path(folder), "trajectories")
    plt.close(fig)
    paths.append(gait_gif(plt, stride, Path(folder) / "gait.gif"))
    return paths


__all__ = ["FPS", "FRAME_DT", "Stride", "frame_times", "gait_gif", "load_stride",
           "stride_figures", "trajectory_figure"]

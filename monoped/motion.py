"""A committed ``motion.json`` as a solution: its nodes re-simulated from what it holds.

A study commits, per certified optimum, only the small ``motion.json`` (``MOTION_KEYS`` of
`monoped.study`: the initial state, the control nodes per phase with their times, the
free parameters, the phase durations, the COT and the sensitivities), a few kB against a
result.json's few hundred. What a warm start needs beyond it, the state at every node, is
the motion itself: :func:`motion_solution` integrates the stride from ``initial_state``
with its controls and parameters, each phase for its committed duration (descent, the
impact map, stance, ascent: `monoped.stride.stride_phases` with ``switching="time"``),
and reads the state at each control node, or at the nodes of another grid (the same
piecewise-linear controls with nodes added there: the state at a new node is the
motion's own, not a straight line between the old nodes, which a stiff leg rings far
from within one interval). The grid is the one the node times give (uniform or not);
the multipliers are unknown, so the solution is primal only.

The model is the caller's (the config's), not necessarily the one the motion was solved
for: a variant's motion re-simulated with the base model is a start like any other, its
nodes consistent with the dynamics they will be solved with. What does not fit is a
motion of another actuator layout (other coordinates): :func:`check_motion` names it.

Errors are `ConfigError` (file, key, expected, got), so ``monoped-opt`` exits 2.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from monoped.config import PHASES, ConfigError
from monoped.model import Monoped
from monoped.parameters import FREE_PARAMETER_NAMES
from monoped.studyfolder import MOTION_FILE
from shooting.guess import Guess
from shooting.hybrid import ControlGrid, simulate
from shooting.result import Result

# RK8 steps per control interval of the re-simulation: on results/paper's PEA/PEA optimum
# at 1.025 the nodes agree with 64 steps' to 1e-14 and the stride closes its period to
# 1e-13 (tests/monoped/test_motion.py); 10 ms a stride once compiled
RESIMULATION_STEPS = 16


def is_motion(doc: Mapping[str, Any]) -> bool:
    """Is ``doc`` a motion.json (a motion without its solved nodes), not a result.json?"""
    return "solution" not in doc and "initial_state" in doc and "controls" in doc


def _numbers(name: str, key: str, values: Any, shape: tuple[int | None, ...]) -> np.ndarray:
    """``values`` as a finite float array of ``shape`` (None: any length), else a
    `ConfigError` at ``key``."""
    want = "x".join("N" if n is None else str(n) for n in shape)
    try:
        a = np.asarray(values, float)
    except (TypeError, ValueError):
        raise ConfigError(name, key, f"numbers ({want})", f"<{type(values).__name__}>") \
            from None
    if a.ndim != len(shape) or any(n is not None and a.shape[i] != n
                                   for i, n in enumerate(shape)):
        raise ConfigError(name, key, f"numbers of shape {want}",
                          f"<shape {'x'.join(map(str, a.shape)) or 'scalar'}>")
    bad = np.argwhere(~np.isfinite(a))
    if bad.size:
        index = "".join(f"[{i}]" for i in bad[0])
        raise ConfigError(name, f"{key}{index}", "a finite number", float(a[tuple(bad[0])]))
    return a


def check_motion(doc: Mapping[str, Any], model: Monoped, name: str) -> None:
    """A `ConfigError` unless the motion is of ``model``'s actuator layout (its
    ``configuration`` and ``coordinates``)."""
    conf = doc.get("configuration")
    if isinstance(conf, Mapping):
        theirs = f"{conf.get('hip')}/{conf.get('leg')}"
        if theirs != f"{model.hip}/{model.leg}":
            raise ConfigError(name, "configuration", f"a motion of the config's {model.hip}/"
                              f"{model.leg} monoped (hip/leg)", f"<a {theirs} motion>")
    coords = doc.get("coordinates")
    if coords is not None and list(coords) != list(model.coordinates):
        raise ConfigError(name, "coordinates", f"the {model.hip}/{model.leg} coordinates "
                          f"[{', '.join(model.coordinates)}]",
                          f"<[{', '.join(map(str, coords))}]>")


def nonuniform_grids(doc: Mapping[str, Any], model: Monoped, name: str
           ) -> tuple[list[np.ndarray], list[np.ndarray], list[float]]:
    """Per phase the control node times (from 0) and values, and the durations."""
    controls, durations = doc.get("controls"), doc.get("phase_durations")
    if not isinstance(controls, Mapping):
        raise ConfigError(name, "controls", f"the control nodes per phase ({', '.join(PHASES)})",
                          "<missing>")
    if not isinstance(durations, Mapping):
        raise ConfigError(name, "phase_durations", f"a duration per phase ({', '.join(PHASES)})",
                          "<missing>")
    times, values, T = [], [], []
    for ph in PHASES:
        c = controls.get(ph)
        if not isinstance(c, Mapping) or "times" not in c or "values" not in c:
            raise ConfigError(name, f"controls.{ph}", "times and values of the control nodes",
                              "<missing>")
        t = _numbers(name, f"controls.{ph}.times", c["times"], (None,))
        u = _numbers(name, f"controls.{ph}.values", c["values"], (t.shape[0], model.nu))
        if ph not in durations:
            raise ConfigError(name, f"phase_durations.{ph}", "a duration", "<missing>")
        d = float(_numbers(name, f"phase_durations.{ph}", durations[ph], ()))
        if t.shape[0] < 2 or t[0] != 0.0 or np.any(np.diff(t) <= 0.0) or d <= 0.0 or \
                abs(t[-1] - d) > 1e-9 * max(1.0, d):
            raise ConfigError(name, f"controls.{ph}.times", "node times increasing from 0 to "
                              f"phase_durations.{ph} ({d:g})",
                              f"<{t[0]:g} ... {t[-1]:g}, {t.shape[0]} nodes>")
        times.append(t)
        values.append(u)
        T.append(d)
    return times, values, T


def _parameters(doc: Mapping[str, Any], model: Monoped, name: str) -> np.ndarray:
    pars = doc.get("parameters")
    if not isinstance(pars, Mapping):
        raise ConfigError(name, "parameters", "the free parameters by name", "<missing>")
    unknown = [k for k in pars if k not in FREE_PARAMETER_NAMES]
    if unknown:
        raise ConfigError(name, f"parameters.{unknown[0]}", "a free parameter ("
                          f"{', '.join(FREE_PARAMETER_NAMES)})", "<unknown>")
    for k, v in pars.items():
        _numbers(name, f"parameters.{k}", v, ())
    try:
        return model.parameter_vector(dict(pars))
    except ValueError as err:
        raise ConfigError(name, "parameters", "free parameters in their ranges",
                          f"<{err}>") from None


def load_motion(folder: Path) -> dict[str, Any] | None:
    """The motion.json of a study's point folder, checked (`monoped.readers.read_motion`),
    with ``source``; None where there is none or it cannot be read (a start that is not
    there: a study's own point names and sets aside a damaged one when it opens the
    point, `monoped.pointfiles`)."""
    from monoped.readers import read_motion

    path = Path(folder) / MOTION_FILE
    if not path.exists():
        return None
    try:
        doc = read_motion(path)
    except ConfigError:
        return None
    return doc if is_motion(doc) else None


def _merged(t: np.ndarray, u: np.ndarray, taus: np.ndarray | None) -> ControlGrid:
    """The control grid (times ``t``, values ``u``) with nodes added at the normalized
    times ``taus``: the same piecewise-linear control, sampled at more nodes."""
    if taus is None:
        return ControlGrid(t, u)
    at = np.asarray(taus, float) * t[-1]
    merged = np.unique(np.concatenate([t, at]))
    keep = np.concatenate([[True], np.diff(merged) > 1e-12 * t[-1]])
    merged = merged[keep]
    merged[-1] = t[-1]
    return ControlGrid(merged, np.stack([np.interp(merged, t, u[:, j])
                                         for j in range(u.shape[1])], axis=1))


def resimulate(doc: Mapping[str, Any], model: Monoped, name: str = "<motion>",
               taus: list[np.ndarray] | None = None
               ) -> tuple[Result, list[ControlGrid], np.ndarray]:
    """The motion ``doc`` integrated with ``model`` (module docstring): the simulation
    (every phase for its committed duration, ``RESIMULATION_STEPS`` RK8 steps per control
    interval), the control grids it ran on per phase (with nodes added at ``taus``, per
    phase normalized times, where given) and the free parameter vector."""
    check_motion(doc, model, name)
    times, values, _ = nonuniform_grids(doc, model, name)
    p = _parameters(doc, model, name)
    x0 = _numbers(name, "initial_state", doc.get("initial_state"), (model.nx,))
    from monoped.stride import stride_phases

    grids = [_merged(t, u, None if taus is None else taus[i])
             for i, (t, u) in enumerate(zip(times, values, strict=True))]
    sim = simulate(stride_phases(model), x0, p, controls=grids, switching="time",
                   method="rk8", n_steps=RESIMULATION_STEPS, sensitivities=False)
    if not sim.success or len(sim.phases) != len(PHASES):
        raise ConfigError(name, "initial_state", "a motion that re-simulates through "
                          f"{', '.join(PHASES)}", f"<{sim.message}>")
    for ph, grid in zip(sim.phases, grids, strict=True):
        if ph.x_steps.shape[0] != RESIMULATION_STEPS * (grid.times.shape[0] - 1) + 1 or \
                not np.all(np.isfinite(ph.x_steps)):
            raise ConfigError(name, f"controls.{ph.name}", "a motion that re-simulates to "
                              "finite states", "<a diverging re-simulation>")
    return sim, grids, p


def motion_solution(doc: Mapping[str, Any], model: Monoped, name: str = "<motion>",
                    taus: list[np.ndarray] | None = None) -> Guess:
    """The motion ``doc`` (a motion.json document, or a result.json: it holds the same
    keys) as a solution, no multipliers: on its own grid, or on the grid of per-phase
    normalized node times ``taus``, the node states re-simulated with ``model`` (module
    docstring; at new nodes too, not interpolated: the motion itself) and the controls
    its piecewise-linear controls at the nodes."""
    sim, grids, p = resimulate(doc, model, name, taus)
    phases = {}
    for i, (n, g, ph) in enumerate(zip(PHASES, grids, sim.phases, strict=True)):
        nodes = ph.x_steps[::RESIMULATION_STEPS]
        if taus is None:
            times, states, controls = g.times, nodes, g.values
        else:
            times = np.asarray(taus[i], float) * g.times[-1]
            pick = np.array([int(np.argmin(np.abs(g.times - t))) for t in times])
            times, states, controls = g.times[pick], nodes[pick], g.values[pick]
        phases[n] = {"times": times, "states": states, "controls": controls}
    return Guess.from_dict({
        "durations": dict(zip(PHASES, [float(g.times[-1]) for g in grids], strict=True)),
        "parameters": p.tolist(), "phases": phases}, PHASES)


__all__ = ["RESIMULATION_STEPS", "check_motion", "is_motion", "load_motion", "motion_solution",
           "resimulate"]

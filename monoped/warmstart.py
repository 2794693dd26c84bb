"""A warm start (`monoped-opt run --warm-start RESULT`) read and checked against the
config before anything is written.

RESULT is a run's or a study point's result.json, a study's committed motion.json, or the
folder of either (its result.json where there is one, else its motion.json: a clean
clone's study folders hold only the motion.json files).

A start fits a config when it is of the same monoped (hip and leg actuators: the state
has other coordinates otherwise) and holds a finite motion. A result.json on the
config's grid is taken as it is (the node states and controls of each phase, durations,
parameters and multipliers: primal and dual). A motion.json, or a result on another grid
(other interval counts, or node times not the config's uniform ones), has its motion
re-simulated with the config's model at the nodes of the config's grid (`monoped.motion`:
the motion at the new nodes' normalized phase times, its controls interpolated there;
an older result without its motion is interpolated instead, `shooting.guess.resample`).
Such a start has no multipliers of this NLP: it is solved on the config's
discretization refined once (:func:`refined_once`) with Ipopt's barrier started next to
it (:func:`primal_start`). Each step is said; a start of another cost, speed or model is
a start like any other and is said too. Anything else is a `ConfigError` naming the
file, the key, what was expected and what was found.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from monoped.config import PHASES, Config, ConfigError
from monoped.studyfolder import MOTION_FILE, RESULT_FILE

if TYPE_CHECKING:       # the solver's modules are imported once the start is read
    from shooting.guess import Guess

Log = Callable[[str], None]


START_FILES = (RESULT_FILE, MOTION_FILE)     # in a folder, the first there is


def read_result(path: Path, key: str = "--warm-start") -> dict[str, Any]:
    """The document of a result.json or motion.json (or of a folder's, ``START_FILES``),
    checked (`monoped.readers`: a result's solution whole, a motion's nodes and controls),
    with ``source``; a fault of the whole file names ``key``."""
    from monoped.readers import read_json, read_motion, warm_document

    if path.is_dir():
        path = next((path / f for f in START_FILES if (path / f).exists()),
                    path / START_FILES[0])
    name = str(path)
    try:
        data = read_json(path, "a result.json of monoped-opt run or a study's motion.json "
                         "(or its folder)")
        doc = read_motion(path) if isinstance(data, dict) and _is_motion(data) else \
            warm_document(data, name)
    except ConfigError as err:
        if err.path:
            raise
        raise ConfigError(err.file, key, err.expected, err.got) from None
    doc["source"] = name
    return doc


def _is_motion(doc: dict[str, Any]) -> bool:
    from monoped.motion import is_motion

    return is_motion(doc)


def _guess(doc: dict[str, Any], name: str) -> Guess:
    """The solution of a checked result document (`read_result`) as a Guess."""
    from shooting.guess import Guess

    return Guess.from_dict(doc["solution"], PHASES)


def _layout(doc: dict[str, Any]) -> tuple[str, str | None]:
    """The hip/leg layout a start records and the key it is at (None: not recorded)."""
    model = doc.get("config", {}).get("model", {}) if isinstance(doc.get("config"), dict) \
        else {}
    if model:
        return "config.model", f"{model.get('hip')}/{model.get('leg')}"
    conf = doc.get("configuration")
    if isinstance(conf, dict):
        return "configuration", f"{conf.get('hip')}/{conf.get('leg')}"
    return "config.model", None


def on_grid(guess: Guess, grid: tuple[int, ...]) -> bool:
    """Is ``guess`` on the uniform grid of ``grid`` intervals per phase?"""
    return guess.intervals == tuple(grid) and guess.grids is None


def primal_start(config: Config) -> dict[str, Any]:
    """Ipopt's options for a start without multipliers next to an optimum: the barrier
    started at ``solver.warm_start_mu`` (as a warm start's), the point pushed off its
    bounds by 1e-8 only, the bound multipliers mu / slack. Ipopt's defaults (mu 0.1,
    push 0.01) move it far: from results/paper's PEA/PEA optimum at v = 1.025 (motion.json,
    k_alpha at its bound) a default start ended 1.4 % above it in another basin (k_l 21.5
    against 10.4, 177 iterations); with these, 1 % below it in the same basin."""
    push = 1e-8
    return {"mu_init": config.solver.warm_start_mu, "bound_push": push, "bound_frac": push,
            "slack_bound_push": push, "slack_bound_frac": push,
            "bound_mult_init_method": "mu-based"}


# what belongs to the NLP a solution solved (its grid), not to the motion
OTHER_NLP = ("n_steps", "constraint_samples", "tangent")


def refined_once(config: Config) -> dict[str, Any] | None:
    """The discretization of the config refined once as a failing certificate refines it
    for a path constraint between the samples (`monoped.solve`: twice the samples per
    interval, at least one step more than samples, the sample stride halved), as
    ``n_steps`` and ``constraint_samples`` of a warm start; None for an error-controlled
    scheme (no step counts). Most certified optima were certified on it: the foot grazes
    the ground after liftoff between the default samples (results/paper's PEA/PEA optimum
    at v = 1.025 from its motion.json: 8 iterations back to its COT on it; on the
    unrefined 2 steps and 3 samples the solve moved 1 % lower through the ground between
    samples, and the certificate's re-solve took 96 more)."""
    i, c = config.problem.integrator, config.problem.constraints
    if i.scheme not in ("rk4", "rk8"):
        return None
    steps, samples = i.steps_per_interval, c.samples_per_interval
    if samples is None:                          # every step a sample: twice the steps
        steps, per = 2 * steps, None
    else:
        per = 2 * samples
        steps = max(steps, per + 1)
    stride = None if c.sample_stride is None else max(1, c.sample_stride // 2)
    return {"n_steps": [steps] * len(PHASES),
            "constraint_samples": {"per_interval": None if per is None else [per] * len(PHASES),
                                   "stride": stride}}


MOTION_PARTS = ("initial_state", "controls", "parameters", "phase_durations")


def _check_shapes(guess: Guess, config: Config, name: str) -> None:
    from monoped.model import Monoped

    m = config.model
    monoped = Monoped(m.hip, m.leg)
    for i, ph in enumerate(PHASES):
        shape, want = guess.states[i].shape[1], monoped.nx
        if shape != want:
            raise ConfigError(name, f"solution.phases.{ph}.states", f"{want} state values "
                              f"per node ({m.hip}/{m.leg}: {', '.join(monoped.coordinates)} "
                              "and their rates)", f"<{shape}>")
        if guess.controls[i].shape[1] != monoped.nu:
            raise ConfigError(name, f"solution.phases.{ph}.controls", f"{monoped.nu} controls "
                              "per node", f"<{guess.controls[i].shape[1]}>")
    if guess.parameters.shape[0] != monoped.np:
        raise ConfigError(name, "solution.parameters", f"{monoped.np} free parameters",
                          f"<{guess.parameters.shape[0]}>")


def _grid_text(guess: Guess) -> str:
    return "/".join(map(str, guess.intervals)) + \
        ("" if guess.grids is None else " (non-uniform)")


def warm_start_for(doc: dict[str, Any], config: Config, log: Log,
                   own_grid: bool = False) -> dict[str, Any]:
    """``doc`` (a result.json or motion.json document) checked against ``config`` and
    put on the config's grid (each step said through ``log``); raises a `ConfigError`
    when it does not fit (module docstring). A result on the config's grid is taken as
    it is (primal and dual); a motion, or a result on another grid, has its motion
    re-simulated at the config's nodes with the config's model (a result without its
    motion, an older file, is interpolated instead). ``own_grid``: the start stays on
    its own grid (a refined optimum's, uniform or not) with its step counts and samples,
    its motion re-simulated at its own nodes (a study resuming the refinement of a
    committed motion.json: a grid refined to convergence is not thrown away)."""
    import numpy as np

    from monoped.motion import motion_solution
    from monoped.solve import build_model
    from shooting.guess import resample

    name = str(doc.get("source", "<warm start>"))
    m, p = config.model, config.problem
    key, theirs = _layout(doc)
    if theirs is not None and theirs != f"{m.hip}/{m.leg}":
        raise ConfigError(name, key, f"a start of the config's {m.hip}/{m.leg} monoped "
                          "(hip/leg)", f"<a {theirs} start>")
    doc = dict(doc)
    grid = (p.intervals.descent, p.intervals.stance, p.intervals.ascent)
    shown = "/".join(map(str, grid))
    motion = _is_motion(doc)
    model = build_model(config) if motion or all(k in doc for k in MOTION_PARTS) else None
    old = motion_solution(doc, model, name) if motion else _guess(doc, name)
    if own_grid:
        grid, shown = old.intervals, _grid_text(old)
    here = own_grid or on_grid(old, grid)
    if motion or not here:
        if here:
            mine = old
        elif model is not None:
            mine = motion_solution(doc, model, name, [np.linspace(0.0, 1.0, n + 1)
                                                      for n in grid])
        else:
            mine = resample(old, grid)
        dropped = "" if old.multipliers is None else "; its multipliers dropped"
        how = "re-simulated with this config's model at the nodes of" if model is not None \
            else "interpolated in normalized time per phase onto"
        onto = "its own grid" if own_grid else "the config's grid"
        log(f"warm start: {name} (on the grid {_grid_text(old)}): its motion {how} {onto} "
            f"{shown}, primal only{dropped}")
        if old.intervals != grid:
            for key in OTHER_NLP:                       # those of the other grid's NLP
                doc.pop(key, None)
        doc["solution"] = mine.to_dict(PHASES)
        # an optimum re-simulated or interpolated: primal only, next to the optimum
        doc["ipopt"] = primal_start(config)
        if not doc.get("n_steps") and (finer := refined_once(config)) is not None:
            doc.update(finer)
            log(f"warm start: solved on the config's discretization refined once (steps "
                f"{finer['n_steps'][0]}, constraint samples "
                f"{finer['constraint_samples']['per_interval'][0]} per interval), as a "
                "certified optimum most often was")
    _check_shapes(_guess(doc, name), config, name)
    cost = doc.get("cost")
    if cost is not None and cost != p.cost:
        log(f"warm start: {name} minimized {cost}; this run minimizes {p.cost}")
    v = doc.get("velocity")
    if isinstance(v, int | float) and abs(v - p.velocity) > 1e-12:
        log(f"warm start: {name} is at v = {v:g}; this run is at v = {p.velocity:g}")
    return doc


def load_warm_start(path: Path, config: Config, log: Log) -> dict[str, Any]:
    """`read_result` then `warm_start_for`: the warm start of ``run --warm-start``."""
    return warm_start_for(read_result(path), config, log)


__all__ = ["OTHER_NLP", "START_FILES", "load_warm_start", "on_grid", "primal_start",
           "refined_once", "read_result", "warm_start_for"]

"""A committed motion.json as a start (monoped.motion, monoped.warmstart): its nodes
re-simulated are the stride it describes (periodic, starting at its initial state), a
start on another grid is interpolated in normalized time per phase, a motion of another
actuator layout or a broken one is one line and exit 2, and from a committed optimum
`run --warm-start` certifies in under 150 iterations on the config's grid and on one of
other interval counts (issue 31; a cold start takes about 500).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from monoped.config import PHASES, ConfigError, load_config
from monoped.motion import is_motion, load_motion, motion_solution
from monoped.solve import build_model, solve_stride
from monoped.warmstart import load_warm_start, refined_once, warm_start_for
from shooting.guess import Guess, resample

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "results" / "paper"
# results/paper's PEA/PEA optimum at v = 1.025 on the starting grid 8/12/8 as the study of
# 2026-12-17 committed it (the tests below need a motion on a known uniform grid; the
# committed study's own motions are on their refined grids)
POINT = ROOT / "tests" / "monoped" / "data" / "pea_pea_v1.025_8-12-8"
REFINED = PAPER / "pea_pea_positive_motor_work" / "v1.025"     # the example
CONFIG = ROOT / "configs" / "pea_pea_positive_motor_work.yaml"
SCRIPT = Path(sys.executable).with_name("monoped-opt")
COMMAND = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "monoped.cli"]


def committed(folder: Path = POINT) -> dict:
    doc = load_motion(folder)
    assert doc is not None, f"{folder}: no committed motion.json"
    return doc


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*COMMAND, *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=300)


@pytest.mark.parametrize("folder", [POINT, REFINED, PAPER / "sea_sea_electrical_losses" / "v0.625"])
def test_the_resimulated_nodes_are_the_committed_periodic_stride(folder):
    """The nodes re-simulated from a committed motion.json start at its initial state,
    follow its control times and durations, and close the stride's period (MODEL.md
    section 4: x(T) = x(0) shifted by v T in x) to 1e-8: they are the optimum's motion,
    not an approximation of it."""
    doc = committed(folder)
    conf = doc["configuration"]
    config = load_config(CONFIG, [f"model.hip={conf['hip']}", f"model.leg={conf['leg']}"])
    model = build_model(config)
    sol = motion_solution(doc, model, str(folder))
    assert sol.multipliers is None
    assert np.array_equal(sol.states[0][0], doc["initial_state"])
    for i, ph in enumerate(PHASES):
        assert np.allclose(sol.node_times(i), doc["controls"][ph]["times"], atol=1e-12)
        assert np.array_equal(sol.controls[i], doc["controls"][ph]["values"])
    shift = np.zeros(model.nx)
    shift[0] = doc["velocity"] * sum(doc["phase_durations"].values())
    assert np.abs(sol.states[2][-1] - sol.states[0][0] - shift).max() < 1e-8
    # touchdown ends the descent: the foot (radius r_foot) on the ground
    q = sol.states[0][-1][:model.nq]
    assert abs(model.foot_position(q)[1] - model.fixed.r_foot) < 1e-6


def test_a_motion_on_another_grid_is_evaluated_at_the_new_nodes():
    """Onto 10/15/10 intervals: the node controls are the committed piecewise-linear
    controls at the new nodes' normalized times, the node states the motion's own there
    (its re-simulation, which the motion on its own grid matches at shared times), the
    durations and parameters kept, no multipliers; the discretization is the config's
    refined once and Ipopt starts next to the point; the log says both grids."""
    doc = committed()
    config = load_config(CONFIG, ["problem.intervals={descent: 10, stance: 15, ascent: 10}"])
    said: list[str] = []
    warm = warm_start_for(doc, config, said.append)
    guess = Guess.from_dict(warm["solution"], PHASES)
    assert guess.intervals == (10, 15, 10) and guess.grids is None
    assert guess.multipliers is None
    for i, ph in enumerate(PHASES):
        old_t = np.asarray(doc["controls"][ph]["times"]) / doc["phase_durations"][ph]
        old_u = np.asarray(doc["controls"][ph]["values"])
        new_t = np.linspace(0.0, 1.0, guess.intervals[i] + 1)
        for j in range(old_u.shape[1]):
            assert np.allclose(guess.controls[i][:, j], np.interp(new_t, old_t, old_u[:, j]))
        assert guess.durations[i] == doc["phase_durations"][ph]
    # tau = 0.5 is a node of both grids (8 and 10 descent intervals: 4/8 and 5/10)
    own = motion_solution(doc, build_model(config))
    assert np.allclose(guess.states[0][5], own.states[0][4], rtol=0.0, atol=1e-9)
    assert warm["n_steps"] == refined_once(config)["n_steps"]
    assert warm["ipopt"]["mu_init"] == config.solver.warm_start_mu
    assert any("8/12/8" in m and "10/15/10" in m and "re-simulated" in m for m in said)


def test_a_motion_on_a_non_uniform_grid_is_read_on_its_own_node_times():
    """A motion whose node times are not uniform (a refined grid) is re-simulated on
    those times and moved onto the config's uniform grid of the same counts."""
    doc = committed()
    config = load_config(CONFIG)
    model = build_model(config)
    sol = motion_solution(doc, model)
    taus = [np.sort(np.r_[0.0, np.random.default_rng(i).uniform(0.05, 0.95, n - 1), 1.0])
            for i, n in enumerate(sol.intervals)]
    moved = resample(sol, sol.intervals, taus)
    bent = dict(doc, controls={ph: {"times": (moved.node_times(i)).tolist(),
                                    "values": moved.controls[i].tolist()}
                               for i, ph in enumerate(PHASES)})
    again = motion_solution(bent, model)
    assert again.grids is not None
    assert all(np.allclose(g, t) for g, t in zip(again.grids, taus, strict=True))
    said: list[str] = []
    warm = warm_start_for(bent, config, said.append)
    assert Guess.from_dict(warm["solution"], PHASES).grids is None
    assert any("non-uniform" in m for m in said), said


def test_a_study_folder_gives_its_motion_and_a_result_wins_over_it(tmp_path):
    """``--warm-start FOLDER`` reads the folder's result.json where there is one, else its
    motion.json (a clean clone's point folder)."""
    from monoped.warmstart import read_result

    folder = tmp_path / "v1.025"
    folder.mkdir()
    (folder / "motion.json").write_text((POINT / "motion.json").read_text())
    assert is_motion(read_result(folder))
    (folder / "result.json").write_text(json.dumps({"solution": {}}))
    with pytest.raises(ConfigError) as err:         # the result.json is read (and refused)
        read_result(folder)
    assert err.value.file.endswith("result.json")


def one_line_error(result: subprocess.CompletedProcess, *names: str) -> str:
    assert result.returncode == 2, (result.returncode, result.stderr[-2000:])
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    for name in names:
        assert name in lines[0], lines[0]
    return lines[0]


def test_a_motion_of_another_configuration_exits_2_before_writing(tmp_path):
    """A PEA/PEA motion for the PEA/SEA default config: exit 2, one line naming the
    file, the key and both layouts; nothing written."""
    out = tmp_path / "o"
    one_line_error(cli("run", "configs/default.yaml", "--warm-start", str(POINT), "--out",
                       str(out)), str(POINT / "motion.json"), "configuration", "PEA/SEA",
                   "PEA/PEA")
    assert not out.exists()


@pytest.mark.parametrize("break_it, key", [
    (lambda d: d["controls"]["stance"]["values"][3].__setitem__(1, float("nan")),
     "controls.stance.values[3][1]"),
    (lambda d: d["controls"]["ascent"].pop("times"), "controls.ascent"),
    (lambda d: d["phase_durations"].__setitem__("descent", 0.5), "controls.descent.times"),
    (lambda d: d.__setitem__("initial_state", d["initial_state"][:4]), "initial_state"),
    (lambda d: d["parameters"].__setitem__("k_hip", 1.0), "parameters.k_hip"),
])
def test_a_broken_motion_names_its_key(tmp_path, break_it, key):
    """A motion.json with a NaN, a missing or inconsistent entry is a ConfigError naming
    the entry (exit 2 through the CLI)."""
    from monoped.config import ConfigError

    doc = committed()
    break_it(doc)
    with pytest.raises(ConfigError) as err:
        warm_start_for(doc, load_config(CONFIG), lambda m: None)
    assert err.value.path.startswith(key), str(err.value)


@pytest.mark.parametrize("grid", [None, (12, 16, 12)])
def test_a_warm_start_from_a_committed_motion_certifies_in_under_150_iterations(grid):
    """From a committed PEA/PEA optimum at v = 1.025 (its motion.json only): certified
    in under 150 iterations, on the config's grid and on 12/16/12 intervals, and on the
    config's grid at the committed COT to 1e-4 (the same optimum)."""
    # the warm start itself (a refinement of its grid comes after it: its own tests)
    sets = ["problem.discretization.tolerance=null"] + ([] if grid is None else [
        f"problem.intervals={{descent: {grid[0]}, stance: {grid[1]}, ascent: {grid[2]}}}"])
    config = load_config(CONFIG, sets)
    warm = load_warm_start(POINT, config, lambda m: None)
    best, _ = solve_stride(config, warm)
    assert best.certified, best.report["certificate"]["reasons"]
    assert best.report["iterations"] < 150
    if grid is None:
        assert best.report["cot"] == pytest.approx(committed()["cot"], rel=1e-4)


def test_a_study_task_starts_from_a_committed_motion_on_another_grid():
    """A study point's task (monoped.continuation.solve_task) with its committed
    motion.json as the first start, the study on 4/8/4 intervals: re-simulated,
    interpolated onto the study's grid, certified warm without the built-in guess; the
    result's motion.json carries the discretization it was solved on."""
    from monoped.config import config_to_dict
    from monoped.continuation import origin_label, solve_task
    from monoped.study import MOTION_KEYS, committed_origin, motion_document

    config = load_config(CONFIG, ["problem.intervals={descent: 4, stance: 8, ascent: 4}",
                                  "problem.discretization.tolerance=null"])
    doc = committed()
    out = solve_task({"config": config_to_dict(config), "configuration": "PEA/PEA",
                      "cost": doc["cost"], "velocity": doc["velocity"],
                      "committed": [committed_origin(doc), doc], "cold": False})
    (attempt,) = out["attempts"]
    assert attempt["origin"] == committed_origin(doc) and attempt["certified"], attempt
    assert attempt["label"] == origin_label(committed_origin(doc))
    result = out["best"]["result"]
    assert result["intervals"] == {"descent": 4, "stance": 8, "ascent": 4}
    motion = motion_document(result)
    assert tuple(motion) == MOTION_KEYS and motion["n_steps"] == result["n_steps"]
    assert motion["constraint_samples"] == result["constraint_samples"]


def test_run_from_a_committed_motion_writes_its_sensitivities(tmp_path):
    """`monoped-opt run --warm-start FOLDER` from a committed point: exit 0, and its
    result.json has ``sensitivities`` as a study's points do: dCOT*/dv and dCOT*/dtheta
    for every fixed parameter, finite, with the checks beside them."""
    from monoped.parameters import FIXED_PARAMETER_NAMES

    out = tmp_path / "run"
    # on the motion's own grid: the sensitivities are the same code on a refined one
    result = cli("run", str(CONFIG), "--warm-start", str(POINT), "--out", str(out),
                 "--set", "problem.discretization.tolerance=null")
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-2000:]
    assert "re-simulated" in result.stdout and "dCOT*/dv" in result.stdout
    sens = json.loads((out / "result.json").read_text())["sensitivities"]
    assert np.isfinite(sens["velocity"]) and "kkt_residual" in sens["check"]
    assert set(sens["parameters"]) == set(FIXED_PARAMETER_NAMES)
    assert len(FIXED_PARAMETER_NAMES) >= 5
    assert all(np.isfinite(x) for x in sens["parameters"].values())


def test_every_committed_motion_has_step_counts_that_fit_its_grid():
    """Each committed motion.json of results/paper*: a phase's step counts are one count or
    one per interval of its grid (a refinement that rejected its last round once wrote that
    round's counts beside the kept grid, and a start from it failed)."""
    motions = sorted(ROOT.glob("results/paper*/*/v*/motion.json"))
    assert len(motions) > 100
    bad = []
    for path in motions:
        doc = json.loads(path.read_text())
        intervals = doc.get("intervals")
        if intervals is None:          # a motion committed before grids were recorded
            continue
        for phase, steps in zip(PHASES, doc["n_steps"], strict=True):
            if isinstance(steps, list) and len(steps) != intervals[phase]:
                bad.append(f"{path}: {phase} {len(steps)} counts, {intervals[phase]} intervals")
    assert bad == []

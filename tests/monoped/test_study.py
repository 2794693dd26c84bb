"""The study machinery (monoped/study.py).

* A real CI slice (2 configurations x 1 cost x 2 speeds, 4/6/4 intervals, one start):
  killed with SIGKILL after its first finished point, the same command resumes: finished
  points are not solved again (their attempt logs are unchanged), every problem ends with
  exactly one row in index.csv, later speeds are predictor-corrector steps from their
  neighbour, every certified point has its motion.json and sensitivities; the progress
  shows a line for every attempt. `plot` draws the figures and `compare` the table.
* The planning (seeds, sweeps, give-up, other costs, basin passes, resume) against a
  stand-in of `solve_task` that decides each start's outcome from the task alone.
"""

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from monoped.config import config_from_dict, config_to_dict
from monoped.continuation import origin_label

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = Path(sys.executable).with_name("monoped-opt")


def command(*args):
    base = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "monoped.cli"]
    return [*base, *args]


def fake_result(root, configuration, cost, v, certified, cot=None, costs=None,
                solution=None):
    """A stand-in solver's result.json for one point (certified or not; ``costs``: its
    motion costed with each cost; ``solution``: what the stand-in reads of it); its
    folder."""
    from monoped.study import point_dir

    folder = point_dir(root, configuration, cost, v)
    folder.mkdir(parents=True, exist_ok=True)
    hip, leg = configuration.split("/")
    (folder / "result.json").write_text(json.dumps({
        "configuration": {"hip": hip, "leg": leg}, "cost": cost, "velocity": v,
        "status": "Solve_Succeeded" if certified else "Infeasible_Problem_Detected",
        "certified": certified, "cot": cot if certified else None, "solution": solution or {},
        "costs": costs or {}}))
    return folder


def committed_motion(root, configuration, cost, v, cot, basin, discretization=None):
    """A committed motion.json alone in a point folder (a clean clone's); ``basin``: what
    the stand-in reads of it; ``discretization``: its grid refinement's record."""
    from monoped.study import point_dir

    folder = point_dir(root, configuration, cost, v)
    folder.mkdir(parents=True, exist_ok=True)
    hip, leg = configuration.split("/")
    phases = ("descent", "stance", "ascent")
    (folder / "motion.json").write_text(json.dumps({         # the shapes the reader checks
        "configuration": {"hip": hip, "leg": leg}, "cost": cost, "velocity": v,
        "coordinates": ["x", "y"], "initial_state": [0.0, 1.0, 0.5, 0.0],
        "controls": {ph: {"times": [0.0, 0.3], "values": [[0.0, 0.0], [0.0, 0.0]]}
                     for ph in phases},
        "parameters": {}, "phase_durations": dict.fromkeys(phases, 0.3), "cot": cot,
        "sensitivities": None, "basin": basin,
        **({} if discretization is None else {
            "discretization": discretization, "discretization_error": discretization["error"],
            "intervals": {"descent": 24, "stance": 36, "ascent": 24}})}))
    return folder


def basin_of(donor):
    """The stand-in's basin of a start: a result's solution's, or a committed motion's."""
    return (donor.get("solution") or donor)["basin"]


def warm_last_stage():
    """The default homotopy with its last stage warm: the study machinery, not the
    optimum, is under test here (a restart doubles the time of a solve;
    test_stride_solve.py solves with the default stages)."""
    stages = config_to_dict(config_from_dict({}))["solver"]["homotopy"]
    stages[-1]["restart"] = False
    return stages


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    folder = tmp_path_factory.mktemp("study")
    out = folder / "out"
    cfg = folder / "study.yaml"
    cfg.write_text(yaml.safe_dump({
        # the grid refinement has its own test (its phase after the sweeps, with a
        # stand-in): here the sweeps and the resume
        "problem": {"intervals": {"descent": 4, "stance": 6, "ascent": 4},
                    "discretization": {"tolerance": None}},
        "solver": {"starts": [{"flight_time": 0.6, "k_alpha": 0.01}],
                   "homotopy": warm_last_stage()},
        # 0.975: PEA/PEA's step from 1.025 to 0.925 on this grid failed warm, its half
        # step and the retry from it too (80 s), then converged cold: the machinery
        # wants a step that works
        "study": {"velocities": [0.975, 1.025], "configurations": ["PEA/SEA", "PEA/PEA"],
                  "costs": ["positive_motor_work"], "output": str(out), "workers": 2,
                  # the basin passes have their own tests (a stand-in solver)
                  "neighbour_passes": 0},
    }))
    first = subprocess.Popen(command("study", str(cfg)), cwd=ROOT, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 600
    while time.time() < deadline and not list(out.glob("*/*/result.json")):
        time.sleep(0.5)
    os.killpg(first.pid, signal.SIGKILL)
    first.wait()
    killed = {p.parent: json.loads((p.parent / "attempts.json").read_text())
              for p in out.glob("*/*/result.json")}
    done = subprocess.run(command("study", str(cfg)), cwd=ROOT, capture_output=True,
                          text=True, timeout=1200)
    return out, killed, done


def test_a_killed_study_resumes_without_solving_finished_points_again(study):
    """A study killed with SIGKILL resumes: finished points not redone, one row each, motions and
    sensitivities written."""
    out, killed, done = study
    assert killed, "the first run finished no point before it was killed"
    assert done.returncode in (0, 4), done.stderr
    for folder, attempts in killed.items():
        assert json.loads((folder / "attempts.json").read_text()) == attempts
    with (out / "index.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    keys = [(r["configuration"], r["cost"], float(r["velocity"])) for r in rows]
    assert len(keys) == len(set(keys)) == 4
    certified = [r for r in rows if r["certified"] == "1"]
    assert certified, [r["reason"] for r in rows]
    for r in certified:
        assert float(r["energy_balance_residual"]) <= 1e-5
        assert float(r["resimulation_max_error"]) <= 1e-6
    warm = [r for r in rows if r["start"].startswith("warm from")]
    assert warm, [r["start"] for r in rows]
    from monoped.study import MOTION_KEYS, point_dir

    for r in certified:
        folder = point_dir(out, r["configuration"], r["cost"], float(r["velocity"]))
        motion = json.loads((folder / "motion.json").read_text())
        assert tuple(motion) == MOTION_KEYS
        sens = motion["sensitivities"]
        assert np.isfinite(sens["velocity"]) and float(r["dcot_dv"]) == sens["velocity"]
        assert np.isfinite(sens["parameters"]["m1"]), sens
    assert json.loads((out / "summary.json").read_text())["problems"] == 4
    # the progress names every attempt of the resume: chain, speed, start, outcome, time
    for folder in out.glob("*/*/"):
        resumed = json.loads((folder / "attempts.json").read_text())[
            len(killed.get(folder, [])):]
        for record in resumed:
            assert f"v = {float(folder.name[1:]):g} ({record['label']}): " in done.stdout, \
                done.stdout


def test_plot_and_compare_a_study(study):
    """plot draws a study's three figures (PNG, PDF) and compare its table with the paper's gaps."""
    out, _, _ = study
    plot = subprocess.run(command("plot", str(out)), cwd=ROOT, capture_output=True, text=True,
                          timeout=300)
    assert plot.returncode == 0, plot.stderr
    for name in ("fig2_cot", "fig3_losses", "morphology"):
        assert (out / f"{name}.png").stat().st_size > 0 and (out / f"{name}.pdf").exists()
    comp = subprocess.run(command("compare", str(out)), cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert comp.returncode == 0, comp.stderr
    text = (out / "comparison.md").read_text()
    # both configurations are certified at 1.025 (first test), so the paper's gap is ours too
    gap = next(line for line in text.splitlines()
               if line.startswith("| PEA/PEA vs PEA/SEA, positive motor work, v = 1.025"))
    assert gap.split("|")[3].strip().endswith("%"), gap
    assert "| PEA/SEA | positive motor work: 1.025;" in text


def test_a_study_runs_on_a_local_dask_cluster(tmp_path):
    """The executor is pluggable: on a Dask distributed cluster (workers in their own
    processes, handed plain data, their results travelling back to this client, which
    alone writes the folder) a two-speed study solves its seed and its step."""
    distributed = pytest.importorskip("distributed")
    from monoped.config import config_from_dict
    from monoped.study import run_study

    out = tmp_path / "dask"
    config = config_from_dict({
        "problem": {"intervals": {"descent": 4, "stance": 6, "ascent": 4},
                    "discretization": {"tolerance": None}},
        "solver": {"starts": [{"flight_time": 0.6, "k_alpha": 0.01}],
                   "homotopy": warm_last_stage()},
        "study": {"velocities": [0.925, 1.025], "configurations": ["PEA/SEA"],
                  "costs": ["positive_motor_work"], "output": str(out),
                  "neighbour_passes": 0},
    })
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True) as cl, \
            distributed.Client(cl) as client:
        summary = run_study(config, executor=client)
    assert summary["problems"] == 2
    with (out / "index.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 and {r["configuration"] for r in rows} == {"PEA/SEA"}
    assert any(r["start"].startswith("warm from v = 1.025") for r in rows), rows
    timing = json.loads((out / "timing.json").read_text())
    assert [t["kind"] for t in timing["tasks"]][:2] == ["seed", "step"]


def stand_in(outcome, calls):
    """A stand-in of `monoped.continuation.solve_task`: tries the task's starts in its
    order (committed motion, donor, alternates, built-in guess; stopping at the first
    certified one) with
    ``outcome(v, label, donor) -> (certified, cot, basin[, converged])`` (an uncertified
    start converged with ``converged`` true, else infeasible), each call logged."""
    from monoped.solve import lower_basin, report_rank

    def solve_task(task):
        v, attempts, best = task["velocity"], [], None
        if task.get("refine") is not None:
            # a grid refinement: the point's optimum 1 % lower, with its record
            calls.append((task["cost"], v, "refine"))
            hip, leg = task["configuration"].split("/")
            doc = {"configuration": {"hip": hip, "leg": leg}, "cost": task["cost"],
                   "velocity": v, "certified": True, "cot": 0.99 * task["refine"]["cot"],
                   "status": "Solve_Succeeded", "success": True, "start": "refine",
                   "solution": task["refine"].get("solution") or
                   {"basin": task["refine"].get("basin")}, "discretization_error": 1e-4,
                   "discretization": {"rounds": [{"value": task["refine"]["cot"],
                                                  "accepted": True}],
                                      "error": 1e-4, "converged": True,
                                      "reason": "stand-in", "kept": 0,
                                      "confirmation": "bisected grid"},
                   "intervals": {"descent": 24, "stance": 36, "ascent": 24}}
            return {"attempts": [{"label": origin_label(task["refine_origin"]),
                                  "origin": task["refine_origin"], "certified": True,
                                  "cot": doc["cot"], "status": doc["status"],
                                  "seconds": 1.0, "reasons": []}],
                    "best": {"result": doc, "trajectory": None}}
        starts = ([tuple(task["committed"])] if task.get("committed") else []) + \
            ([(task["donor_origin"], task["donor"])] if task.get("donor") else []) + \
            [tuple(a) for a in task.get("alternates", [])]
        if task.get("cold"):
            starts.append((task.get("cold_origin", {"kind": "cold"}), None))
        for origin, donor in starts:
            label = origin_label(origin)
            calls.append((task["cost"], v, label))
            ok, cot, basin, *converged = outcome(v, label, donor)
            converged = ok or bool(converged and converged[0])
            hip, leg = task["configuration"].split("/")
            doc = {"configuration": {"hip": hip, "leg": leg}, "cost": task["cost"],
                   "velocity": v, "certified": ok, "cot": cot if converged else None,
                   "status": "Solve_Succeeded" if converged else "Infeasible_Problem_Detected",
                   "success": converged,
                   "start": label, "origin": origin, "solution": {"basin": basin}}
            attempts.append({"label": label, "origin": origin, "certified": ok,
                             "cot": doc["cot"],
                             "status": doc["status"], "seconds": 1.0,
                             "reasons": [] if ok else ["stand-in failure"]})
            if best is None or report_rank(doc) < report_rank(best):
                best = doc
            if ok:
                break
        # as solve_task: nothing that would not replace the point's result so far (an
        # unconverged start leaves no result.json)
        if not lower_basin(report_rank(best), tuple(task.get("incumbent") or
                                                    (True, math.inf))):
            return {"attempts": attempts, "best": None}
        return {"attempts": attempts, "best": {"result": best, "trajectory": None}}

    return solve_task


def run_stand_in(tmp_path, monkeypatch, outcome, study, lines=None, refine=None):
    """A study through `run_study` in this process with the stand-in; its calls (the
    grids refined after the sweeps and basins only with a ``refine`` tolerance)."""
    import monoped.study as st

    calls = []
    monkeypatch.setattr(st, "solve_task", stand_in(outcome, calls))
    monkeypatch.setattr(st, "warm_up", lambda config, log=None: 0.0)
    cfg = config_from_dict({"study": {"configurations": ["PEA/SEA"],
                                      "costs": ["positive_motor_work"],
                                      "output": str(tmp_path), **study},
                            "problem": {"discretization": {"tolerance": refine}}})
    summary = st.run_study(cfg, progress=(lines.append if lines is not None else None),
                           executor=st.InlineExecutor())
    return calls, summary


def cot_of(root, v, cost="positive_motor_work"):
    from monoped.pointfiles import load_result
    from monoped.study import point_dir

    doc = load_result(point_dir(root, "PEA/SEA", cost, v))
    return None if doc is None else doc["cot"]


def test_segments_split_the_grid_halfway_between_seeds():
    """Each seed sweeps up and down to halfway to the next seed; every index once."""
    from monoped.study import segments

    vs = [0.1 * i for i in range(10)]
    got = segments(vs, [0.0, 0.52, 0.9])
    assert got == [(0, [1, 2], []), (5, [6, 7], [4, 3]), (9, [], [8])]
    assert sorted([i for s, up, down in got for i in (s, *up, *down)]) == list(range(10))
    assert segments(vs, [0.33, 0.31]) == [(3, [4, 5, 6, 7, 8, 9], [2, 1, 0])]


def test_a_chain_starts_at_start_velocity_and_sweeps_up_then_down(tmp_path, monkeypatch):
    """The seed from the built-in guess, then each speed a step from the last certified
    one, up and down; with one basin the neighbour passes add nothing; the client writes
    each result, its motion and one index row."""
    calls, summary = run_stand_in(tmp_path, monkeypatch, lambda v, lab, d: (True, 0.2, "a"),
                                  {"velocities": [0.1, 0.2, 0.3, 0.4, 0.5],
                                   "start_velocity": 0.33})
    labels = [(v, lab) for _, v, lab in calls]
    assert labels[0] == (0.3, "built-in guess")
    assert sorted(labels[1:]) == [(0.1, "warm from v = 0.2 (COT 0.2)"),
                                  (0.2, "warm from v = 0.3 (COT 0.2)"),
                                  (0.4, "warm from v = 0.3 (COT 0.2)"),
                                  (0.5, "warm from v = 0.4 (COT 0.2)")]
    assert summary["certified"] == 5 and summary["basins"]["starts"] == 0
    from monoped.study import point_dir

    folder = point_dir(tmp_path, "PEA/SEA", "positive_motor_work", 0.4)
    assert json.loads((folder / "motion.json").read_text())["cot"] == 0.2
    timing = json.loads((tmp_path / "timing.json").read_text())
    assert timing["launches"] == 1 and timing["finished"] and len(timing["tasks"]) == 5
    after = {tuple(t["point"])[2]: t["after"] for t in timing["tasks"]}
    ids = {tuple(t["point"])[2]: t["id"] for t in timing["tasks"]}
    assert after[0.3] is None and after[0.5] == ids[0.4] and after[0.2] == ids[0.3]


def test_a_sweep_gives_up_after_failures_in_a_row(tmp_path, monkeypatch):
    """Certified only at 0.2 and 0.3: the failure at 0.1, below the chain's reach from
    the seed 0.1, does not count; after `give_up_after` = 2 failed speeds past the first
    certified one the sweep stops, and the rest are reported, never dropped; a speed
    after one that failed from the built-in guess too gets no cold retry."""
    calls, _ = run_stand_in(tmp_path, monkeypatch,
                            lambda v, lab, d: (0.15 < v < 0.35, 0.2, "a"),
                            {"velocities": [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7],
                             "give_up_after": 2, "start_velocity": None})
    assert sorted({v for _, v, _ in calls}) == [0.1, 0.2, 0.3, 0.4, 0.5]
    # 0.4 failed from the built-in guess too: 0.5, most likely past the chain's reach as
    # well, gets the warm start only
    assert [lab for _, v, lab in calls if v == 0.4] == ["warm from v = 0.3 (COT 0.2)",
                                                        "retry: built-in guess"]
    assert [lab for _, v, lab in calls if v == 0.5] == ["warm from v = 0.3 (COT 0.2)"]
    import monoped.study as st

    rows = {float(r["velocity"]): r for r in st.read_index(tmp_path)}
    for v in (0.6, 0.7):
        assert rows[v]["status"] == "not solved"
        assert "2 speeds before failed in a row" in rows[v]["reason"]
    assert "neighbour pass: warm from v = 0.2 (COT 0.2)" in \
        [lab for _, v, lab in calls if v == 0.1]


def test_after_a_failed_seed_the_basin_passes_not_cold_solves_carry_the_chain(
        tmp_path, monkeypatch):
    """The seed (0.3) fails every start; the sweep down certifies 0.2 from the built-in
    guess. The sweep up has no donor: once the sweep down has a certified point its
    failures count, so it gives up after `give_up_after` (2) cold failures instead of a
    cold solve at every speed to the grid's end; the basin passes then carry 0.2's
    optimum up through 0.5, as far as a warm start reaches."""
    def outcome(v, label, donor):
        warm = label.startswith("neighbour pass")
        return v < 0.25 or (warm and v < 0.55), 0.2, "a"

    calls, summary = run_stand_in(tmp_path, monkeypatch, outcome,
                                  {"velocities": [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8],
                                   "start_velocity": 0.3, "give_up_after": 2})
    cold = sorted(v for _, v, lab in calls if lab == "built-in guess")
    assert cold == [0.2, 0.3, 0.4, 0.5, 0.6], calls
    for v in (0.3, 0.4, 0.5):
        assert cot_of(tmp_path, v) == 0.2
    assert summary["certified"] == 5


def test_a_converged_seed_whose_certificate_failed_still_starts_its_chain(tmp_path,
                                                                          monkeypatch):
    """The seed converges but is not certified: the sweeps start warm from it (each
    step's own certificate decides), not from the built-in guess at every speed."""
    calls, summary = run_stand_in(
        tmp_path, monkeypatch,
        lambda v, lab, d: (abs(v - 0.3) > 1e-9, 0.25 if abs(v - 0.3) < 1e-9 else 0.2, "a",
                           True),
        {"velocities": [0.2, 0.3, 0.4], "start_velocity": 0.3, "neighbour_passes": 0})
    first = {v: lab for _, v, lab in reversed(calls)}
    assert first[0.4] == first[0.2] == "warm from v = 0.3 (COT 0.25)", calls
    assert not any("built-in" in lab for _, v, lab in calls if v != 0.3)
    assert summary["certified"] == 2


def test_basin_passes_carry_a_lower_basin_along_the_chain(tmp_path, monkeypatch):
    """Two basins: the sweep from 0.3 follows the high one (COT 2 v) until it ends at
    0.5, where the built-in guess finds the low one (COT v). The passes carry the low
    basin down the chain, each donor optimum tried once; the summary counts the points
    improved; a resume solves nothing again."""
    def outcome(v, label, donor):
        basin = donor["solution"]["basin"] if donor else ("low" if v == 0.5 else "high")
        return not (basin == "high" and v == 0.5), v if basin == "low" else 2 * v, basin

    vs = [0.1, 0.2, 0.3, 0.4, 0.5]
    study = {"velocities": vs, "start_velocity": 0.3}
    calls, summary = run_stand_in(tmp_path, monkeypatch, outcome, study)
    for v in vs:
        assert cot_of(tmp_path, v) == pytest.approx(v)
    assert ("positive_motor_work", 0.4, "neighbour pass: warm from v = 0.5 (COT 0.5)") in calls
    assert len(calls) == len(set(calls))
    assert summary["basins"]["improved"] == 4
    assert summary["basins"]["largest_gain_percent"] == pytest.approx(50.0)
    again, _ = run_stand_in(tmp_path, monkeypatch, outcome, study)
    assert again == []
    assert json.loads((tmp_path / "timing.json").read_text())["launches"] == 2


def test_a_spike_gets_warm_starts_from_its_neighbours_without_passes(tmp_path, monkeypatch):
    """With no neighbour passes asked for, only a point at over 1.25x both neighbours'
    COT (another local optimum) is started from the neighbour it was not tried from."""
    def outcome(v, label, donor):
        return True, 0.4 if (v == 0.3 and not label.startswith("neighbour")) else 0.2, "a"

    calls, _ = run_stand_in(tmp_path, monkeypatch, outcome,
                            {"velocities": [0.1, 0.2, 0.3, 0.4, 0.5], "start_velocity": None,
                             "neighbour_passes": 0})
    assert [lab for _, v, lab in calls if v == 0.3] == [
        "warm from v = 0.2 (COT 0.2)", "neighbour pass: warm from v = 0.4 (COT 0.2)"]
    assert cot_of(tmp_path, 0.3) == 0.2
    assert all(not lab.startswith("neighbour") for _, v, lab in calls if v != 0.3)


def test_a_failed_step_tries_another_costs_solution_before_the_built_in_guess(
        tmp_path, monkeypatch):
    """The constraints do not depend on the cost: where the step from the neighbour
    fails, the point starts from another cost's certified optimum at its speed (one left
    by an earlier launch too) before the multi-start homotopy."""
    fake_result(tmp_path, "PEA/SEA", "electrical_losses", 0.6, True, 0.05)

    def outcome(v, label, donor):
        return label == "built-in guess" or label.startswith("from the electrical"), 0.1, "a"

    calls, summary = run_stand_in(tmp_path, monkeypatch, outcome,
                                  {"velocities": [0.5, 0.6], "start_velocity": 0.5,
                                   "neighbour_passes": 0})
    assert calls == [("positive_motor_work", 0.5, "built-in guess"),
                     ("positive_motor_work", 0.6, "warm from v = 0.5 (COT 0.1)"),
                     ("positive_motor_work", 0.6,
                      "from the electrical_losses solution at this speed (COT 0.05)")]
    assert summary["certified"] == 2


def test_basin_passes_start_each_point_from_the_other_costs_at_its_speed(tmp_path,
                                                                        monkeypatch):
    """Another cost's optimum at the same speed is a neighbour too (its motion is
    feasible here): a point whose own chain found only a high optimum gets the lower one
    it leads to; a donor whose motion costs more than `cross_cost_within` above the
    point's COT (with the point's cost) is not tried, and counted."""
    fake_result(tmp_path, "PEA/SEA", "electrical_losses", 0.5, True, 0.05,
                costs={"positive_motor_work": 0.32})
    fake_result(tmp_path, "PEA/SEA", "positive_electrical_work", 0.5, True, 0.4,
                costs={"positive_motor_work": 0.9})

    def outcome(v, label, donor):
        return True, 0.1 if label.startswith("from the electrical") else 0.3, "a"

    calls, summary = run_stand_in(tmp_path, monkeypatch, outcome,
                                  {"velocities": [0.5], "start_velocity": 0.5})
    assert calls == [("positive_motor_work", 0.5, "built-in guess"),
                     ("positive_motor_work", 0.5,
                      "from the electrical_losses solution at this speed (COT 0.05)")]
    assert cot_of(tmp_path, 0.5) == 0.1 and summary["basins"]["improved"] == 1
    assert summary["basins"]["cross_cost_not_promising"] >= 1


def test_basin_passes_start_each_point_from_another_studys_optimum(tmp_path, monkeypatch):
    """``study.basin_from``: another study's certified optimum at the same point (a
    variant's base, another model) is one more start. The sweep follows the high basin
    (COT 2 v); the other study's optimum at 0.3 leads to the low one (COT v), which the
    passes carry along the chain; a point whose optimum there is uncertified, or has
    neither a solution nor a motion.json, gets no such start."""
    def outcome(v, label, donor):
        basin = donor["solution"]["basin"] if donor else "high"
        return True, v if basin == "low" else 2 * v, basin

    base, out = tmp_path / "base", tmp_path / "out"
    fake_result(base, "PEA/SEA", "positive_motor_work", 0.3, True, 0.05,
                solution={"basin": "low"})
    fake_result(base, "PEA/SEA", "positive_motor_work", 0.2, False)
    fake_result(base, "PEA/SEA", "positive_motor_work", 0.4, True, 0.05)
    lines: list[str] = []
    calls, summary = run_stand_in(tmp_path, monkeypatch, outcome,
                                  {"velocities": [0.2, 0.3, 0.4], "start_velocity": 0.2,
                                   "output": str(out), "basin_from": [str(base)]}, lines)
    assert f"basin starts from {base}: its certified optimum at 1 of 3 points" in lines
    assert [lab for _, v, lab in calls if v == 0.3][:2] == [
        "warm from v = 0.2 (COT 0.4)", f"from {base} (COT 0.05)"]
    assert len(calls) == len(set(calls))
    assert not any(lab.startswith("from ") for _, v, lab in calls if v != 0.3)
    for v in (0.2, 0.3, 0.4):
        assert cot_of(out, v) == pytest.approx(v)
    assert summary["basins"]["improved"] == 3


def test_a_clean_clones_study_starts_each_point_from_its_committed_motion(tmp_path,
                                                                         monkeypatch):
    """A study folder of committed motion.json files only (a clean clone): each point is
    started from its own motion first (the seed too, whose built-in guess is then not
    needed), a new speed from its neighbour; every point gets its result.json, and a
    second launch solves nothing."""
    from monoped.motion import is_motion

    for v in (0.1, 0.2, 0.3):
        committed_motion(tmp_path, "PEA/SEA", "positive_motor_work", v, v, "low")

    def outcome(v, label, donor):
        if donor is not None and is_motion(donor):
            assert label == f"its committed motion.json (COT {donor['cot']:.6g})"
        basin = basin_of(donor) if donor else "high"
        return True, v if basin == "low" else 2 * v, basin

    study = {"velocities": [0.1, 0.2, 0.3, 0.4], "start_velocity": 0.2}
    calls, summary = run_stand_in(tmp_path, monkeypatch, outcome, study)
    first = {}
    for _, v, lab in calls:
        first.setdefault(v, lab)
    for v in (0.1, 0.2, 0.3):
        assert first[v] == f"its committed motion.json (COT {v:g})", calls
        assert cot_of(tmp_path, v) == pytest.approx(v)
    assert first[0.4] == "warm from v = 0.3 (COT 0.3)"
    assert not any(lab == "built-in guess" for _, _, lab in calls)
    assert summary["certified"] == 4
    again, _ = run_stand_in(tmp_path, monkeypatch, outcome, study)
    assert again == []


def test_a_clean_clones_refined_study_resumes_its_refinement_not_its_sweeps(tmp_path,
                                                                            monkeypatch):
    """A clean clone's folder of refined motion.json files (grids converged, one stop not
    confirmed) resumed with ``study.refine_unconverged``: the committed optima are the
    points' optima (no re-solve on the starting grid, no basin start), a point without
    one is solved from its neighbour's motion, and only the unconfirmed point is refined
    again, from its own motion with its record handed on; a second launch does nothing."""
    import monoped.study as st
    from monoped.motion import is_motion

    def record(v, confirmed):
        # the rounds' first value is the coarse COT a warm start's origin names
        return {"rounds": [{"value": v, "accepted": True}], "error": 1e-4,
                "converged": True, "reason": "", "kept": 0,
                "confirmation": "bisected grid" if confirmed else None}

    for v in (0.1, 0.2):
        committed_motion(tmp_path, "PEA/SEA", "positive_motor_work", v, v, "low",
                         record(v, confirmed=v == 0.1))
    refined = []
    real = stand_in(lambda v, label, donor: (True, v, basin_of(donor) if donor else "high"),
                    calls := [])

    def spy(task):
        if task.get("refine") is not None:
            refined.append((task["velocity"], is_motion(task["refine"]),
                            task["refine"].get("discretization")))
        return real(task)

    monkeypatch.setattr(st, "solve_task", spy)
    monkeypatch.setattr(st, "warm_up", lambda config, log=None: 0.0)
    cfg = config_from_dict({"study": {"configurations": ["PEA/SEA"],
                                      "costs": ["positive_motor_work"],
                                      "velocities": [0.1, 0.2, 0.3], "start_velocity": 0.2,
                                      "refine_unconverged": True, "output": str(tmp_path)},
                            "problem": {"discretization": {"tolerance": 1e-3,
                                                           "confirm": True}}})
    st.run_study(cfg, executor=st.InlineExecutor())
    assert [c for c in calls if c[2] != "refine"] == [
        ("positive_motor_work", 0.3, "warm from v = 0.2 (COT 0.2)")], calls
    assert refined[0] == (0.2, True, record(0.2, confirmed=False)) and \
        [v for v, *_ in refined] == [0.2, 0.3]
    rows = {float(r["velocity"]): r for r in csv.DictReader((tmp_path / "index.csv").open())}
    assert rows[0.1]["intervals"] == "24/36/24" and float(rows[0.1]["cot"]) == 0.1
    assert float(rows[0.2]["cot"]) == pytest.approx(0.198)
    calls.clear()
    st.run_study(cfg, executor=st.InlineExecutor())
    assert calls == []


def test_an_optimum_failing_only_between_the_nodes_is_refined_too(tmp_path, monkeypatch):
    """A converged optimum whose certificate failed only where more nodes help (a path
    constraint between the samples) goes to the refinement phase beside the certified
    ones, and its refined, certified optimum replaces it; one that failed elsewhere (the
    energy balance) does not."""
    import monoped.study as st

    def outcome(v, label, donor):
        return v < 0.3, 1.0 + v, "a", True      # 0.3 and 0.4 converged, not certified

    real = stand_in(outcome, calls := [])

    def solve_task(task):
        out = real(task)
        doc = (out.get("best") or {}).get("result")
        if doc is not None and task.get("refine") is None and not doc["certified"]:
            failed = "path_constraints" if task["velocity"] == 0.3 else "energy_balance"
            doc["certificate"] = {"checks": {"node_states": {"passed": True},
                                             failed: {"passed": False}}}
        return out

    monkeypatch.setattr(st, "solve_task", solve_task)
    monkeypatch.setattr(st, "warm_up", lambda config, log=None: 0.0)
    cfg = config_from_dict({"study": {"configurations": ["PEA/SEA"],
                                      "costs": ["positive_motor_work"],
                                      "velocities": [0.1, 0.2, 0.3, 0.4],
                                      "start_velocity": 0.1, "output": str(tmp_path)},
                            "problem": {"discretization": {"tolerance": 1e-3}}})
    st.run_study(cfg, executor=st.InlineExecutor())
    assert sorted(v for _, v, label in calls if label == "refine") == [0.1, 0.2, 0.3]
    rows = {float(r["velocity"]): r for r in csv.DictReader((tmp_path / "index.csv").open())}
    assert rows[0.3]["certified"] == "1" and rows[0.3]["intervals"] == "24/36/24"
    assert rows[0.4]["certified"] == "0"


def test_a_refinement_not_kept_is_not_tried_again_from_the_same_optimum(tmp_path,
                                                                        monkeypatch):
    """A point whose refinement landed higher than its optimum (not kept) is not refined
    again by a resume from the same optimum, though its grid is unconverged; with
    ``study.retry_failed`` it is."""
    import monoped.study as st

    real = stand_in(lambda v, label, donor: (True, 1.0 + v, "a"), calls := [])

    def higher(task):
        out = real(task)
        if task.get("refine") is not None:
            doc = out["best"]["result"]
            doc["cot"] = 1.01 * task["refine"]["cot"]       # above the optimum it came from
            doc["discretization"]["confirmation"] = None
        return out

    monkeypatch.setattr(st, "solve_task", higher)
    monkeypatch.setattr(st, "warm_up", lambda config, log=None: 0.0)
    study = {"configurations": ["PEA/SEA"], "costs": ["positive_motor_work"],
             "velocities": [0.1], "output": str(tmp_path), "refine_unconverged": True}
    problem = {"discretization": {"tolerance": 1e-3, "confirm": True}}
    cfg = config_from_dict({"study": study, "problem": problem})
    path = st.point_dir(tmp_path, "PEA/SEA", "positive_motor_work", 0.1) / "result.json"
    st.run_study(cfg, executor=st.InlineExecutor())
    # the first refinement is of an unrefined optimum: kept (a refined record), unconfirmed
    doc = json.loads(path.read_text())
    assert doc["discretization"]["confirmation"] is None
    calls.clear()
    st.run_study(cfg, executor=st.InlineExecutor())       # refined again: lands higher
    assert [c[2] for c in calls] == ["refine"]
    assert json.loads(path.read_text())["cot"] == doc["cot"]
    calls.clear()
    lines: list[str] = []
    st.run_study(cfg, progress=lines.append, executor=st.InlineExecutor())
    assert calls == [] and any("not refined again" in line for line in lines)
    again = config_from_dict({"study": {**study, "retry_failed": True}, "problem": problem})
    st.run_study(again, executor=st.InlineExecutor())
    assert [c[2] for c in calls] == ["refine"]


def test_an_unrefined_motion_that_fails_again_is_no_certified_row(tmp_path, monkeypatch):
    """In a study that refines grids, a point whose committed motion.json is unrefined (an
    older optimum, not the study's) and whose every start now fails has no certified row
    in index.csv: the motion was a start, not its result."""
    committed_motion(tmp_path, "PEA/SEA", "positive_motor_work", 0.1, 0.1, "low")
    run_stand_in(tmp_path, monkeypatch, lambda v, label, donor: (False, None, "a"),
                 {"velocities": [0.1]}, refine=1e-3)
    rows = list(csv.DictReader((tmp_path / "index.csv").open()))
    assert [r["certified"] for r in rows] == ["0"] and rows[0]["status"] == "not solved"


def test_basin_passes_start_from_another_studys_committed_motion(tmp_path, monkeypatch):
    """``study.basin_from`` a folder of motion.json files only (a clean clone's
    results/paper): its optimum at a point is a start there (the motion itself, for the
    task to re-simulate), and it leads the chain to the lower basin."""
    from monoped.motion import is_motion

    base, out = tmp_path / "base", tmp_path / "out"
    committed_motion(base, "PEA/SEA", "positive_motor_work", 0.3, 0.05, "low")
    donors = {}

    def outcome(v, label, donor):
        donors[(v, label)] = donor
        basin = basin_of(donor) if donor else "high"
        return True, v if basin == "low" else 2 * v, basin

    lines: list[str] = []
    calls, summary = run_stand_in(tmp_path, monkeypatch, outcome,
                                  {"velocities": [0.2, 0.3], "start_velocity": 0.2,
                                   "output": str(out), "basin_from": [str(base)]}, lines)
    assert f"basin starts from {base}: its certified optimum at 1 of 2 points" in lines
    donor = donors[(0.3, f"from {base} (COT 0.05)")]
    assert is_motion(donor) and donor["source"].endswith("motion.json")
    for v in (0.2, 0.3):
        assert cot_of(out, v) == pytest.approx(v)


@pytest.mark.parametrize("failing", [0.1, 0.3])
def test_a_resume_does_not_repeat_the_starts_that_failed_before(tmp_path, monkeypatch,
                                                                failing):
    """A point that failed every start (past the chain's reach: attempts, no result) is
    not solved again by a resume, as a seed (0.1) or as a sweep's step (0.3), unless
    ``retry_failed`` asks for it."""
    def outcome(v, label, donor):
        return abs(v - failing) > 1e-9, 0.2, "a"

    study = {"velocities": [0.1, 0.2, 0.3], "start_velocity": 0.1}
    first, _ = run_stand_in(tmp_path, monkeypatch, outcome, study)
    assert any(abs(v - failing) < 1e-9 for _, v, _ in first)
    again, _ = run_stand_in(tmp_path, monkeypatch, outcome, study)
    assert again == []
    retried, _ = run_stand_in(tmp_path, monkeypatch, outcome,
                              {**study, "retry_failed": True})
    assert {v for _, v, _ in retried} == {failing}


def test_a_resume_reads_where_starts_came_from_not_how_they_were_worded(tmp_path,
                                                                         monkeypatch):
    """Every start's wording reworded between two launches (the labels of the progress
    lines and attempts.json): the resume still knows each start it made, and repeats
    none; the records hold the origin as data beside the words."""
    import monoped.continuation as cont

    def outcome(v, label, donor):
        return v < 0.25, 0.2 + v, "a"          # 0.3 fails every start

    study = {"velocities": [0.1, 0.2, 0.3], "start_velocity": 0.1}
    first, _ = run_stand_in(tmp_path, monkeypatch, outcome, study)
    assert len(first) >= 3
    reworded = lambda origin: "START " + cont.start_key(origin)[::-1]   # noqa: E731
    monkeypatch.setattr(cont, "origin_label", reworded)
    monkeypatch.setitem(globals(), "origin_label", reworded)
    again, _ = run_stand_in(tmp_path, monkeypatch, outcome, study)
    assert again == []
    records = json.loads((point_dir_of(tmp_path, 0.3) / "attempts.json").read_text())
    assert records and all(r["origin"]["kind"] in ("warm", "cold", "cross") for r in records)


def point_dir_of(root, v, cost="positive_motor_work"):
    from monoped.study import point_dir

    return point_dir(root, "PEA/SEA", cost, v)


def test_a_gain_within_the_solvers_tolerance_is_not_a_new_basin(tmp_path, monkeypatch):
    """Two seeds (0.1, 0.4) meet between 0.2 and 0.3, which the passes start from each
    other. A start that lowers a COT by 1e-6 relative reaches the same optimum: it does
    not replace the point's result, is no basin gain and is not handed on."""
    def outcome(v, label, donor):
        return True, 0.2 * (1 - 1e-6) if label.startswith("neighbour") else 0.2, "a"

    calls, summary = run_stand_in(tmp_path, monkeypatch, outcome,
                                  {"velocities": [0.1, 0.2, 0.3, 0.4], "start_velocity": 0.1,
                                   "seed_velocities": [0.4]})
    passes = [(v, lab) for _, v, lab in calls if lab.startswith("neighbour")]
    assert sorted(v for v, _ in passes) == [0.2, 0.3], passes
    assert cot_of(tmp_path, 0.2) == 0.2
    assert summary["basins"]["improved"] == 0


@pytest.mark.parametrize("folder", ["missing", "out"])
def test_basin_from_must_name_another_studys_folder(tmp_path, monkeypatch, folder):
    """A typo'd folder, or the study's own, is a config error naming the key."""
    from monoped.config import ConfigError

    (tmp_path / "out").mkdir()
    with pytest.raises(ConfigError) as err:
        run_stand_in(tmp_path, monkeypatch, lambda v, lab, d: (True, 0.2, "a"),
                     {"velocities": [0.2], "output": str(tmp_path / "out"),
                      "basin_from": [str(tmp_path / folder)]})
    assert err.value.path == "study.basin_from[0]" and folder in str(err.value.got)


def test_a_resume_retries_uncertified_points_only_when_asked(tmp_path, monkeypatch):
    """`study.retry_failed`: a point whose result is not certified is swept again on a
    resume; without it (the default) the sweeps leave every point with a result alone
    (a failing point still gets its neighbours' optima in the basin pass)."""
    fake_result(tmp_path, "PEA/SEA", "positive_motor_work", 0.5, True, 0.2)
    fake_result(tmp_path, "PEA/SEA", "positive_motor_work", 0.6, False)
    for retry, expected in ((False, ["neighbour pass: warm from v = 0.5 (COT 0.2)"]),
                            (True, ["warm from v = 0.5 (COT 0.2)"])):
        calls, _ = run_stand_in(tmp_path, monkeypatch, lambda v, lab, d: (False, 0.2, "a"),
                                {"velocities": [0.5, 0.6], "start_velocity": 0.5,
                                 "retry_failed": retry, "neighbour_passes": 0})
        assert [lab for _, v, lab in calls if v == 0.6][:1] == expected


def test_progress_shows_each_attempt_and_a_count_without_nan(tmp_path, monkeypatch):
    """One line per attempt (chain, speed, start, outcome, seconds), then the count of
    points with a result; a resume whose points are all done never prints `nan`."""
    lines = []
    run_stand_in(tmp_path, monkeypatch, lambda v, lab, d: (v < 0.55, 0.2, "a"),
                 {"velocities": [0.5, 0.6], "start_velocity": 0.5, "neighbour_passes": 0},
                 lines)
    assert "PEA/SEA positive_motor_work v = 0.6 (warm from v = 0.5 (COT 0.2)): "\
        "Infeasible_Problem_Detected (stand-in failure), 1 s" in lines
    assert any(m.startswith("2/2 points") for m in lines)
    lines.clear()
    run_stand_in(tmp_path, monkeypatch, lambda v, lab, d: (True, 0.2, "a"),
                 {"velocities": [0.5, 0.6], "start_velocity": 0.5, "neighbour_passes": 0},
                 lines)
    assert lines and not any("nan" in m for m in lines)


def test_basin_progress_counts_the_basin_starts(tmp_path, monkeypatch):
    """In the basin passes the count line says how many of the starts submitted are done
    (the points left without a result are past the sweeps' reach, no time left there)."""
    lines = []
    _, summary = run_stand_in(
        tmp_path, monkeypatch, lambda v, lab, d: (True, 0.2 if d else 0.3, "a"),
        {"velocities": [0.5, 0.6], "start_velocity": 0.5, "seed_velocities": [0.6]}, lines)
    n = summary["basins"]["starts"]
    basin = [m for m in lines if "basin starts" in m]
    assert n >= 2 and len(basin) == n
    assert basin[-1].endswith(f"basin starts: {n} of {n} done")
    assert not any("left in the sweeps" in m for m in basin)


def test_a_launch_on_some_chains_keeps_the_other_rows_of_the_index(tmp_path):
    """index.csv is rewritten at the end of a launch; a launch restricted to one chain
    keeps the other chain's rows, and re-reads its own from the point folders."""
    from monoped import study as st

    def solved(configuration, v, cot):
        fake_result(tmp_path, configuration, "positive_motor_work", v, True, cot)

    both = [("PEA/SEA", "positive_motor_work", [0.5, 0.6]),
            ("SEA/SEA", "positive_motor_work", [0.5, 0.6])]
    solved("PEA/SEA", 0.5, 0.2)
    solved("SEA/SEA", 0.5, 0.3)
    st.write_index(tmp_path, both)
    solved("SEA/SEA", 0.6, 0.4)                   # solved by the launch on SEA/SEA alone
    rows = st.write_index(tmp_path, both[1:])
    got = {(r["configuration"], float(r["velocity"])): (r["status"], r["cot"])
           for r in st.read_index(tmp_path)}
    assert len(rows) == 4 and len(got) == 4
    assert got[("PEA/SEA", 0.5)] == ("Solve_Succeeded", "0.2")
    assert got[("PEA/SEA", 0.6)][0] == "not solved"
    assert got[("SEA/SEA", 0.6)] == ("Solve_Succeeded", "0.4")


def test_each_certified_point_gets_its_grid_refined_after_the_basins(tmp_path, monkeypatch):
    """With problem.discretization.tolerance, the sweeps and basin passes run on the
    starting grid (their tasks' config has no refinement) and every certified point is
    then refined once (a task of kind "refine" from its own optimum, after every basin
    start), its result replaced with the refined one and index.csv carrying the grid and
    the estimate; a resume refines nothing again."""
    import monoped.study as st

    seen = []
    real = stand_in(lambda v, label, donor: (v < 1.2, 1.0 + v, "a"), [])

    def spy(task):
        seen.append((task.get("refine") is not None,
                     task["config"]["problem"]["discretization"]["tolerance"]))
        return real(task)

    monkeypatch.setattr(st, "solve_task", spy)
    monkeypatch.setattr(st, "warm_up", lambda config, log=None: 0.0)
    cfg = config_from_dict({"study": {"configurations": ["PEA/SEA"],
                                      "costs": ["positive_motor_work"],
                                      "velocities": [0.925, 1.025, 1.125, 1.225],
                                      "output": str(tmp_path)},
                            "problem": {"discretization": {"tolerance": 1e-3}}})
    st.run_study(cfg, executor=st.InlineExecutor())
    kinds = [t["kind"] for t in json.loads((tmp_path / "timing.json").read_text())["tasks"]]
    first = kinds.index("refine")
    assert kinds[first:] == ["refine"] * 3 and "refine" not in kinds[:first]
    assert all(tol is None for ref, tol in seen if not ref)
    assert all(tol == 1e-3 for ref, tol in seen if ref) and sum(r for r, _ in seen) == 3
    rows = {float(r["velocity"]): r for r in csv.DictReader((tmp_path / "index.csv").open())}
    for v in (0.925, 1.025, 1.125):
        assert float(rows[v]["cot"]) == pytest.approx(0.99 * (1.0 + v))
        assert rows[v]["intervals"] == "24/36/24"
        assert float(rows[v]["discretization_error"]) == pytest.approx(1e-4)
    assert rows[1.225]["certified"] == "0" and rows[1.225]["intervals"] == ""
    seen.clear()
    st.run_study(cfg, executor=st.InlineExecutor())
    # nothing at all: not the failed 1.225 again from its refined neighbour (the same
    # start as its coarse optimum, which failed there before)
    assert not seen
    # a point whose refinement ended without an estimate (a branch change): refined again
    # by a resume only with study.refine_unconverged
    path = st.point_dir(tmp_path, "PEA/SEA", "positive_motor_work", 1.025) / "result.json"
    doc = json.loads(path.read_text())
    path.write_text(json.dumps({**doc, "discretization_error": None, "cot": 2.1}))
    st.run_study(cfg, executor=st.InlineExecutor())
    assert not any(ref for ref, _ in seen)
    again = config_from_dict({**config_to_dict(cfg), "study": {
        **config_to_dict(cfg)["study"], "refine_unconverged": True}})
    st.run_study(again, executor=st.InlineExecutor())
    assert sum(ref for ref, _ in seen) == 1
    assert json.loads(path.read_text())["discretization_error"] == pytest.approx(1e-4)
    # a record whose estimate met the tolerance on one sharp drop (written before the
    # stopping rule asked for a confirming round): refined again, its record handed to
    # the task so the refinement goes on with its sequence
    unsettled = {"error": 1e-4, "converged": True, "reason": "", "kept": 2, "rounds": [
        {"value": v, "accepted": True} for v in (2.2, 2.1, 2.099)]}
    doc = json.loads(path.read_text())
    path.write_text(json.dumps({**doc, "discretization": unsettled}))
    handed = []
    monkeypatch.setattr(st, "solve_task", lambda task: (
        handed.append((task.get("refine") or {}).get("discretization")), spy(task))[1])
    seen.clear()
    st.run_study(again, executor=st.InlineExecutor())
    assert sum(ref for ref, _ in seen) == 1 and unsettled in handed
    # the refinement going on lands on the same optimum (a change below SAME_OPTIMUM):
    # its record replaces the unsettled one, or every resume would refine the point again
    doc = json.loads(path.read_text())
    path.write_text(json.dumps({**doc, "discretization": unsettled}))

    def same(task):
        out = spy(task)
        if task.get("refine") is not None:
            out["best"]["result"]["cot"] = task["refine"]["cot"] * (1.0 - 1e-6)
        return out

    monkeypatch.setattr(st, "solve_task", same)
    seen.clear()
    st.run_study(again, executor=st.InlineExecutor())
    assert sum(ref for ref, _ in seen) == 1
    assert json.loads(path.read_text())["discretization"]["reason"] == "stand-in"
    seen.clear()
    st.run_study(again, executor=st.InlineExecutor())
    assert not any(ref for ref, _ in seen)


def test_a_damaged_point_record_is_named_set_aside_and_solved_again(tmp_path, monkeypatch):
    """A resume over a torn result.json, a result of another point copied into a point's
    folder, and damaged attempts: each named in the progress, moved into damaged-*/
    whole, and the point solved again (the one with a sound result keeps it); the study
    finishes with every point certified."""
    study = {"velocities": [0.5, 0.6, 0.7], "start_velocity": 0.6, "neighbour_passes": 0}

    def outcome(v, label, donor):
        return True, 0.2, "a"

    run_stand_in(tmp_path, monkeypatch, outcome, study)
    from monoped.study import point_dir

    torn, foreign, attempts = (point_dir(tmp_path, "PEA/SEA", "positive_motor_work", v)
                               for v in (0.5, 0.6, 0.7))
    text = (torn / "result.json").read_text()
    (torn / "result.json").write_text(text[: len(text) // 2])
    doc = json.loads((foreign / "result.json").read_text())
    (foreign / "result.json").write_text(json.dumps({**doc, "velocity": 0.9}))
    (attempts / "attempts.json").write_bytes(b"\x00\xff binary")
    lines: list[str] = []
    calls, summary = run_stand_in(tmp_path, monkeypatch, outcome, study, lines)
    assert {v for _, v, _ in calls} == {0.5, 0.6}
    for folder, said in ((torn, "result.json: expected a result.json"),
                         (foreign, "expected this folder's point"),
                         (attempts, "attempts.json")):
        assert any(str(folder) in m and said in m for m in lines), (said, lines)
        assert len(list(folder.glob("damaged-*"))) == 1
    assert summary["certified"] == 3
    assert json.loads((attempts / "attempts.json").read_text())[0]["rebuilt"]


def test_a_damaged_index_is_rebuilt_from_the_point_folders(tmp_path, monkeypatch):
    """index.csv cut short (a disk full, an editor): the launch says so and rebuilds it
    from the point folders, at its start and at its end."""
    study = {"velocities": [0.5, 0.6], "start_velocity": 0.5, "neighbour_passes": 0}
    run_stand_in(tmp_path, monkeypatch, lambda v, lab, d: (True, 0.2, "a"), study)
    (tmp_path / "index.csv").write_text((tmp_path / "index.csv").read_text()[:-40])
    lines: list[str] = []
    calls, summary = run_stand_in(tmp_path, monkeypatch, lambda v, lab, d: (True, 0.2, "a"),
                                  study, lines)
    assert calls == [] and summary["certified"] == 2
    assert any("index.csv" in m and "rebuilt from the point folders" in m for m in lines)
    import monoped.study as st

    assert len(st.read_index(tmp_path)) == 2


def test_an_index_of_older_columns_is_rewritten_before_rows_are_appended(tmp_path,
                                                                          monkeypatch):
    """An index.csv written before the grid's columns (intervals, discretization_error)
    is read, but a row appended to it would have more fields than its header: the
    launch rewrites it first, so the index stays readable while the launch appends."""
    import monoped.study as st

    study = {"velocities": [0.5, 0.6], "start_velocity": 0.5, "neighbour_passes": 0}
    run_stand_in(tmp_path, monkeypatch, lambda v, lab, d: (True, 0.2, "a"), study)
    path = tmp_path / "index.csv"
    rows = list(csv.DictReader(path.open()))
    old = [f for f in st.INDEX_FIELDS if f not in ("intervals", "discretization_error")]
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, old, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    assert len(st.read_index(tmp_path)) == 2
    real, appended = st.append_index, []

    def checked(out, row):
        real(out, row)
        appended.append(len(st.read_index(out)))

    monkeypatch.setattr(st, "append_index", checked)
    run_stand_in(tmp_path, monkeypatch, lambda v, lab, d: (True, 0.2, "a"),
                 {**study, "velocities": [0.5, 0.6, 0.7]})
    assert appended and path.read_text().split("\n", 1)[0] == ",".join(st.INDEX_FIELDS)


@pytest.mark.parametrize(("label", "origin"), [
    ("built-in guess", {"kind": "cold"}),
    ("retry: built-in guess", {"kind": "cold"}),
    ("warm from v = 0.125 (COT 0.0458778)", {"kind": "warm", "velocity": 0.125,
                                             "cot": 0.0458778}),
    ("neighbour pass: warm from v = 1.325 (COT 0.189366): half step to v = 1.275",
     {"kind": "warm", "velocity": 1.325, "cot": 0.189366}),
    ("warm from v = 0.2 (COT 0.2) via v = 0.15", {"kind": "warm", "velocity": 0.2,
                                                  "cot": 0.2}),
    ("from the electrical_losses solution at this speed (COT 0.294772)",
     {"kind": "cross", "cost": "electrical_losses", "cot": 0.294772}),
    ("its committed motion.json (COT 0.25634)", {"kind": "committed", "cot": 0.25634}),
    ("grid refinement (coarse COT 0.24169)", {"kind": "refine", "cot": 0.24169}),
    ("from results/paper (COT 0.1902)", {"kind": "study", "study": "results/paper",
                                         "cot": 0.1902}),
    ("not attempted", None),
])
def test_an_attempt_written_before_origins_is_read_by_its_label(label, origin):
    """attempts.json of a folder made before origins were recorded: each label of then
    names the start a resume compares (the same key as the origin written today)."""
    from monoped.continuation import attempt_origin, start_key

    got = attempt_origin({"label": label})
    assert start_key(got) == start_key(origin)



def test_a_point_past_give_up_is_recorded_not_attempted_once(tmp_path):
    """Every launch that stops a sweep before a point says so in its attempts.json; a
    resume that stops it for the same reason adds no second record (a committed folder
    grew one per launch), another reason is recorded."""
    from monoped.pointfiles import point_attempts, record_not_attempted

    folder = tmp_path / "pea_pea_positive_motor_work" / "v1.525"
    record_not_attempted(folder, "sweep stopped: the 3 speeds before failed in a row")
    record_not_attempted(folder, "sweep stopped: the 3 speeds before failed in a row")
    assert [a["status"] for a in point_attempts(folder)] == ["not attempted"]
    record_not_attempted(folder, "sweep stopped: the 2 speeds before failed in a row")
    assert len(point_attempts(folder)) == 2

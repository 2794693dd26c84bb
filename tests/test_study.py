"""The study machinery (monoped/study.py) on a CI slice: 2 configurations x 1 cost x 2
speeds on a coarse grid (4/6/4 intervals), one start.

* Killed with SIGKILL after its first finished point, the same command resumes: finished
  points are not solved again (their attempt logs are unchanged), every problem ends with
  exactly one row in index.csv, and each chain's later speeds are warm-started from
  their neighbour; the progress shows a line for every attempt.
* `plot` draws the study's figures and `compare` writes its table.
"""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from monoped.config import config_from_dict, config_to_dict

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = Path(sys.executable).with_name("monoped-opt")


def command(*args):
    base = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "monoped.cli"]
    return [*base, *args]


def fake_result(root, configuration, cost, v, certified, cot=None):
    """A stand-in solver's result.json for one point (certified or not); its folder."""
    from monoped.study import point_dir

    folder = point_dir(root, configuration, cost, v)
    folder.mkdir(parents=True, exist_ok=True)
    hip, leg = configuration.split("/")
    (folder / "result.json").write_text(json.dumps({
        "configuration": {"hip": hip, "leg": leg}, "cost": cost, "velocity": v,
        "status": "Solve_Succeeded" if certified else "Infeasible_Problem_Detected",
        "certified": certified, "cot": cot if certified else None, "solution": {}}))
    return folder


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    folder = tmp_path_factory.mktemp("study")
    out = folder / "out"
    cfg = folder / "study.yaml"
    # the machinery, not the optimum, is under test: the last stage stays warm (a restart
    # doubles the time of a solve; test_stride_solve.py solves with the default stages)
    stages = config_to_dict(config_from_dict({}))["solver"]["homotopy"]
    stages[-1]["restart"] = False
    cfg.write_text(yaml.safe_dump({
        "problem": {"intervals": {"descent": 4, "stance": 6, "ascent": 4}},
        "solver": {"starts": [{"flight_time": 0.6, "k_alpha": 0.01}], "homotopy": stages},
        "study": {"velocities": [0.925, 1.025], "configurations": ["PEA/SEA", "PEA/PEA"],
                  "costs": ["positive_motor_work"], "output": str(out), "workers": 2},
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
    assert json.loads((out / "summary.json").read_text())["problems"] == 4
    # the progress names every attempt of the resume: chain, speed, start, outcome, time
    for folder in out.glob("*/*/"):
        resumed = json.loads((folder / "attempts.json").read_text())[
            len(killed.get(folder, [])):]
        for record in resumed:
            assert f"v = {float(folder.name[1:]):g} ({record['label']}): " in done.stdout, \
                done.stdout


def test_plot_and_compare_a_study(study):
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


def test_chains_run_on_a_local_dask_cluster(tmp_path):
    """The executor is pluggable: a Dask distributed Client (a concurrent.futures
    executor) runs a one-point study like the local pool does."""
    distributed = pytest.importorskip("distributed")
    from monoped.config import config_from_dict
    from monoped.study import run_study

    out = tmp_path / "dask"
    config = config_from_dict({
        "problem": {"intervals": {"descent": 3, "stance": 4, "ascent": 3}},
        "solver": {"starts": [{"flight_time": 0.6, "k_alpha": 0.01}]},
        "study": {"velocities": [1.025], "configurations": ["PEA/SEA"],
                  "costs": ["positive_motor_work"], "output": str(out)},
    })
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True) as cl, \
            distributed.Client(cl) as client:
        summary = run_study(config, executor=client)
    assert summary["problems"] == 1
    with (out / "index.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 1 and rows[0]["configuration"] == "PEA/SEA"


def test_upward_sweep_gives_up_after_failures_in_a_row(tmp_path, monkeypatch):
    """A stand-in solver certifies only v = 0.2 and 0.3: the failure at 0.1, below the
    chain's reach, does not count; after `give_up_after` = 2 failed speeds above it the
    upward sweep stops, and the rest are reported, with the reason, never dropped."""
    from monoped import study as st

    calls = []

    def fake_point(config, configuration, cost, v, out, warm, label):
        calls.append((v, label))
        folder = st.point_dir(out, configuration, cost, v)
        folder.mkdir(parents=True, exist_ok=True)
        ok = 0.15 < v < 0.35
        doc = {"configuration": {"hip": "PEA", "leg": "SEA"}, "cost": cost, "velocity": v,
               "status": "Solve_Succeeded" if ok else "Infeasible_Problem_Detected",
               "certified": ok, "cot": 0.2 if ok else None, "solution": {}}
        (folder / "result.json").write_text(json.dumps(doc))
        return st._record_attempt(folder, {"label": label, "certified": ok, "reasons": []})

    monkeypatch.setattr(st, "solve_point", fake_point)
    vs = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]
    cd = config_to_dict(config_from_dict({"study": {"give_up_after": 2,
                                                    "start_velocity": None}}))
    st.run_chain(cd, "test", "PEA/SEA", "positive_motor_work", vs, str(tmp_path))
    assert sorted({v for v, _ in calls}) == [0.1, 0.2, 0.3, 0.4, 0.5]
    # 0.4 and 0.5: warm from 0.3, then a fresh retry each; 0.1 again, downward from 0.2
    assert [lab for v, lab in calls if v == 0.5] == ["warm from v = 0.3 (COT 0.2)",
                                                     "retry: built-in guess"]
    assert [lab for v, lab in calls if v == 0.1] == [
        "built-in guess", "neighbour pass: warm from v = 0.2 (COT 0.2)"]
    rows = {float(r["velocity"]): r for r in st.write_index(
        tmp_path, [("PEA/SEA", "positive_motor_work", vs)])}
    for v in (0.6, 0.7):
        assert rows[v]["status"] == "not solved"
        assert "2 speeds before failed in a row" in rows[v]["reason"]
    # resumed: nothing is solved again, and the sweep stops at the same place
    calls.clear()
    st.run_chain(cd, "test", "PEA/SEA", "positive_motor_work", vs, str(tmp_path))
    assert calls == []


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


def test_a_chain_starts_at_start_velocity_and_sweeps_up_then_down(tmp_path, monkeypatch):
    from monoped import study as st

    calls = []

    def fake_point(config, configuration, cost, v, out, warm, label):
        calls.append((v, label))
        folder = st.point_dir(out, configuration, cost, v)
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "result.json").write_text(json.dumps(
            {"velocity": v, "certified": True, "cot": 0.2, "solution": {}, "start": label}))
        return st._record_attempt(folder, {"label": label, "certified": True, "reasons": []})

    monkeypatch.setattr(st, "solve_point", fake_point)
    # the neighbour passes (on by default) add nothing: each neighbour's optimum was
    # warm-started from this point's, or is this point's own donor
    cd = config_to_dict(config_from_dict({"study": {"start_velocity": 0.33}}))
    st.run_chain(cd, "test", "PEA/SEA", "positive_motor_work", [0.5, 0.1, 0.3, 0.2, 0.4],
                 str(tmp_path))
    assert calls == [(0.3, "built-in guess"), (0.4, "warm from v = 0.3 (COT 0.2)"),
                     (0.5, "warm from v = 0.4 (COT 0.2)"), (0.2, "warm from v = 0.3 (COT 0.2)"),
                     (0.1, "warm from v = 0.2 (COT 0.2)")]


def test_a_spike_in_the_cot_gets_warm_starts_from_its_neighbours(tmp_path, monkeypatch):
    """0.3 first comes out at twice its neighbours' COT (another local optimum); with no
    neighbour passes asked for, it alone is warm-started from the neighbour it was not
    tried from, and the better optimum is kept."""
    from monoped import study as st

    calls = []

    def fake_point(config, configuration, cost, v, out, warm, label):
        calls.append((v, label))
        folder = st.point_dir(out, configuration, cost, v)
        folder.mkdir(parents=True, exist_ok=True)
        cot = 0.4 if (v == 0.3 and not label.startswith("neighbour")) else 0.2
        old = st.load_result(folder)
        if old is None or cot < old["cot"]:
            (folder / "result.json").write_text(json.dumps(
                {"velocity": v, "certified": True, "cot": cot, "solution": {}}))
        return st._record_attempt(folder, {"label": label, "certified": True, "reasons": []})

    monkeypatch.setattr(st, "solve_point", fake_point)
    cd = config_to_dict(config_from_dict({"study": {"start_velocity": None,
                                                    "neighbour_passes": 0}}))
    vs = [0.1, 0.2, 0.3, 0.4, 0.5]
    st.run_chain(cd, "test", "PEA/SEA", "positive_motor_work", vs, str(tmp_path))
    assert [lab for v, lab in calls if v == 0.3] == [
        "warm from v = 0.2 (COT 0.2)", "neighbour pass: warm from v = 0.4 (COT 0.2)"]
    assert st.load_result(st.point_dir(tmp_path, "PEA/SEA", "positive_motor_work",
                                       0.3))["cot"] == 0.2
    assert all(not lab.startswith("neighbour") for v, lab in calls if v != 0.3)


def test_neighbour_passes_carry_a_lower_basin_along_the_chain(tmp_path, monkeypatch):
    """A stand-in problem with two basins: the sweep from 0.3 follows the high one
    (COT 2 v) until it ends at 0.5, where the fresh retry finds the low one (COT v). The
    neighbour passes carry the low basin down the whole chain (every point ends at COT
    v), each donor tried once per optimum, and a resume solves nothing again."""
    from monoped import study as st

    calls = []

    def fake_point(config, configuration, cost, v, out, warm, label):
        calls.append((v, label))
        basin = warm["solution"]["basin"] if warm else ("low" if v == 0.5 else "high")
        ok = not (basin == "high" and v == 0.5)
        folder = st.point_dir(out, configuration, cost, v)
        folder.mkdir(parents=True, exist_ok=True)
        cot = v if basin == "low" else 2 * v
        old = st.load_result(folder)
        if old is None or (ok and (not old["certified"] or cot < old["cot"])):
            (folder / "result.json").write_text(json.dumps(
                {"velocity": v, "certified": ok, "cot": cot if ok else None,
                 "solution": {"basin": basin}, "start": label}))
        return st._record_attempt(folder, {"label": label, "certified": ok, "reasons": []})

    monkeypatch.setattr(st, "solve_point", fake_point)
    vs = [0.1, 0.2, 0.3, 0.4, 0.5]
    cd = config_to_dict(config_from_dict({"study": {"start_velocity": 0.3}}))
    st.run_chain(cd, "test", "PEA/SEA", "positive_motor_work", vs, str(tmp_path))
    for v in vs:
        doc = st.load_result(st.point_dir(tmp_path, "PEA/SEA", "positive_motor_work", v))
        assert doc["certified"] and doc["cot"] == pytest.approx(v), (v, doc)
    assert (0.4, "neighbour pass: warm from v = 0.5 (COT 0.5)") in calls
    assert len(calls) == len(set(calls))
    calls.clear()
    st.run_chain(cd, "test", "PEA/SEA", "positive_motor_work", vs, str(tmp_path))
    assert calls == []


def test_a_resume_retries_uncertified_points_only_when_asked(tmp_path, monkeypatch):
    """`study.retry_failed`: a point whose result is not certified is solved again on a
    resume; without it (the default) every point with a result is left alone."""
    import monoped.study as st

    solved = []

    def solve_point(config, configuration, cost, v, root, warm, label):
        solved.append(v)
        folder = st.point_dir(root, configuration, cost, v)
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "result.json").write_text(json.dumps({"certified": True, "velocity": v,
                                                        "cot": 0.2}))
        return {"label": label, "certified": True}

    monkeypatch.setattr(st, "solve_point", solve_point)
    monkeypatch.setattr(st, "warm_document", lambda doc: doc)
    for v, certified in ((0.5, True), (0.6, False)):
        folder = st.point_dir(tmp_path, "PEA/SEA", "positive_motor_work", v)
        folder.mkdir(parents=True)
        (folder / "result.json").write_text(json.dumps({"certified": certified,
                                                        "velocity": v, "cot": 0.2}))
    for retry, expected in ((False, []), (True, [0.6])):
        solved.clear()
        cfg = config_from_dict({"study": {"retry_failed": retry}})
        st._sweep(cfg, "PEA/SEA", "positive_motor_work", [0.5, 0.6], tmp_path, [], None)
        assert solved == expected


def test_progress_shows_each_new_attempt_and_the_count(tmp_path):
    """The study's progress (not a terminal): attempts found on disk when it starts are
    not reported again; each attempt recorded after that is one line naming the chain,
    the speed, its start, outcome and seconds; the count of finished points follows."""
    from concurrent.futures import ThreadPoolExecutor

    import monoped.study as st

    todo = [("SEA/SEA", "electrical_losses", [1.025, 1.125])]
    old = st.point_dir(tmp_path, "SEA/SEA", "electrical_losses", 1.025)
    old.mkdir(parents=True)
    st._record_attempt(old, {"label": "built-in guess", "status": "Solve_Succeeded",
                             "certified": True, "cot": 0.0348, "seconds": 210.0})
    (old / "result.json").write_text("{}")

    def chain():
        time.sleep(1.5)
        new = st.point_dir(tmp_path, "SEA/SEA", "electrical_losses", 1.125)
        new.mkdir(parents=True)
        st._record_attempt(new, {"label": "warm from v = 1.025", "status": "Infeasible",
                                 "certified": False, "cot": None, "seconds": 12.0,
                                 "reasons": ["settle: infeasible"]})
        (new / "result.json").write_text("{}")

    lines = []
    with ThreadPoolExecutor(1) as pool:
        st._watch([pool.submit(chain)], tmp_path, todo, 2, time.perf_counter(), lines.append)
    attempts = [m for m in lines if " v = " in m]
    assert attempts == ["SEA/SEA electrical_losses v = 1.125 (warm from v = 1.025): "
                        "Infeasible (settle: infeasible), 12 s"]
    assert lines[0].startswith("1/2 points") and lines[-1].startswith("2/2 points")


def test_a_failed_point_starts_from_another_costs_solution_at_its_speed(tmp_path,
                                                                        monkeypatch):
    """The constraints do not depend on the cost: where a chain fails, the point is
    warm-started from a certified solution of another cost at the same speed, also one
    left in the output folder by a launch on other costs."""
    from concurrent.futures import ThreadPoolExecutor

    import monoped.study as st

    calls = []

    def solve_point(config, configuration, cost, v, root, warm, label):
        calls.append((cost, v, label))
        ok = label.startswith("from the positive_motor_work solution")
        folder = fake_result(root, configuration, cost, v, ok, 0.1)
        return st._record_attempt(folder, {"label": label, "certified": ok, "reasons": []})

    fake_result(tmp_path, "SEA/SEA", "positive_motor_work", 0.5, True, 0.2)
    monkeypatch.setattr(st, "solve_point", solve_point)
    monkeypatch.setattr(st, "warm_up", lambda config: 0.0)
    cfg = config_from_dict({"study": {
        "velocities": [0.5], "configurations": ["SEA/SEA"], "costs": ["electrical_losses"],
        "output": str(tmp_path)}})
    with ThreadPoolExecutor(1) as pool:
        summary = st.run_study(cfg, executor=pool)
    assert calls[-1] == ("electrical_losses", 0.5,
                         "from the positive_motor_work solution at this speed")
    assert summary["certified"] == 1 and summary["problems"] == 1


def test_a_sweep_tries_another_costs_solution_before_a_fresh_retry(tmp_path, monkeypatch):
    """Where the warm step of a sweep fails at a speed another cost has solved, the point
    starts from that solution (one warm stage) and, certified so, needs no multi-start
    retry; a resume does not repeat the attempt."""
    import monoped.study as st

    calls = []

    def solve_point(config, configuration, cost, v, root, warm, label):
        calls.append((v, label))
        ok = label == "built-in guess" or label.startswith("from the positive_motor_work")
        folder = fake_result(root, configuration, cost, v, ok, 0.1)
        return st._record_attempt(folder, {"label": label, "certified": ok, "reasons": []})

    fake_result(tmp_path, "SEA/PEA", "positive_motor_work", 0.6, True, 0.2)
    monkeypatch.setattr(st, "solve_point", solve_point)
    cd = config_to_dict(config_from_dict({"study": {"start_velocity": 0.5,
                                                    "neighbour_passes": 0}}))
    st.run_chain(cd, "test", "SEA/PEA", "electrical_losses", [0.5, 0.6], str(tmp_path))
    assert calls == [(0.5, "built-in guess"), (0.6, "warm from v = 0.5 (COT 0.1)"),
                     (0.6, "from the positive_motor_work solution at this speed")]
    assert st.other_cost_donor(tmp_path, "SEA/PEA", "electrical_losses", 0.6) is None

"""The study machinery (monoped/study.py) on a CI slice: 2 configurations x 1 cost x 2
speeds on a coarse grid (4/6/4 intervals), one start.

* Killed with SIGKILL after its first finished point, the same command resumes: finished
  points are not solved again (their attempt logs are unchanged), every problem ends with
  exactly one row in index.csv, and each chain's later speeds are warm-started from
  their neighbour.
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

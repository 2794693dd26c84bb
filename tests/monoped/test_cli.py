"""The `monoped-opt` command line (monoped/cli.py): subcommands, exit codes, user errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = Path(sys.executable).with_name("monoped-opt")


def cli(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    command = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "monoped.cli"]
    return subprocess.run([*command, *args], capture_output=True, text=True, cwd=cwd,
                          timeout=600)


def test_help_lists_the_subcommands():
    """--help exits 0 and names every subcommand: run, study, plot, compare."""
    result = cli("--help")
    assert result.returncode == 0
    for sub in ("run", "study", "plot", "compare"):
        assert sub in result.stdout


@pytest.mark.parametrize(("text", "key"), [
    ("problem: {velocity: -1}", "problem.velocity"),
    ("model: {hip: XEA}", "model.hip"),
    ("problem: {cost: energy}", "problem.cost"),
    ("solver: {tolerence: 1e-6}", "solver.tolerence"),
    ("problem: {intervals: {stance: many}}", "problem.intervals.stance"),
])
@pytest.mark.parametrize("command", ["run", "study"])
def test_user_error_exits_2_with_one_line_and_no_traceback(tmp_path, text, key, command):
    """A bad config exits 2 with one stderr line naming file, key and expectation, no traceback."""
    config = tmp_path / "bad.yaml"
    config.write_text(text)
    result = cli(command, str(config))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr
    assert str(config) in lines[0] and f": {key}: expected " in lines[0]


def test_missing_config_file_exits_2(tmp_path):
    """A config path that does not exist exits 2 and says so."""
    result = cli("run", str(tmp_path / "nope.yaml"))
    assert result.returncode == 2 and "no such file" in result.stderr


def test_run_writes_a_result_and_says_when_it_is_not_certified(tmp_path):
    """A run stopped early (one short stage) still writes result.json with the reasons and
    exits 4, not 0: an uncertified result is never presented as an optimum."""
    out = tmp_path / "out"
    result = cli("run", "configs/default.yaml", "--out", str(out),
                 "--set", "solver.starts=[{flight_time: 0.6}]",
                 "--set", "solver.homotopy=[{name: short, objective: effort, max_iterations: 2}]",
                 "--set", "problem.intervals={descent: 3, stance: 4, ascent: 3}")
    assert result.returncode == 4, result.stderr
    assert "PEA hip / SEA leg" in result.stdout and "NOT certified" in result.stdout
    doc = json.loads((out / "result.json").read_text())
    assert doc["certified"] is False and doc["certificate"]["reasons"]
    assert doc["configuration"] == {"hip": "PEA", "leg": "SEA"} and doc["velocity"] == 1.025
    assert (out / "config.resolved.yaml").exists()


def test_set_overrides_are_validated_like_the_file(tmp_path):
    """--set keys and values are validated like the file's (typo hint, bounds, KEY=VALUE form)."""
    result = cli("run", "configs/default.yaml", "--set", "problem.velocty=0.8")
    assert result.returncode == 2 and "problem.velocty" in result.stderr
    assert "did you mean 'velocity'" in result.stderr
    result = cli("run", "configs/default.yaml", "--set", "problem.velocity=-3")
    assert result.returncode == 2 and "problem.velocity: expected" in result.stderr
    result = cli("run", "configs/default.yaml", "--set", "velocity")
    assert result.returncode == 2 and "KEY=VALUE" in result.stderr


def test_bad_warm_start_file_exits_2(tmp_path):
    """A --warm-start file that is not a run's result.json exits 2 and names it."""
    bad = tmp_path / "result.json"
    bad.write_text("{}")
    result = cli("run", "configs/default.yaml", "--warm-start", str(bad))
    assert result.returncode == 2 and "result.json" in result.stderr


def test_plot_and_compare_need_results(tmp_path):
    """plot and compare on a folder without results exit 2."""
    assert cli("plot", str(tmp_path)).returncode == 2
    assert cli("plot", str(tmp_path / "absent")).returncode == 2
    assert cli("compare", str(tmp_path)).returncode == 2

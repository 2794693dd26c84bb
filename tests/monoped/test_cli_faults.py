"""Faults, signals and bad input through the `monoped-opt` command line (issue 23).

Every user error exits 2 with one line (no traceback) naming the input, the key or file,
what was expected and what came, before anything is written; a second run into a folder
another process holds exits 2 naming the holder; SIGINT and SIGTERM end a run or a study
within seconds with exit 130 / 143, one line, and the output folder as it was; a study's
workers die with their parent, whatever kills it. Each probe runs the CLI in a subprocess.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from monoped.config import PHASES, load_config
from monoped.model import Monoped
from shooting.guess import Guess

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = Path(sys.executable).with_name("monoped-opt")
COMMAND = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "monoped.cli"]
DEFAULT = str(ROOT / "configs" / "default.yaml")
# a run that gets as far as the solve quickly (the interrupts come during it)
TINY = ["--set", "solver.starts=[{flight_time: 0.6}]",
        "--set", "problem.intervals={descent: 2, stance: 2, ascent: 2}",
        "--set", "certificate.refinements=0"]


def cli(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([*COMMAND, *args], capture_output=True, text=True, cwd=cwd,
                          timeout=300)


def one_line_error(result: subprocess.CompletedProcess, *names: str) -> str:
    """The single stderr line of a user error (exit 2), which names each of ``names``."""
    assert result.returncode == 2, (result.returncode, result.stderr[-2000:])
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    line = lines[0]
    assert line.startswith("monoped-opt: error: ") and "expected " in line and ", got " in line
    for name in names:
        assert name in line, line
    return line


def fake_result(path: Path, hip: str = "PEA", leg: str = "SEA", grid=(8, 12, 8),
                cost: str = "positive_motor_work") -> dict:
    """A result.json of the right shapes (states and controls per node of ``grid``)."""
    model = Monoped(hip, leg)
    rng = np.random.default_rng(0)
    guess = Guess([rng.uniform(0.1, 1.0, (n + 1, model.nx)) for n in grid],
                  [rng.uniform(-0.1, 0.1, (n + 1, model.nu)) for n in grid],
                  np.full(model.np, 0.5), np.array([0.3, 0.3, 0.3]))
    doc = {"cost": cost, "velocity": 1.025, "config": {"model": {"hip": hip, "leg": leg}},
           "n_steps": [4, 4, 4], "solution": guess.to_dict(PHASES)}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc))
    return doc


def listing(folder: Path) -> dict[str, bytes | None]:
    """Every file (its bytes) and folder (None) under ``folder``, by relative path."""
    if not folder.exists():
        return {}
    return {str(p.relative_to(folder)): None if p.is_dir() else p.read_bytes()
            for p in sorted(folder.rglob("*"))}


# -- configuration and --set ----------------------------------------------------------------


@pytest.mark.parametrize("command", ["run", "study"])
def test_a_config_that_is_not_utf8_is_one_line(tmp_path, command):
    """A config with non-UTF-8 bytes is one line naming the file and the byte, no traceback."""
    config = tmp_path / "latin1.yaml"
    config.write_bytes("problem: {velocity: 1.0}  # vitesse élevée\n".encode("latin-1"))
    line = one_line_error(cli(command, str(config)), str(config), "UTF-8", "0xe9")
    assert "Traceback" not in line


def test_a_key_given_twice_is_an_error_naming_it_and_both_lines(tmp_path):
    """A key given twice in a YAML mapping is an error naming its path and both lines."""
    config = tmp_path / "twice.yaml"
    config.write_text("problem:\n  velocity: 1.0\n  cost: electrical_losses\n  velocity: 2.0\n")
    line = one_line_error(cli("run", str(config), "--out", str(tmp_path / "o")),
                          str(config), "problem.velocity", "line 2", "line 4")
    assert "each key once" in line
    assert not (tmp_path / "o").exists()


def test_an_error_in_a_set_value_names_the_set_not_the_file(tmp_path):
    """A bad --set value names --set KEY=VALUE and the key, not the YAML file."""
    line = one_line_error(cli("run", DEFAULT, "--set", "problem.velocity=-1",
                              "--out", str(tmp_path / "o")),
                          "--set problem.velocity=-1", "problem.velocity")
    assert "default.yaml" not in line
    one_line_error(cli("run", DEFAULT, "--set", "solver.homotopy=[{name: a, name: b}]"),
                   "--set solver.homotopy", "each key once")


@pytest.mark.parametrize(("text", "key"), [
    ("problem: {velocity: .nan}", "problem.velocity"),
    ("model: {parameters: {m_b: .inf}}", "model.parameters.m_b"),
    ("study: {velocities: [0.5, .nan]}", "study.velocities[1]"),
])
def test_nan_or_inf_in_a_config_is_rejected_with_its_key(tmp_path, text, key):
    """NaN or inf anywhere in a config is rejected with the key that holds it."""
    config = tmp_path / "nan.yaml"
    config.write_text(text)
    one_line_error(cli("run", str(config), "--out", str(tmp_path / "o")), key,
                   "a number (finite)")
    assert not (tmp_path / "o").exists()


def test_empty_study_velocities_exit_2_and_write_nothing(tmp_path):
    """An empty study.velocities exits 2 and leaves the output folder's files as they were."""
    out = tmp_path / "study"
    out.mkdir()
    (out / "config.resolved.json").write_text("{\"before\": 1}")
    config = tmp_path / "empty.yaml"
    config.write_text(f"study: {{velocities: [], output: {out}}}\n")
    one_line_error(cli("study", str(config)), "study.velocities", "non-empty")
    assert (out / "config.resolved.json").read_text() == "{\"before\": 1}"


def test_study_output_that_is_a_file_exits_2(tmp_path):
    """A study.output that is an existing file exits 2 and the file is untouched."""
    output = tmp_path / "taken"
    output.write_text("not a folder")
    config = tmp_path / "study.yaml"
    config.write_text(f"study: {{output: {output}, velocities: [0.5]}}\n")
    one_line_error(cli("study", str(config)), str(output), "study.output", "an existing file")
    assert output.read_text() == "not a folder"


# -- output locations -------------------------------------------------------------------


@pytest.mark.parametrize(("make", "said"), [
    ("file", "an existing file"),
    ("under_file", "is a file"),
    ("result_dir", "a directory"),
    ("unmakeable", "a folder that can be made"),
])
def test_a_bad_out_location_exits_2_before_anything_is_written(tmp_path, make, said):
    """An --out that is a file, lies under a file, or holds a result.json folder exits 2 and writes
    nothing."""
    if make == "file":
        out = tmp_path / "out"
        out.write_text("x")
    elif make == "under_file":
        (tmp_path / "f").write_text("x")
        out = tmp_path / "f" / "out"
    elif make == "result_dir":
        out = tmp_path / "out"
        (out / "result.json").mkdir(parents=True)
    else:
        out = Path("/proc/monoped-opt-no-such-place/out")   # mkdir fails there, even as root
    before = listing(tmp_path)
    one_line_error(cli("run", DEFAULT, "--out", str(out)), "--out", said)
    assert listing(tmp_path) == before                      # no stray .tmp, no config


# -- warm starts ------------------------------------------------------------------------------


def test_warm_start_without_solution_phases_exits_2(tmp_path):
    """A warm start without solution.phases exits 2 naming the file and the key."""
    warm = tmp_path / "result.json"
    warm.write_text(json.dumps({"cost": "positive_motor_work", "solution": {}}))
    one_line_error(cli("run", DEFAULT, "--warm-start", str(warm), "--out",
                       str(tmp_path / "o")), str(warm), "solution.phases")
    assert not (tmp_path / "o").exists()


def test_warm_start_that_is_truncated_exits_2(tmp_path):
    """A truncated warm-start result.json exits 2 naming the file."""
    warm = tmp_path / "result.json"
    fake_result(warm)
    warm.write_text(warm.read_text()[:300])
    one_line_error(cli("run", DEFAULT, "--warm-start", str(tmp_path), "--out",
                       str(tmp_path / "o")), str(warm), "--warm-start")
    assert not (tmp_path / "o").exists()


def test_warm_start_with_a_nan_names_the_value(tmp_path):
    """A warm start holding a NaN exits 2 naming the exact entry."""
    warm = tmp_path / "result.json"
    doc = fake_result(warm)
    doc["solution"]["phases"]["stance"]["states"][3][2] = float("nan")
    warm.write_text(json.dumps(doc))        # NaN, as json.dumps writes it
    one_line_error(cli("run", DEFAULT, "--warm-start", str(warm), "--out",
                       str(tmp_path / "o")),
                   str(warm), "solution.phases.stance.states[3][2]", "a number (finite)")
    assert not (tmp_path / "o").exists()


def test_warm_start_of_another_configuration_exits_2_and_writes_nothing(tmp_path):
    """A warm start of another hip/leg configuration exits 2 and writes nothing."""
    warm = tmp_path / "result.json"
    fake_result(warm, hip="PEA", leg="SEA")
    out = tmp_path / "o"
    one_line_error(cli("run", DEFAULT, "--set", "model.hip=SEA", "--warm-start", str(warm),
                       "--out", str(out)), str(warm), "SEA/SEA", "PEA/SEA")
    assert not out.exists()
    # without the config it records, the state's width says it
    doc = fake_result(warm, hip="PEA", leg="SEA")
    doc.pop("config")
    warm.write_text(json.dumps(doc))
    one_line_error(cli("run", DEFAULT, "--set", "model.hip=SEA", "--warm-start", str(warm),
                       "--out", str(out)), "solution.phases.descent.states", "<12>")
    assert not out.exists()


def test_warm_start_on_another_grid_is_resampled_onto_the_configs_and_said(tmp_path):
    """The run solves the config's grid: the result is resampled, its other NLP's step
    counts replaced by the config's discretization refined once, and the log says so
    (in-process: the same function the CLI calls)."""
    from monoped.warmstart import load_warm_start

    warm = tmp_path / "result.json"
    fake_result(warm, grid=(4, 6, 4), cost="electrical_losses")
    config = load_config(DEFAULT, ["problem.intervals={descent: 6, stance: 8, ascent: 6}"])
    said: list[str] = []
    doc = load_warm_start(tmp_path, config, said.append)
    guess = Guess.from_dict(doc["solution"], PHASES)
    assert guess.intervals == (6, 8, 6)
    from monoped.warmstart import refined_once

    assert doc["n_steps"] == refined_once(config)["n_steps"] != [4, 4, 4]
    assert guess.multipliers is None
    assert any("4/6/4" in m and "6/8/6" in m and "interpolated" in m for m in said), said
    assert any("electrical_losses" in m and "positive_motor_work" in m for m in said), said
    same = load_warm_start(warm, load_config(DEFAULT, ["problem.intervals="
                                                       "{descent: 4, stance: 6, ascent: 4}"]),
                           said.append)
    assert same["n_steps"] == [4, 4, 4]                    # its own grid: kept as it was


# -- plot and compare on broken files -------------------------------------------------------


def _index_header() -> str:
    from monoped.studyindex import INDEX_FIELDS

    return ",".join(INDEX_FIELDS)


@pytest.mark.parametrize("command", ["plot", "compare"])
@pytest.mark.parametrize("content", ["empty", "header only", "truncated row"])
def test_plot_and_compare_on_a_broken_index_exit_2(tmp_path, command, content):
    """plot and compare on an empty, header-only or cut-short index.csv exit 2 naming it."""
    text = {"empty": "", "header only": _index_header() + "\n",
            "truncated row": _index_header() + "\nPEA/SEA,positive_motor_work,0.5,Solve_Su"
            }[content]
    (tmp_path / "index.csv").write_text(text)
    one_line_error(cli(command, str(tmp_path)), str(tmp_path / "index.csv"))
    assert not (tmp_path / "comparison.md").exists()


def run_result(path: Path) -> dict:
    """A run's result.json that plot reads (the warm-start fields and the run's own)."""
    doc = fake_result(path)
    doc.update({"configuration": {"hip": "PEA", "leg": "SEA"}, "status": "Solve_Succeeded",
                "certified": True, "cot": 0.2, "coordinates": list(Monoped("PEA", "SEA")
                                                                   .coordinates)})
    path.write_text(json.dumps(doc))
    return doc


@pytest.mark.parametrize("broken", ["result.json", "trajectory.npz"])
def test_plot_of_a_run_folder_with_a_truncated_file_exits_2(tmp_path, broken):
    """plot of a run folder whose result.json or trajectory.npz is truncated exits 2 naming it."""
    run_result(tmp_path / "result.json")
    np.savez(tmp_path / "trajectory.npz", t=np.zeros(3), x=np.zeros((3, 2)), u=np.zeros((3, 2)),
             phase=np.zeros(3))
    path = tmp_path / broken
    path.write_bytes(path.read_bytes()[:200])
    one_line_error(cli("plot", str(tmp_path)), str(path))


# -- folder ownership --------------------------------------------------------------------------


def test_a_second_run_into_a_held_folder_exits_2_naming_the_holder(tmp_path):
    """The lock of a live process (this test's) keeps the folder; the run leaves it as
    it was."""
    from monoped.outdir import LOCK_NAME

    out = tmp_path / "out"
    out.mkdir()
    holder = {"pid": os.getpid(), "host": os.uname().nodename, "command": "pytest holder",
              "since": "now"}
    (out / LOCK_NAME).write_text(json.dumps(holder))
    before = listing(out)
    line = one_line_error(cli("run", DEFAULT, "--out", str(out)), str(out), "--out",
                          f"pid {os.getpid()}", "pytest holder")
    assert "no other run" in line
    assert listing(out) == before


@pytest.mark.parametrize("reaped", [True, False])
def test_a_lock_whose_holder_died_is_taken_over_and_released(tmp_path, reaped):
    """A holder killed (kill -9) leaves its lock behind: gone, or a zombie not yet reaped,
    it holds nothing."""
    from monoped.outdir import LOCK_NAME, claim

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    if reaped:
        dead.wait()
    else:
        os.waitid(os.P_PID, dead.pid, os.WEXITED | os.WNOWAIT)     # exited, a zombie
    out = tmp_path / "out"
    out.mkdir()
    (out / LOCK_NAME).write_text(json.dumps({"pid": dead.pid, "host": os.uname().nodename}))
    with claim(out, "--out") as lock:
        assert json.loads(lock.path.read_text())["pid"] == os.getpid()
        again = claim(out, "--out")                 # reentrant in one process
        again.release()
        assert lock.path.exists()
    assert not (out / LOCK_NAME).exists()
    dead.wait()


def test_claim_removes_the_folder_it_made_when_nothing_was_written(tmp_path):
    """A folder made by claiming it is removed again when nothing was written into it."""
    from monoped.outdir import claim

    out = tmp_path / "new" / "out"
    with claim(out, "--out"):
        assert out.is_dir()
    assert not out.exists()


def test_write_files_puts_a_set_in_together_or_not_at_all(tmp_path):
    """write_files replaces a set of files together or, a writer failing, leaves all of them."""
    from monoped.outdir import write_files

    (tmp_path / "result.json").write_text("old")
    (tmp_path / "trajectory.npz").write_text("old motion")

    def broken(fh):
        fh.write(b"half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        write_files(tmp_path, {"config.resolved.yaml": b"new", "trajectory.npz": broken,
                               "result.json": b"new"})
    assert listing(tmp_path) == {"result.json": b"old", "trajectory.npz": b"old motion"}
    write_files(tmp_path, {"trajectory.npz": None, "config.resolved.yaml": b"c",
                           "result.json": b"r"})
    assert listing(tmp_path) == {"config.resolved.yaml": b"c", "result.json": b"r"}


# -- signals ----------------------------------------------------------------------------------


def _started(proc: subprocess.Popen, marker: str, timeout: float = 120.0) -> str:
    """The stdout read until a line containing ``marker`` (the run is under way)."""
    seen = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        seen.append(line)
        if marker in line:
            return "".join(seen)
    raise AssertionError("never started: " + "".join(seen) + proc.stderr.read())


@pytest.mark.parametrize(("signum", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupted_run_exits_promptly_and_leaves_the_folder_as_it_was(tmp_path, signum,
                                                                          status):
    """SIGINT/SIGTERM end a run promptly with 130/143 and one line, its output folder as before."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "config.resolved.yaml").write_text("the previous run's\n")
    (out / "result.json").write_text("{\"previous\": true}\n")
    before = listing(out)
    proc = subprocess.Popen([*COMMAND, "run", DEFAULT, "--out", str(out), *TINY],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=ROOT)
    try:
        _started(proc, "solver ")                  # the problem described: the folder held
        time.sleep(1.0)
        t0 = time.monotonic()
        proc.send_signal(signum)
        proc.wait(timeout=30)
        took = time.monotonic() - t0
    finally:
        proc.kill()
    err = proc.stderr.read()
    assert proc.returncode == status, err
    assert took < 10.0
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and signal.Signals(signum).name in lines[0], err
    assert listing(out) == before


def test_an_interrupt_during_ipopt_stops_it_and_raises_interrupted():
    """SIGINT inside Ipopt's iterations (here sent from its own callback): the solve ends
    at once with `Interrupted`, not a KeyboardInterrupt traceback through the callback."""
    from stride_points import stride_point

    from monoped import signals
    from shooting.solve import SolverOptions, solve

    _, nlp, w = stride_point("PEA", "SEA")
    iterations = []

    def on_iteration(rec):
        iterations.append(rec["iteration"])
        if rec["iteration"] == 2:
            os.kill(os.getpid(), signal.SIGINT)

    old = {s: signal.getsignal(s) for s in signals.HANDLED}
    try:
        signals.install()
        with pytest.raises(signals.Interrupted):
            solve(nlp, nlp.unpack(w), SolverOptions(max_iterations=50), on_iteration)
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        signals._received = None
    assert iterations[-1] <= 3


def test_an_interrupted_study_exits_143_promptly(tmp_path):
    """SIGTERM ends a study promptly with exit 143 and one line, its finished points kept."""
    out = tmp_path / "study"
    config = tmp_path / "study.yaml"
    config.write_text(textwrap.dedent(f"""\
        study: {{output: {out}, velocities: [0.5, 0.6], configurations: [PEA/SEA],
                 costs: [positive_motor_work], workers: 1}}
        problem: {{intervals: {{descent: 2, stance: 2, ascent: 2}}}}
        """))
    proc = subprocess.Popen([*COMMAND, "study", str(config)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        _started(proc, "study: ")
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
        took = time.monotonic() - t0
    finally:
        proc.kill()
    err = proc.stderr.read()
    assert proc.returncode == 143, err
    assert took < 10.0 and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


PARENT = """\
import os, sys, time
from monoped import signals
from monoped.config import config_from_dict
from monoped.study import make_executor
signals.install()
pool = make_executor(config_from_dict({"study": {"workers": 1}}))
print(pool.submit(os.getpid).result(), flush=True)
future = pool.submit(time.sleep, 120)
try:
    future.result()
finally:
    pool.shutdown()
"""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    status = Path(f"/proc/{pid}/stat")
    return not (status.exists() and status.read_text().split()[2] == "Z")


@pytest.mark.parametrize("signum", [signal.SIGKILL, signal.SIGTERM])
def test_study_workers_die_with_their_parent(signum):
    """kill -9 of the parent (nothing of it runs): the worker goes too (its death
    signal, its watchdog); SIGTERM: the parent kills its pool on the way out."""
    proc = subprocess.Popen([sys.executable, "-c", PARENT], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        worker = int(proc.stdout.readline())
        assert _alive(worker)
        time.sleep(0.5)
        proc.send_signal(signum)
        proc.wait(timeout=20)
        deadline = time.monotonic() + 10
        while _alive(worker) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _alive(worker)
    finally:
        proc.kill()


def test_a_resumed_study_never_shows_nan_for_the_time_left(tmp_path):
    """Points finished before a resume set no pace: the count says it is estimating
    (never ``~nan s left``) until a point of this launch is done, then a number."""
    from monoped.config import config_from_dict
    from monoped.study import InlineExecutor, StudyRun, point_dir

    config = config_from_dict({"study": {"velocities": [0.5, 0.6, 0.7],
                                         "configurations": ["PEA/SEA"],
                                         "costs": ["positive_motor_work"],
                                         "output": str(tmp_path)}})
    said: list[str] = []

    def finish(v: float) -> None:
        folder = point_dir(tmp_path, "PEA/SEA", "positive_motor_work", v)
        folder.mkdir(parents=True)
        (folder / "result.json").write_text(json.dumps({
            "configuration": {"hip": "PEA", "leg": "SEA"}, "cost": "positive_motor_work",
            "velocity": v, "status": "Solve_Succeeded", "certified": True, "cot": 0.2}))

    finish(0.5)                                     # from the launch before
    run = StudyRun(config, tmp_path, InlineExecutor(), said.append)
    run._count()
    finish(0.6)
    run.docs.clear()
    run.settled.add(("PEA/SEA", "positive_motor_work", 0.6))   # as _handle does
    run._count()
    assert said[0].startswith("1/3 points") and "nan" not in said[0], said
    assert said[1].startswith("2/3 points") and said[1].endswith(" s left"), said
    assert "nan" not in said[1]


@pytest.mark.slow
def test_a_run_warm_started_on_another_grid_solves_the_configs_grid(tmp_path):
    """Through the CLI: the result on 4/6/4 is interpolated onto the config's 2/2/2, the
    log says so, and result.json, its config and config.resolved.yaml all say 2/2/2."""
    import yaml

    warm = tmp_path / "warm" / "result.json"
    fake_result(warm, grid=(4, 6, 4))
    out = tmp_path / "out"
    result = cli("run", DEFAULT, "--out", str(out), "--warm-start", str(warm), *TINY,
                 "--set", "solver.max_iterations=3")
    assert result.returncode in (0, 4), result.stderr[-2000:]
    assert "interpolated in normalized time per phase onto the config's grid" in result.stdout
    doc = json.loads((out / "result.json").read_text())
    grid = {"descent": 2, "stance": 2, "ascent": 2}
    assert doc["intervals"] == grid and doc["config"]["problem"]["intervals"] == grid
    resolved = yaml.safe_load((out / "config.resolved.yaml").read_text())
    assert resolved["problem"]["intervals"] == grid
    assert not list(out.glob("*.tmp")) and not (out / ".monoped-opt.lock").exists()


def test_an_interrupt_raised_inside_a_c_callback_is_raised_again_after_it():
    """A signal arriving inside a ctypes callback (numba compiling through llvmlite) ends
    the run all the same: no "Exception ignored" traceback, Interrupted raised once the
    callback has returned."""
    import ctypes
    import io
    import signal as sig

    from monoped import signals

    old = {s: sig.getsignal(s) for s in signals.HANDLED}
    old_hook, old_err = sys.unraisablehook, sys.stderr
    try:
        signals.install()
        sys.stderr = io.StringIO()

        @ctypes.CFUNCTYPE(None)
        def callback():
            sig.raise_signal(sig.SIGTERM)

        with pytest.raises(signals.Interrupted) as caught:
            callback()
            for _ in range(1000):          # the re-delivered signal lands here
                time.sleep(0.001)
        assert caught.value.signum == sig.SIGTERM
        assert "Traceback" not in sys.stderr.getvalue()
    finally:
        sys.stderr = old_err
        sys.unraisablehook = old_hook
        for s, h in old.items():
            sig.signal(s, h)
        signals._received, signals._swallowed = None, False


@pytest.mark.parametrize("command", ["plot", "compare"])
def test_plot_and_compare_refuse_a_folder_they_cannot_write_to(tmp_path, monkeypatch, capsys,
                                                               command):
    """A study folder this user cannot write to (os.access: root writes anywhere, so the
    check is what is tested): exit 2 naming the folder, nothing drawn or written."""
    import monoped.cli as cli
    from monoped.studyindex import INDEX_FIELDS

    row = dict.fromkeys(INDEX_FIELDS, "")
    row.update({"configuration": "PEA/SEA", "cost": "positive_motor_work", "velocity": "0.5",
                "certified": "1", "cot": "0.2", "stride_time": "1.0"})
    (tmp_path / "index.csv").write_text(",".join(INDEX_FIELDS) + "\n" +
                                        ",".join(row[k] for k in INDEX_FIELDS) + "\n")
    before = listing(tmp_path)
    real = os.access
    monkeypatch.setattr(os, "access", lambda path, mode: False if str(path) == str(tmp_path)
                        else real(path, mode))
    assert cli.main([command, str(tmp_path)]) == cli.EXIT_USAGE
    err = capsys.readouterr().err
    assert "a folder this user can write to" in err and str(tmp_path) in err
    assert listing(tmp_path) == before

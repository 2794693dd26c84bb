"""A census of faults through the `monoped-opt` command line (issue 33): tracebacks, mixed
folders and lost optima, counted.

    python tests/helpers/fault_census.py [--quick] [--family NAME ...] [--kills N]

Each probe runs the command in a subprocess (with the solver replaced by a stand-in
where it would take minutes: tests/helpers/faultshim.py) and checks what it left:

* ``run-signals``, ``study-signals``: SIGTERM, SIGINT or SIGKILL right after each write
  into the output folder, in turn (every write; ``--quick``: a slice). After a SIGTERM or
  SIGINT: exit 143 / 130, one line, no traceback, the folder holding the old set or the
  new one whole (and the line saying which), nothing staged left. After a SIGKILL: the
  same once the folder's next owner has settled it; a study then resumed to its end
  with every point certified and none worse than it was when killed.
* ``run-late``: SIGTERM at random moments from a run's first line of output to its exit
  (its solve, commit, summary and end): exit 143, the line saying truthfully what the
  folder holds.
* ``study-kills``: a study (its tasks sleeping, so that the kills land anywhere) killed
  ``--kills`` times with kill -9 and as many with SIGTERM at random moments, each time
  resumed; nothing lost or mixed, and the last resume finishes every point.
* ``readers``: each file monoped-opt reads (the config, ``--set``, a warm start, a run's
  result.json and trajectory.npz, a study's index.csv and resolved config) empty,
  truncated, binary, of the wrong shape and holding NaN: exit 2, one line, the folder
  untouched; a study's damaged point files: the study finishes, every point certified,
  the damage named.
* ``places``: a study into another grid's folder, inside a study, into a run's folder; a
  run into a study's root or point folder: exit 2, untouched.
* ``unclear``: ``--out ''``, ``linear_solver: ma57``, ``1e3``, a malformed scheduler, an
  empty homotopy, YAML aliases, ``--set`` errors: exit 2 naming the right input (1e3: a
  number).
* ``early-signals``: SIGINT and SIGTERM 0 to 1 s after the start of a real run: exit
  130 / 143, no traceback.

Prints one line per family and the totals; exit status 1 if anything is bad.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SHIM = [sys.executable, str(ROOT / "tests" / "helpers" / "faultshim.py")]
SCRIPT = Path(sys.executable).with_name("monoped-opt")
CLI = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "monoped.cli"]
DEFAULT = str(ROOT / "configs" / "default.yaml")
STATUS = {signal.SIGTERM: 143, signal.SIGINT: 130, signal.SIGKILL: -9}
STAGED = (".new", ".tmp", ".monoped-opt.commit")
# the TINY run of tests/monoped/test_cli_faults.py: a real solve that starts at once
TINY = ["--set", "solver.starts=[{flight_time: 0.6}]",
        "--set", "problem.intervals={descent: 2, stance: 2, ascent: 2}",
        "--set", "certificate.refinements=0"]


@dataclass
class Outcome:
    """One probe: what came out, and what was wrong with it."""

    family: str
    probe: str
    status: int | None
    expected: tuple[int, ...]
    tracebacks: int = 0
    mixed: list[str] = field(default_factory=list)
    lost: list[str] = field(default_factory=list)
    touched: bool = False
    notes: list[str] = field(default_factory=list)
    # a signal outside the program's own life, counted apart: in Python's start-up before
    # the first line of monoped-opt's code could install its handlers (about 35 ms after
    # exec; SIGINT's KeyboardInterrupt, SIGTERM's default action), or after its exit
    # (os._exit: the kernel was tearing the process down; it ended with its own status)
    outside: str = ""

    @property
    def wrong_exit(self) -> bool:
        return self.status not in self.expected and not self.outside

    @property
    def bad(self) -> bool:
        return bool((self.tracebacks and not self.outside) or self.mixed or self.lost or
                    self.touched or self.wrong_exit or self.notes)

    def __str__(self) -> str:
        what = [f"exit {self.status} (expected {'/'.join(map(str, self.expected))})"]
        what += [f"{self.tracebacks} traceback(s)"] if self.tracebacks else []
        what += [f"mixed: {', '.join(self.mixed)}"] if self.mixed else []
        what += [f"lost: {', '.join(self.lost)}"] if self.lost else []
        what += ["folder touched"] if self.touched else []
        return f"{self.family} / {self.probe}: " + "; ".join(what + self.notes)


# -- running and looking -----------------------------------------------------------------------


def shim(args: list[str], cwd: Path, watch: Path | None = None, fault: str | None = None,
         env: dict[str, str] | None = None, timeout: float = 300
         ) -> subprocess.CompletedProcess:
    """monoped-opt ``args`` with the stand-in solver (tests/helpers/faultshim.py)."""
    e = {**os.environ, "FAULT_STAND_IN": "1", **(env or {})}
    if watch is not None:
        e["FAULT_WATCH"] = str(watch)
    if fault is not None:
        e["FAULT_SIGNAL"] = fault
    return subprocess.run([*SHIM, *args], cwd=cwd, env=e, capture_output=True, text=True,
                          timeout=timeout)


def cli(args: list[str], cwd: Path = ROOT, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


def listing(folder: Path) -> dict[str, bytes | None]:
    """Every file (its bytes) and folder (None) under ``folder``, by relative path."""
    if not folder.exists():
        return {}
    return {str(p.relative_to(folder)): None if p.is_dir() else p.read_bytes()
            for p in sorted(folder.rglob("*"))}


def tracebacks(done: subprocess.CompletedProcess) -> int:
    return (done.stderr or "").count("Traceback") + (done.stdout or "").count("Traceback")


def staged(folder: Path) -> list[str]:
    """Files a commit stages or journals, left under ``folder``."""
    return sorted(str(p.relative_to(folder)) for p in folder.rglob(".*")
                  if p.is_file() and p.name.endswith(STAGED))


def settle_tree(folder: Path) -> None:
    """What the next owner of each folder does: finish a commit a kill cut short."""
    try:
        from monoped.commit import settle
    except ImportError:             # a monoped-opt without commits (the census of its past)
        return

    for place in [folder, *(p for p in folder.rglob("*") if p.is_dir())]:
        settle(place)
    (folder / ".monoped-opt.lock").unlink(missing_ok=True)


def one_line(done: subprocess.CompletedProcess) -> list[str]:
    lines = [line for line in (done.stderr or "").strip().splitlines() if line]
    return [] if len(lines) == 1 else [f"{len(lines)} stderr lines: {done.stderr[-300:]!r}"]


# -- run: a signal after each write ------------------------------------------------------------

OLD_RUN = {"result.json": b'{"previous": true}\n', "config.resolved.yaml": b"old: config\n",
           "trajectory.npz": b"old motion"}


def count_writes(args: list[str], cwd: Path, watch: Path, prepare: Callable[[], None]) -> int:
    prepare()
    counter = cwd / "writes"
    done = shim(args, cwd, watch, env={"FAULT_COUNT": str(counter)})
    assert done.returncode in (0, 4), done.stderr
    return int(counter.read_text())


def _run_folder_state(out: Path) -> str:
    """"old", "new" or "mixed: ..." for a run folder after a fault."""
    now = {k: v for k, v in listing(out).items() if not k.startswith(".monoped-opt.lock")}
    if now == OLD_RUN:
        return "old"
    names = set(now)
    new = {"result.json", "config.resolved.yaml", "trajectory.npz"}
    if names == new and all(now[k] != OLD_RUN[k] for k in new):
        doc = json.loads(now["result.json"])
        return "new" if doc.get("certified") and doc.get("token") else "mixed: result"
    return "mixed: " + ", ".join(sorted(k for k in names | set(OLD_RUN)
                                        if now.get(k) != OLD_RUN.get(k)))


def run_signals(quick: bool) -> Iterator[Outcome]:
    with tempfile.TemporaryDirectory(prefix="census-run-") as tmp:
        cwd = Path(tmp)
        out = cwd / "out"

        def prepare() -> None:
            shutil.rmtree(out, ignore_errors=True)
            out.mkdir()
            for name, data in OLD_RUN.items():
                (out / name).write_bytes(data)

        args = ["run", DEFAULT, "--out", str(out)]
        n = count_writes(args, cwd, out, prepare)
        plan = [(s, k) for k in range(1, n + 1) for s in (signal.SIGTERM, signal.SIGINT,
                                                          signal.SIGKILL)]
        if quick:       # the lock, the staged files, the commit point, its renames, the end
            plan = [(signal.SIGTERM, k) for k in range(2, n + 1, 4)] + \
                [(signal.SIGINT, n // 2)] + [(signal.SIGKILL, k) for k in (n // 3, n - 3)]
        for signum, k in plan:
            prepare()
            done = shim(args, cwd, out, fault=f"{signal.Signals(signum).name}@{k}")
            o = Outcome("run-signals", f"{signal.Signals(signum).name} after write {k}/{n}",
                        done.returncode, (STATUS[signum],), tracebacks(done))
            if signum == signal.SIGKILL:
                settle_tree(out)
            else:
                o.notes += one_line(done)
                o.mixed += staged(out)
            state = _run_folder_state(out)
            if state.startswith("mixed"):
                o.mixed.append(f"{out.name}: {state}")
            if signum != signal.SIGKILL:
                says_new = "holds this run's result" in done.stderr
                says_old = "as it was before the run" in done.stderr
                if (state, says_new, says_old) not in (("new", True, False),
                                                      ("old", False, True)):
                    o.notes.append(f"the folder is {state}, the message: {done.stderr!r}")
            yield o


def run_late(quick: bool) -> Iterator[Outcome]:
    """SIGTERM at random moments from a run's first line of output (the folder held, the
    problem described) to its exit: its solve, its commit, its summary, its end."""
    rng = random.Random(34)
    with tempfile.TemporaryDirectory(prefix="census-late-") as tmp:
        cwd = Path(tmp)
        out = cwd / "out"
        args = [*SHIM, "run", DEFAULT, "--out", str(out)]
        env = {**os.environ, "FAULT_STAND_IN": "1", "PYTHONUNBUFFERED": "1"}

        def start() -> subprocess.Popen:
            proc = subprocess.Popen(args, cwd=cwd, env=env, stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, text=True)
            proc.stdout.readline()
            return proc

        proc = start()
        t0 = time.monotonic()
        proc.communicate(timeout=60)
        span = time.monotonic() - t0
        for i in range(3 if quick else 20):
            shutil.rmtree(out, ignore_errors=True)
            proc = start()
            at = rng.uniform(0.0, 1.1 * span)
            time.sleep(at)
            alive = proc.poll() is None
            proc.send_signal(signal.SIGTERM)
            sent = time.monotonic()
            printed, err = proc.communicate(timeout=60)
            o = Outcome("run-late", f"SIGTERM #{i + 1} {at:.3f} s after its first line "
                        f"(of {span:.3f} s)", proc.returncode, (143,) if alive else (0, 143),
                        err.count("Traceback"))
            if proc.returncode == 0 and time.monotonic() - sent < 0.05 and \
                    "written: " in printed:
                o.outside = "exiting"       # it had finished, printed all, and was ending
            if proc.returncode == 143:
                says_new = "holds this run's result" in err
                state = _run_folder_state(out) if listing(out) else "old"
                if says_new != (state == "new"):
                    o.notes.append(f"the folder is {state}, the message: {err!r}")
            yield o


# -- study: a signal after each write, then a resume -----------------------------------------

STUDY_SPEEDS = [0.5, 0.6, 0.7]


def study_config(cwd: Path, out: Path, speeds: list[float] = STUDY_SPEEDS) -> Path:
    path = cwd / "study.yaml"
    path.write_text(json.dumps({
        "study": {"output": str(out), "velocities": speeds, "configurations": ["PEA/SEA"],
                  "costs": ["positive_motor_work"], "start_velocity": speeds[len(speeds) // 2],
                  "workers": 1},
        "problem": {"intervals": {"descent": 2, "stance": 2, "ascent": 2}}}))
    return path


def point_states(out: Path) -> tuple[dict[str, float], list[str]]:
    """Each point's certified COT, and the folders whose files do not agree (a result
    whose trajectory, motion or attempts are another's, or missing)."""
    import numpy as np

    cots, mixed = {}, []
    for result in sorted(out.glob("*/v*/result.json")):
        folder = result.parent
        name = f"{folder.parent.name}/{folder.name}"
        try:
            doc = json.loads(result.read_text())
            token = doc["token"]
            motion = json.loads((folder / "motion.json").read_text())
            with np.load(folder / "trajectory.npz") as npz:
                trajectory = str(npz["token"])
            labels = [a["label"] for a in json.loads((folder / "attempts.json").read_text())]
        except (OSError, ValueError, KeyError) as err:
            mixed.append(f"{name} ({type(err).__name__}: {err})")
            continue
        if not (motion["sensitivities"]["token"] == trajectory == token) or \
                doc.get("start") not in labels:
            mixed.append(f"{name} (files of different sets)")
        elif doc.get("certified"):
            cots[name] = doc["cot"]
    return cots, mixed


def _finished_study(out: Path, done: subprocess.CompletedProcess, before: dict[str, float],
                    o: Outcome, speeds: list[float] = STUDY_SPEEDS) -> None:
    """After the resume: it ended, every point certified, none worse than before."""
    o.tracebacks += tracebacks(done)
    if done.returncode != 0:
        o.notes.append(f"the resume exited {done.returncode}: {done.stderr[-300:]!r}")
    cots, mixed = point_states(out)
    o.mixed += mixed + staged(out)
    for name, cot in before.items():
        if name not in cots or cots[name] > cot + 1e-12:
            o.lost.append(f"{name} (COT {cot} before, {cots.get(name)} after)")
    if len(cots) != len(speeds):
        o.lost.append(f"{len(speeds) - len(cots)} point(s) without a certified result")


def study_signals(quick: bool) -> Iterator[Outcome]:
    with tempfile.TemporaryDirectory(prefix="census-study-") as tmp:
        cwd = Path(tmp)
        out = cwd / "out"
        config = study_config(cwd, out)

        def prepare() -> None:
            shutil.rmtree(out, ignore_errors=True)

        args = ["study", str(config)]
        n = count_writes(args, cwd, out, prepare)
        plan = [(s, k) for k in range(1, n + 1) for s in (signal.SIGTERM, signal.SIGINT,
                                                          signal.SIGKILL)]
        if quick:       # the study's record, a point's commit, an index row, the end
            plan = [(signal.SIGTERM, round(f * n)) for f in (0.08, 0.25, 0.96)] + \
                [(signal.SIGKILL, round(0.2 * n))]
        for signum, k in plan:
            prepare()
            done = shim(args, cwd, out, fault=f"{signal.Signals(signum).name}@{k}")
            o = Outcome("study-signals", f"{signal.Signals(signum).name} after write {k}/{n}",
                        done.returncode, (STATUS[signum],), tracebacks(done))
            if signum != signal.SIGKILL:
                o.notes += one_line(done)
                o.mixed += staged(out)
            else:
                settle_tree(out)
            before, mixed = point_states(out)
            o.mixed += mixed
            _finished_study(out, shim(args, cwd), before, o)
            yield o


def study_kills(kills: int, per_round: int = 5) -> Iterator[Outcome]:
    """Random moments of a study with sleeping tasks, kill -9 and SIGTERM: rounds of
    ``per_round`` launches, each killed, from an empty folder, then one resume to the end;
    a point certified once stays certified, at no higher COT."""
    speeds = [0.3, 0.4, 0.5, 0.6, 0.7, 0.8]
    rng = random.Random(33)
    with tempfile.TemporaryDirectory(prefix="census-kills-") as tmp:
        cwd = Path(tmp)
        out = cwd / "out"
        config = study_config(cwd, out, speeds)
        env = {**os.environ, "FAULT_STAND_IN": "1", "FAULT_SLEEP": "0.05"}
        t0 = time.monotonic()
        whole = shim(["study", str(config)], cwd, env={"FAULT_SLEEP": "0.05"})
        span = time.monotonic() - t0
        assert whole.returncode == 0, whole.stderr
        for signum in (signal.SIGKILL, signal.SIGTERM):
            done_kills = 0
            while done_kills < kills:
                shutil.rmtree(out, ignore_errors=True)
                seen: dict[str, float] = {}
                for _ in range(min(per_round, kills - done_kills)):
                    done_kills += 1
                    proc = subprocess.Popen([*SHIM, "study", str(config)], cwd=cwd, env=env,
                                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                            text=True)
                    at = rng.uniform(0.0, span)
                    time.sleep(at)
                    alive = proc.poll() is None
                    proc.send_signal(signum)
                    _, err = proc.communicate(timeout=60)
                    expected = (STATUS[signum],) if alive else (0, STATUS[signum])
                    o = Outcome("study-kills", f"{signal.Signals(signum).name} #{done_kills} "
                                f"at {at:.2f} s", proc.returncode, expected,
                                err.count("Traceback"))
                    if at < 0.1 and proc.returncode == -int(signum):
                        o.outside = "start-up"      # SIGTERM's default, before any line
                    if signum == signal.SIGKILL:
                        settle_tree(out)
                    cots, mixed = point_states(out)
                    o.mixed += mixed
                    o.lost += [f"{n} (COT {c} before, {cots.get(n)} after)"
                               for n, c in seen.items() if cots.get(n, math.inf) > c + 1e-12]
                    seen.update({n: min(c, seen.get(n, c)) for n, c in cots.items()})
                    yield o
                last = Outcome("study-kills", f"resume after {signal.Signals(signum).name} "
                               f"#{done_kills}", 0, (0,))
                _finished_study(out, shim(["study", str(config)], cwd), seen, last, speeds)
                yield last


# -- readers -----------------------------------------------------------------------------------

def _result_doc() -> dict:
    """A run's certified result (the stand-in's) and its trajectory, made once."""
    tmp = Path(tempfile.mkdtemp(prefix="census-result-"))
    done = shim(["run", DEFAULT, "--out", str(tmp / "out")], tmp)
    assert done.returncode == 0, done.stderr
    return {"folder": tmp / "out", "result": json.loads((tmp / "out/result.json").read_text())}


def _variants(good: bytes, nan: bytes, wrong: bytes) -> dict[str, bytes]:
    return {"empty": b"", "truncated": good[: len(good) // 2],
            "binary": bytes(range(256)) * 4, "wrong shape": wrong, "NaN": nan}


def _pick(quick: bool, cases: dict, keep: tuple[str, ...]) -> dict:
    """``cases``, or with ``quick`` those named in ``keep``."""
    return {k: v for k, v in cases.items() if not quick or k in keep}


def _expect_2(family: str, probe: str, done: subprocess.CompletedProcess, folder: Path,
              before: dict, names: tuple[str, ...] = ()) -> Outcome:
    o = Outcome(family, probe, done.returncode, (2,), tracebacks(done))
    o.notes += one_line(done)
    if done.returncode == 2:
        line = done.stderr.strip()
        o.notes += [f"the line does not name {n!r}: {line}" for n in names if n not in line]
    o.touched = listing(folder) != before
    return o


def readers(quick: bool) -> Iterator[Outcome]:
    made = _result_doc()
    doc, run_folder = made["result"], made["folder"]
    with tempfile.TemporaryDirectory(prefix="census-readers-") as tmp:
        cwd = Path(tmp)
        yield from _config_readers(cwd, quick)
        yield from _warm_start_readers(cwd, doc, quick)
        yield from _run_folder_readers(cwd, run_folder, quick)
        yield from _index_readers(cwd, quick)
        yield from _point_readers(cwd, quick)
    shutil.rmtree(run_folder.parent, ignore_errors=True)


def _config_readers(cwd: Path, quick: bool) -> Iterator[Outcome]:
    good = Path(DEFAULT).read_bytes()
    out = cwd / "never"
    variants = _variants(good, b"problem: {velocity: .nan}\n", b"- problem\n- solver\n")
    variants.pop("empty")                # an empty config is every default: valid
    for kind, data in _pick(quick, variants, ("truncated", "NaN")).items():
        path = cwd / "config.yaml"
        path.write_bytes(data)
        for command in ("run",) if quick else ("run", "study"):
            done = cli([command, str(path), *(["--out", str(out)] if command == "run" else
                                              [])], cwd)
            yield _expect_2("readers", f"config {kind} ({command})", done, out, {},
                            (str(path),))
    sets = {"empty": "problem.velocity=", "truncated": "problem.intervals={a",
            "binary": "problem.cost=\x01\x02", "NaN": "problem.velocity=.nan",
            "wrong shape": "problem.intervals=[1, 2]", "no value": "problem"}
    for kind, item in _pick(quick, sets, ("binary", "wrong shape")).items():
        done = cli(["run", DEFAULT, "--out", str(out), "--set", item], cwd)
        yield _expect_2("readers", f"--set {kind}", done, out, {}, ("--set",))


def _warm_start_readers(cwd: Path, doc: dict, quick: bool) -> Iterator[Outcome]:
    good = json.dumps(doc).encode()
    nan = json.loads(good)
    nan["solution"]["phases"]["stance"]["states"][1][2] = float("nan")
    ragged = json.loads(good)
    ragged["solution"]["phases"]["descent"]["states"][1] = [0.5]
    flat = json.loads(good)
    flat["solution"]["phases"]["ascent"]["controls"] = [0.1, 0.2, 0.3]
    out = cwd / "never"
    variants = _variants(good, json.dumps(nan).encode(), json.dumps(ragged).encode())
    variants["wrong shape (a flat list)"] = json.dumps(flat).encode()
    variants["wrong shape (durations a list)"] = json.dumps(
        {**doc, "solution": {**doc["solution"], "durations": [0.3, 0.3]}}).encode()
    for kind, data in _pick(quick, variants, ("truncated", "NaN", "wrong shape")).items():
        warm = cwd / "warm" / "result.json"
        warm.parent.mkdir(exist_ok=True)
        warm.write_bytes(data)
        done = cli(["run", DEFAULT, "--out", str(out), "--warm-start", str(warm)], cwd)
        yield _expect_2("readers", f"warm start {kind}", done, out, {}, (str(warm),))


def _run_folder_readers(cwd: Path, run_folder: Path, quick: bool) -> Iterator[Outcome]:
    import io

    import numpy as np

    good = (run_folder / "result.json").read_bytes()
    doc = json.loads(good)
    nan = {**doc, "velocity": float("nan")}
    traj = (run_folder / "trajectory.npz").read_bytes()
    with np.load(io.BytesIO(traj)) as npz:
        arrays = {k: npz[k] for k in npz.files}

    def npz_bytes(**change: object) -> bytes:
        buf = io.BytesIO()
        np.savez(buf, **{**arrays, **change})
        return buf.getvalue()

    cases = [("result.json", k, d) for k, d in _variants(
        good, json.dumps(nan).encode(), json.dumps({**doc, "coordinates": 3}).encode()).items()]
    cases.append(("result.json", "{}", b"{}"))
    x_nan = arrays["x"].copy()
    x_nan[2, 1] = np.nan
    cases += [("trajectory.npz", k, d) for k, d in _variants(
        traj, npz_bytes(x=x_nan), npz_bytes(x=arrays["x"][:, 0])).items()]
    keep = {("result.json", "{}"), ("trajectory.npz", "NaN"), ("trajectory.npz", "wrong shape")}
    for name, kind, data in cases:
        if quick and (name, kind) not in keep:
            continue
        folder = cwd / "runfolder"
        shutil.rmtree(folder, ignore_errors=True)
        shutil.copytree(run_folder, folder)
        (folder / name).write_bytes(data)
        before = listing(folder)
        yield _expect_2("readers", f"plot: {name} {kind}", cli(["plot", str(folder)], cwd),
                        folder, before, (name,))
    folder = cwd / "runfolder"
    shutil.rmtree(folder, ignore_errors=True)
    shutil.copytree(run_folder, folder)
    before = listing(folder)
    folder.chmod(0o555)
    try:
        done = cli(["plot", str(folder)], cwd)
        if os.geteuid() != 0:               # root writes anywhere: nothing to refuse
            yield _expect_2("readers", "plot: a read-only run folder", done, folder, before)
    finally:
        folder.chmod(0o755)


def _index_readers(cwd: Path, quick: bool) -> Iterator[Outcome]:
    from monoped.studyindex import INDEX_FIELDS

    header = ",".join(INDEX_FIELDS)
    row = {k: "" for k in INDEX_FIELDS}
    row.update({"configuration": "PEA/SEA", "cost": "positive_motor_work", "velocity": "0.5",
                "status": "Solve_Succeeded", "certified": "1", "cot": "0.2",
                "stride_time": "1.0"})
    line = ",".join(row[k] for k in INDEX_FIELDS)
    good = f"{header}\n{line}\n".encode()
    nan = f"{header}\n{line.replace(',0.2,', ',nan,', 1)}\n".encode()
    wrong = b"configuration,cost\nPEA/SEA,positive_motor_work\n"
    variants = _variants(good, nan, wrong)
    variants["a row with more values"] = f"{header}\n{line},extra\n".encode()
    variants["velocity not a number"] = f"{header}\n{line.replace(',0.5,', ',fast,', 1)}\n" \
        .encode()
    keep = {("empty", "plot"), ("NaN", "plot"), ("truncated", "compare")}
    for kind, data in variants.items():
        for command in ("plot", "compare"):
            if quick and (kind, command) not in keep:
                continue
            folder = cwd / "studyfolder"
            shutil.rmtree(folder, ignore_errors=True)
            folder.mkdir()
            (folder / "index.csv").write_bytes(data)
            before = listing(folder)
            yield _expect_2("readers", f"{command}: index.csv {kind}",
                            cli([command, str(folder)], cwd), folder, before, ("index.csv",))
    for kind, data in (("truncated", b'{"model": {"hip"'), ("wrong shape", b'{"model": 3}')):
        folder = cwd / "studyfolder"
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir()
        (folder / "index.csv").write_bytes(good)
        (folder / "config.resolved.json").write_bytes(data)
        before = listing(folder)
        yield _expect_2("readers", f"compare: config.resolved.json {kind}",
                        cli(["compare", str(folder)], cwd), folder, before,
                        ("config.resolved.json",))


def _point_readers(cwd: Path, quick: bool) -> Iterator[Outcome]:
    """A finished study's point files damaged, then the study resumed."""
    out = cwd / "points"
    config = study_config(cwd, out)
    first = shim(["study", str(config)], cwd)
    assert first.returncode == 0, first.stderr
    pristine = cwd / "pristine"
    shutil.copytree(out, pristine)
    folder = "pea_sea_positive_motor_work/v0.700"
    files = ["result.json", "attempts.json", "motion.json", "../../index.csv",
             "../../timing.json"]
    keep = {("result.json", "truncated"), ("attempts.json", "binary"),
            ("../../index.csv", "NaN")}
    for name in files:
        good = (pristine / folder / name).read_bytes()
        doc = json.loads(good) if name.endswith(".json") else None
        if isinstance(doc, dict):
            nan = json.dumps({**doc, **({"velocity": float("nan")} if "velocity" in doc
                                        else {"launches": float("nan")})}).encode()
        elif isinstance(doc, list):
            nan = json.dumps([{**doc[0], "certified": float("nan")}]).encode()
        else:
            nan = re.sub(rb",1,0\.2[0-9]*,", b",1,nan,", good, count=1)
        for kind, data in _variants(good, nan, b"[1, 2]" if name != "attempts.json"
                                    else b'{"a": 1}').items():
            if quick and (name, kind) not in keep:
                continue
            shutil.rmtree(out)
            shutil.copytree(pristine, out)
            (out / folder / name).write_bytes(data)
            done = shim(["study", str(config)], cwd)
            o = Outcome("readers", f"resume with {Path(name).name} {kind}", done.returncode,
                        (0,), tracebacks(done))
            if Path(name).name not in done.stdout:
                o.notes.append(f"the damage to {name} is not named")
            cots, mixed = point_states(out)
            o.mixed += mixed
            if len(cots) != len(STUDY_SPEEDS):
                o.lost.append(f"{len(STUDY_SPEEDS) - len(cots)} point(s) uncertified")
            yield o


# -- places and the unclear cases --------------------------------------------------------------


def places(quick: bool) -> Iterator[Outcome]:
    with tempfile.TemporaryDirectory(prefix="census-places-") as tmp:
        cwd = Path(tmp)
        out = cwd / "study"
        config = study_config(cwd, out)
        assert shim(["study", str(config)], cwd).returncode == 0
        before = listing(out)
        point = out / "pea_sea_positive_motor_work" / "v0.600"
        cases = [
            ("study of another grid", ["study", str(config), "--set",
                                       "problem.intervals={descent: 3, stance: 3, ascent: 3}"]),
            ("study of another model", ["study", str(config), "--set",
                                        "model.parameters.zeta_l=0.3"]),
            ("study inside a study", ["study", str(config), "--set",
                                      f"study.output={point}"]),
            ("run into a study's root", ["run", DEFAULT, "--out", str(out)]),
            ("run into a point folder", ["run", DEFAULT, "--out", str(point)]),
            ("run below a point folder", ["run", DEFAULT, "--out", str(point / "x")]),
        ]
        if quick:
            cases = [cases[0], cases[4]]
        for probe, args in cases:
            before = listing(out)
            yield _expect_2("places", probe, shim(args, cwd), out, before)
        run = cwd / "run"
        assert shim(["run", DEFAULT, "--out", str(run)], cwd).returncode == 0
        before = listing(run)
        yield _expect_2("places", "study into a run's folder",
                        shim(["study", str(config), "--set", f"study.output={run}"], cwd),
                        run, before)


def unclear(quick: bool) -> Iterator[Outcome]:
    with tempfile.TemporaryDirectory(prefix="census-unclear-") as tmp:
        cwd = Path(tmp)
        out = cwd / "out"
        cases = [
            ("--out ''", ["run", DEFAULT, "--out", ""], ("--out",)),
            ("linear_solver: ma57", ["run", DEFAULT, "--out", str(out), "--set",
                                     "solver.options={linear_solver: ma57}"],
             ("solver.options.linear_solver", "ma57")),
            ("an unknown Ipopt option", ["run", DEFAULT, "--out", str(out), "--set",
                                         "solver.options={tol_typo: 1.0}"], ("tol_typo",)),
            ("study.scheduler not an address", ["study", DEFAULT, "--set",
                                                "study.scheduler=not an address"],
             ("study.scheduler",)),
            ("an empty homotopy", ["run", DEFAULT, "--out", str(out), "--set",
                                   "solver.homotopy=[]"], ("solver.homotopy",)),
            ("a --set the file does not explain", ["run", DEFAULT, "--out", str(out), "--set",
                                                   "study.velocities.start=5"],
             ("--set study.velocities.start=5",)),
            ("a recursive YAML alias", ["run", DEFAULT, "--out", str(out), "--set",
                                        "solver.starts=&a [*a]"], ("alias",)),
        ]
        for probe, args, names in cases:
            yield _expect_2("unclear", probe, cli(args, cwd), out, {}, names)
        bomb = cwd / "bomb.yaml"
        levels = ["a0: &a0 [1, 2, 3, 4, 5, 6, 7, 8, 9]"] + [
            f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 9)]
        bomb.write_text("\n".join(levels) + "\n")
        yield _expect_2("unclear", "a YAML alias bomb", cli(["run", str(bomb), "--out",
                                                               str(out)], cwd), out, {},
                        ("aliases",))
        done = shim(["run", DEFAULT, "--out", str(out), "--set", "problem.velocity=1e0"], cwd)
        o = Outcome("unclear", "1e0 is a number", done.returncode, (0,), tracebacks(done))
        if "velocity v = 1.0" not in done.stdout:
            o.notes.append("the run did not read 1e0 as 1.0")
        yield o


def early_signals(quick: bool) -> Iterator[Outcome]:
    """A real run (TINY) signalled in its first second."""
    times = [0.0, 0.1, 0.4] if quick else [i / 40 for i in range(41)]
    with tempfile.TemporaryDirectory(prefix="census-early-") as tmp:
        cwd = Path(tmp)
        for signum in (signal.SIGINT, signal.SIGTERM):
            for t in times:
                out = cwd / "out"
                proc = subprocess.Popen([*CLI, "run", DEFAULT, "--out", str(out), *TINY],
                                        cwd=cwd, stdout=subprocess.PIPE,
                                        stderr=subprocess.PIPE, text=True)
                time.sleep(t)
                proc.send_signal(signum)
                _, err = proc.communicate(timeout=120)
                # before the interpreter has its own handlers, the signal's default
                # action ends it (-2, -15): no traceback either
                o = Outcome("early-signals", f"{signal.Signals(signum).name} at {t:.2f} s",
                            proc.returncode, (STATUS[signum], -int(signum)),
                            err.count("Traceback"))
                if "KeyboardInterrupt" in err and f"{os.sep}monoped{os.sep}" not in err:
                    o.outside = "start-up"
                if out.exists() and listing(out):
                    o.touched = True
                yield o


FAMILIES: dict[str, Callable[..., Iterator[Outcome]]] = {
    "run-signals": run_signals, "run-late": run_late, "study-signals": study_signals,
    "readers": readers,
    "places": places, "unclear": unclear, "early-signals": early_signals,
}


def census(families: list[str], quick: bool, kills: int,
           say: Callable[[str], None] = print) -> list[Outcome]:
    """Every probe of ``families`` (``study-kills``: ``kills`` of each signal)."""
    outcomes = []
    for name in families:
        t0 = time.monotonic()
        probes = study_kills(kills) if name == "study-kills" else FAMILIES[name](quick)
        got = list(probes)
        outcomes += got
        say(summary_line(name, got) + f" ({time.monotonic() - t0:.0f} s)")
        for o in got:
            if o.bad:
                say(f"  BAD {o}")
    return outcomes


def summary_line(name: str, outcomes: list[Outcome]) -> str:
    return (f"{name}: {len(outcomes)} probes, "
            f"{sum(o.tracebacks for o in outcomes if not o.outside)} tracebacks, "
            f"{sum(bool(o.mixed) for o in outcomes)} mixed folders, "
            f"{sum(len(o.lost) for o in outcomes)} lost optima, "
            f"{sum(o.wrong_exit for o in outcomes)} wrong exit statuses, "
            f"{sum(o.touched for o in outcomes)} folders touched, "
            f"{sum(bool(o.notes) for o in outcomes)} other faults" +
            "".join(f" ({n} signal(s) outside the program: {kind})" for kind in (
                "start-up", "exiting") if (n := sum(o.outside == kind for o in outcomes))))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="a slice of each family")
    ap.add_argument("--family", action="append", choices=[*FAMILIES, "study-kills"])
    ap.add_argument("--kills", type=int, default=20, help="kills of each signal "
                    "(study-kills)")
    a = ap.parse_args()
    families = a.family or [*FAMILIES, "study-kills"]
    outcomes = census(families, a.quick, a.kills)
    print(summary_line("total", outcomes))
    return 1 if any(o.bad for o in outcomes) else 0


if __name__ == "__main__":
    sys.exit(main())

"""Output folders (monoped/outdir.py, monoped/commit.py): a result set goes in whole or
not at all, a commit a kill cut short is finished by the folder's next owner and refused
by a reader until then, a lock covers its folder's tree, and a study folder knows what
it is a study of."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import pytest

from monoped import commit, outdir, signals
from monoped.config import ConfigError, config_from_dict


def names(folder):
    return sorted(p.name for p in folder.iterdir())


def test_a_commit_killed_after_its_journal_is_finished_by_the_next_owner(tmp_path):
    """kill -9 between the commit point (the journal) and the renames: the folder holds
    the journal and the staged files; a reader refuses it by name, the next owner
    (claim) puts the whole set in place."""
    (tmp_path / "result.json").write_text("old")
    (tmp_path / "trajectory.npz").write_text("old motion")
    code = (f"import os\nfrom monoped import commit\ncommit._apply = lambda *a: "
            f"os.kill(os.getpid(), 9)\ncommit.commit(__import__('pathlib').Path("
            f"{str(tmp_path)!r}), {{'trajectory.npz': b'new motion', 'result.json': "
            f"b'new'}})")
    done = subprocess.run([sys.executable, "-c", code])
    assert done.returncode == -signal.SIGKILL
    assert (tmp_path / commit.JOURNAL).exists()
    assert (tmp_path / "result.json").read_text() == "old"
    with pytest.raises(commit.Unsettled):
        commit.check_settled(tmp_path, wait=0.1)
    with outdir.claim(tmp_path, "--out") as lock:
        assert "finished the commit of trajectory.npz, result.json" in lock.settled
    assert names(tmp_path) == ["result.json", "trajectory.npz"]
    assert (tmp_path / "result.json").read_text() == "new"
    assert (tmp_path / "trajectory.npz").read_text() == "new motion"
    commit.check_settled(tmp_path)


def test_a_signal_during_a_commit_is_raised_once_the_set_is_in_place(tmp_path):
    """SIGTERM while the set is renamed into place: the set goes in whole, then the
    signal is raised; a signal while the files are staged leaves the folder as it was."""
    (tmp_path / "result.json").write_text("old")
    old = {s: signal.getsignal(s) for s in signals.HANDLED}
    renames = commit._apply

    def interrupted_apply(folder, staged):
        os.kill(os.getpid(), signal.SIGTERM)       # lands between the renames
        renames(folder, staged)

    try:
        signals.install()
        commit._apply = interrupted_apply
        with pytest.raises(signals.Interrupted):
            commit.commit(tmp_path, {"trajectory.npz": b"new motion", "result.json": b"new"})
        assert names(tmp_path) == ["result.json", "trajectory.npz"]
        assert (tmp_path / "result.json").read_text() == "new"
        commit._apply = renames
        signals.restore(old)
        signals.install()

        def staging(fh):
            os.kill(os.getpid(), signal.SIGTERM)
            fh.write(b"never")

        with pytest.raises(signals.Interrupted):
            commit.commit(tmp_path, {"trajectory.npz": staging, "result.json": b"newer"})
        assert names(tmp_path) == ["result.json", "trajectory.npz"]
        assert (tmp_path / "result.json").read_text() == "new"
    finally:
        commit._apply = renames
        signals.restore(old)


def test_a_lock_covers_its_folders_tree(tmp_path):
    """A folder below one another live process holds is refused, naming the holder."""
    top = tmp_path / "study"
    top.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (top / outdir.LOCK_NAME).write_text(json.dumps({
            "pid": holder.pid, "host": os.uname().nodename, "command": "monoped-opt study",
            "since": "now"}))
        with pytest.raises(ConfigError) as err:
            outdir.claim(top / "chain" / "v1.025", "--out")
        assert f"inside {top}" in str(err.value) and f"pid {holder.pid}" in str(err.value)
    finally:
        holder.kill()
        holder.wait()
    with outdir.claim(top / "chain" / "v1.025", "--out"):     # its holder gone
        pass


def test_a_study_folder_refuses_a_study_of_another_model_or_grid(tmp_path):
    """The record names the model and problem; another grid, another fixed parameter or
    another integrator is refused naming the key; another solver setting, cost or speed
    list is the same study; a record of an older version lacking a key counts its
    default."""
    base = {"study": {"output": str(tmp_path)}}
    config = config_from_dict(base)
    outdir.record_study(tmp_path, config)
    outdir.check_study_identity(tmp_path, "study.output", config_from_dict(
        {**base, "solver": {"tolerance": 1e-7}, "study": {"output": str(tmp_path),
                                                          "costs": ["electrical_losses"]}}))
    for change, key in (({"problem": {"intervals": {"stance": 6}}}, "problem.intervals.stance"),
                        ({"model": {"parameters": {"zeta_l": 0.3}}}, "model.parameters"),
                        ({"problem": {"integrator": {"scheme": "rk4"}}},
                         "problem.integrator.scheme")):
        with pytest.raises(ConfigError) as err:
            outdir.check_study_identity(tmp_path, "study.output",
                                        config_from_dict({**base, **change}))
        assert f"with {key} = " in str(err.value)
    record = json.loads((tmp_path / outdir.STUDY_FILE).read_text())
    del record["identity"]["problem"]["smoothing"]          # written before the key existed
    (tmp_path / outdir.STUDY_FILE).write_text(json.dumps(record))
    outdir.check_study_identity(tmp_path, "study.output", config)


def test_runs_and_studies_keep_out_of_each_others_folders(tmp_path):
    study, run = tmp_path / "study", tmp_path / "run"
    outdir.record_study(study, config_from_dict({}))
    run.mkdir()
    (run / "result.json").write_text("{}")
    for folder in (study, study / "pea_sea_positive_motor_work" / "v1.025"):
        with pytest.raises(ConfigError, match="part of the study"):
            outdir.check_run_place(folder, "--out")
    outdir.check_run_place(run, "--out")
    with pytest.raises(ConfigError, match="the folder of a run"):
        outdir.check_study_place(run, "study.output")
    with pytest.raises(ConfigError, match="inside the study"):
        outdir.check_study_place(study / "pea_sea_positive_motor_work", "study.output")
    outdir.check_study_place(study, "study.output")

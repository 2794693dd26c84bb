"""Output folders: checked before anything is written, owned by one run or study at a
time, knowing what they hold, and written one result set at a time.

A folder is owned through a lock file inside it (:data:`LOCK_NAME`, JSON naming the
holder's pid, host, command and start time), created in one step (a hard link of a fully
written file), so two processes cannot both hold it. A lock covers the folder's whole
tree: a run or study into a folder another live process holds, or into any folder below
one, is a user error naming the holder; a lock left by a process that died (kill -9) is
taken over when its pid is no longer alive on this host, and the commit it may have cut
short is finished (:func:`monoped.commit.settle`).

A study's folder records what it is a study of (:data:`STUDY_FILE`: its model and its
problem but for the cost and speed of each point, which its point folders name), so a
study of another model, grid or problem into it is refused, as is a run into any part of
a study's folder (a run's result there would be taken for a point's). :func:`write_files`
puts a set of files in together (:func:`monoped.commit.commit`).
"""

from __future__ import annotations

import atexit
import hashlib
import json
import os
import socket
import sys
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from monoped import commit as _commit
from monoped.commit import alive
from monoped.config import Config, ConfigError, config_to_dict
from monoped.studyfolder import (
    INDEX_FILE,
    RESOLVED_CONFIG_FILE,
    RESULT_FILE,
    RUN_CONFIG_FILE,
    STUDY_FILE,
    StudyFolder,
)

LOCK_NAME = ".monoped-opt.lock"
# what makes a folder a study's: its record, or (written before the record existed) its
# resolved config or its index
STUDY_SIGNS = (STUDY_FILE, RESOLVED_CONFIG_FILE, INDEX_FILE)
RUN_SIGNS = (RESULT_FILE, RUN_CONFIG_FILE)
NEW_FOLDER = "a new folder (--set study.output=...)"

Writer = _commit.Writer


def check_folder(folder: Path, key: str, files: Iterable[str] = ()) -> None:
    """Raise a `ConfigError` (naming ``key``, e.g. ``--out`` or ``study.output``) unless
    ``folder`` is a folder, or a path where one can be made, and none of ``files`` in it
    is a directory. Writes nothing."""
    if folder.exists() and not folder.is_dir():
        raise ConfigError(str(folder), key, "a folder (or a path where one can be made)",
                          "<an existing file>")
    place = folder
    while not place.exists() and place.parent != place:
        place = place.parent
    if not place.is_dir():
        raise ConfigError(str(folder), key, "a path under a folder", f"<{place} is a file>")
    if not os.access(place, os.W_OK | os.X_OK):
        raise ConfigError(str(folder), key, "a place this user can write to",
                          f"<{place} is not writable>")
    for name in files:
        if (folder / name).is_dir():
            raise ConfigError(str(folder / name), key, f"{name} to be a file (or absent)",
                              "<a directory>")


def _holder(lock: Path) -> dict | None:
    try:
        data = json.loads(lock.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _live_holder(lock: Path) -> dict | None:
    """The holder of ``lock`` if it is another live process (None: free, ours, or dead)."""
    holder = _holder(lock)
    if holder is None:
        return None
    pid, host = holder.get("pid"), holder.get("host")
    if pid == os.getpid() and host == socket.gethostname():
        return None
    if host == socket.gethostname() and isinstance(pid, int) and not alive(pid):
        return None
    return holder


def _held(holder: dict, where: str = "") -> str:
    return (f"<{where}held by pid {holder.get('pid')} on {holder.get('host')} since "
            f"{holder.get('since')}: {holder.get('command')}>")


def _ancestors(folder: Path) -> list[Path]:
    return list(Path(os.path.abspath(folder)).parents)


def check_ancestors(folder: Path, key: str) -> None:
    """A `ConfigError` when a folder above ``folder`` is held by another live process:
    its lock covers its whole tree."""
    for above in _ancestors(folder):
        holder = _live_holder(above / LOCK_NAME)
        if holder is not None:
            raise ConfigError(str(folder), key, "a folder no other run or study is writing "
                              "to", _held(holder, f"inside {above}, "))


class FolderLock:
    """Ownership of an output folder (module docstring); :meth:`release` (or leaving the
    ``with`` block, or the process's exit) gives it up and removes the folder again when
    this lock made it and nothing else was written into it."""

    def __init__(self, folder: Path, owned: bool, created: bool) -> None:
        self.folder, self.owned, self.created = folder, owned, created
        self.path = folder / LOCK_NAME
        self.settled: str | None = None       # what settling the folder did
        if owned:
            atexit.register(self.release)

    def release(self) -> None:
        if not self.owned:
            return
        self.owned = False
        holder = _holder(self.path)
        if holder is not None and holder.get("pid") == os.getpid():
            self.path.unlink(missing_ok=True)
        if self.created:
            try:
                self.folder.rmdir()      # only if empty
            except OSError:
                pass

    def __enter__(self) -> FolderLock:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def claim(folder: Path, key: str) -> FolderLock:
    """Make ``folder`` (if missing) and hold its lock; a `ConfigError` naming the holder
    when another live process holds it or a folder above it. Reentrant within one
    process. A commit a dead holder left unfinished is finished (``settled`` says so)."""
    check_folder(folder, key)
    check_ancestors(folder, key)
    created = not folder.exists()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ConfigError(str(folder), key, "a folder that can be made",
                          f"<{err.strerror}>") from None
    me = {"pid": os.getpid(), "host": socket.gethostname(), "command": " ".join(sys.argv),
          "since": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    lock = folder / LOCK_NAME
    # staged as a commit's files are: a kill -9 leaves nothing the next owner keeps
    tmp = folder / f"{LOCK_NAME}.{os.getpid()}{_commit.STAGED_SUFFIX}"
    try:
        tmp.write_text(json.dumps(me))
        for _ in range(50):
            try:
                os.link(tmp, lock)
                return _owned(folder, created)
            except FileExistsError:
                pass
            holder = _holder(lock)
            if holder is None:              # being written, or torn: look again
                time.sleep(0.02)
                continue
            pid, host = holder.get("pid"), holder.get("host")
            if pid == me["pid"] and host == me["host"]:
                return FolderLock(folder, owned=False, created=False)
            if _live_holder(lock) is None:
                lock.unlink(missing_ok=True)        # its holder died without releasing it
                continue
            raise ConfigError(str(folder), key, "a folder no other run or study is writing "
                              "to", _held(holder))
        lock.unlink(missing_ok=True)                # unreadable for a second: stale
        os.link(tmp, lock)
        return _owned(folder, created)
    except OSError as err:
        raise ConfigError(str(folder), key, "a folder this user can write to",
                          f"<{err.strerror}>") from None
    finally:
        tmp.unlink(missing_ok=True)


def _owned(folder: Path, created: bool) -> FolderLock:
    lock = FolderLock(folder, owned=True, created=created)
    lock.settled = _commit.settle(folder)
    return lock


def write_files(folder: Path, files: Mapping[str, Writer | bytes | None]) -> None:
    """Write every file of ``files`` (name: bytes, or a function writing to a binary
    file; None removes an older file of that name) as one set
    (:func:`monoped.commit.commit`: together or not at all, in their order, the last one
    marking the set finished). On any error nothing is changed."""
    _commit.commit(folder, files)


# -- what a folder is ----------------------------------------------------------------------


def study_identity(config: Config) -> dict[str, Any]:
    """What a study folder's results are results of: the model (but for the hip and leg
    actuators of each chain) and the problem (but for the cost and speed of each point),
    as plain JSON data; the schema's defaults stand for keys a record written before
    them lacks."""
    from monoped.jsonio import finite

    data = finite(config_to_dict(config))
    model = {k: v for k, v in data["model"].items() if k not in ("hip", "leg")}
    problem = {k: v for k, v in data["problem"].items() if k not in ("cost", "velocity")}
    return {"model": model, "problem": problem}


def digest(identity: Mapping[str, Any]) -> str:
    return hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()[:16]


def _differences(theirs: Any, ours: Any, default: Any, path: str = ""
                 ) -> list[tuple[str, Any, Any]]:
    """Key paths where ``theirs`` differs from ``ours``. In a mapping of the schema (one
    whose ``default`` has keys), a key ``theirs`` lacks holds the schema's ``default``
    (a record written before the key existed), a key ``ours`` lacks is another version's
    and ignored; other mappings (``model.parameters``: overrides, empty by default) are
    compared whole."""
    if isinstance(ours, dict) and isinstance(default, dict) and default:
        out = []
        mine = theirs if isinstance(theirs, dict) else {}
        for key, value in ours.items():
            there = mine.get(key, default.get(key)) if isinstance(theirs, dict) else theirs
            out += _differences(there, value, default.get(key),
                                f"{path}.{key}" if path else key)
        return out
    return [] if theirs == ours else [(path, theirs, ours)]


def folder_kind(folder: Path) -> str | None:
    """"study", "run" or None (neither, or no folder) by the files ``folder`` holds."""
    if any((folder / name).is_file() for name in STUDY_SIGNS):
        return "study"
    if any((folder / name).is_file() for name in RUN_SIGNS):
        return "run"
    return None


def enclosing_study(folder: Path) -> Path | None:
    """The study folder ``folder`` lies in (itself excluded), None if none."""
    for above in _ancestors(folder):
        if folder_kind(above) == "study":
            return above
    return None


def check_run_place(folder: Path, key: str) -> None:
    """A `ConfigError` when ``folder`` is a study's folder or lies inside one."""
    study = folder if folder_kind(folder) == "study" else enclosing_study(folder)
    if study is not None:
        raise ConfigError(str(folder), key, "a folder outside every study's folder (its "
                          "point folders are the study's)", f"<part of the study {study}>")


def check_study_place(folder: Path, key: str) -> None:
    """A `ConfigError` when ``folder`` is a run's folder or lies inside a study's."""
    study = enclosing_study(folder)
    if study is not None:
        raise ConfigError(str(folder), key, f"a study's own folder or {NEW_FOLDER}",
                          f"<a folder inside the study {study}>")
    if folder_kind(folder) == "run":
        raise ConfigError(str(folder), key, f"a study's folder or {NEW_FOLDER}",
                          "<the folder of a run (result.json)>")


def recorded_identity(folder: Path) -> tuple[dict[str, Any], Path] | None:
    """The identity a study folder records (its :data:`STUDY_FILE`, or for a folder made
    before it, its ``config.resolved.json``) and the file it came from; None for a folder
    that records none. A damaged record is a `ConfigError` naming the file."""
    from monoped.readers import read_json_object

    record = StudyFolder(folder).identity
    if record.exists():
        doc = read_json_object(record, "a study record of monoped-opt (JSON)")
        identity = doc.get("identity")
        if not isinstance(identity, dict) or not all(isinstance(identity.get(k), dict)
                                                     for k in ("model", "problem")):
            raise ConfigError(str(record), "identity", "a mapping with model and problem",
                              identity if not isinstance(identity, dict) else "<incomplete>")
        return identity, record
    resolved = StudyFolder(folder).resolved_config
    if resolved.exists():
        doc = read_json_object(resolved, "the resolved config of a study (JSON)")
        parts = {k: doc.get(k) for k in ("model", "problem")}
        bad = [k for k, v in parts.items() if not isinstance(v, dict)]
        if bad:
            raise ConfigError(str(resolved), bad[0], "a mapping", parts[bad[0]])
        return {"model": {k: v for k, v in parts["model"].items() if k not in ("hip", "leg")},
                "problem": {k: v for k, v in parts["problem"].items()
                            if k not in ("cost", "velocity")}}, resolved
    return None


def check_study_identity(folder: Path, key: str, config: Config) -> None:
    """A `ConfigError` when ``folder`` holds a study of another model or problem than
    ``config``'s (naming the first key that differs, its value there and here)."""
    found = recorded_identity(folder)
    if found is None:
        return
    from monoped.jsonio import finite

    theirs, record = found
    diff = _differences(finite(theirs), study_identity(config), study_identity(Config()))
    if diff:
        path, there, here = diff[0]
        more = f" and {len(diff) - 1} more" if len(diff) > 1 else ""
        raise ConfigError(str(folder), key, "the folder of a study of the same model and "
                          f"problem ({record.name}), or {NEW_FOLDER}",
                          f"<a study with {path} = {json.dumps(there)} there, "
                          f"{json.dumps(here)} here{more}>")


def record_study(folder: Path, config: Config) -> None:
    """Write the study's record and its resolved config as one set."""
    from monoped.jsonio import dumps

    identity = study_identity(config)
    record = {"kind": "monoped-opt study", "identity": identity, "digest": digest(identity)}
    write_files(folder, {RESOLVED_CONFIG_FILE: dumps(config_to_dict(config)).encode(),
                         STUDY_FILE: dumps(record).encode()})


__all__ = ["LOCK_NAME", "STUDY_FILE", "FolderLock", "alive", "check_ancestors",
           "check_folder", "check_run_place", "check_study_identity", "check_study_place",
           "claim", "digest", "enclosing_study", "folder_kind", "recorded_identity",
           "record_study", "study_identity", "write_files"]

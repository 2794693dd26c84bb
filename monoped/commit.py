"""Result sets put into a folder together or not at all: a journal, and its recovery.

:func:`commit` writes every file of a set beside its final name (``.NAME.PID.new``), then
the folder's journal (:data:`JOURNAL`, JSON naming each staged file and each file the set
removes) in one rename: that is the commit point. It then renames the staged files into
place in the set's order and removes the journal. A signal arriving from the journal on
is held back (:func:`monoped.signals.deferred`) and raised once the set is in place, so
a signal never leaves a set half renamed; one arriving before it removes the staged
files and leaves the folder as it was.

Only a kill -9 (or a power cut) can stop a commit between its journal and its last
rename. The next process that owns the folder (its lock, :mod:`monoped.outdir`) calls
:func:`settle`, which finishes the renames the journal lists (each one again is
harmless: a staged file already renamed is gone) and removes the staged files of a set
that never reached its journal. A reader that does not own the folder calls
:func:`check_settled`: a folder with a journal (a commit cut short, or one under way
that does not end) is refused by name, never read half old, half new.

Single files (an index, a timing record) are replaced in one rename by
:func:`replace_file`. :func:`written` lists what this process put in place, so that an
interrupted command can say truthfully what a folder holds.
"""

from __future__ import annotations

import json
import os
import socket
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import IO

from monoped import signals

JOURNAL = ".monoped-opt.commit"
STAGED_SUFFIX = ".new"

Writer = Callable[[IO[bytes]], None]
Content = Writer | bytes | None

_written: list[Path] = []


class Unsettled(Exception):  # noqa: N818 - a state of a folder, not an error of the code
    """A folder holds a journal a reader must not read past (:func:`check_settled`)."""

    def __init__(self, folder: Path, holder: dict | None) -> None:
        self.folder, self.holder = folder, holder
        who = "" if not holder else f" by pid {holder.get('pid')} on {holder.get('host')}"
        super().__init__(f"{folder}: a result set whose commit{who} did not finish")


def _staged_name(name: str) -> str:
    return f".{name}.{os.getpid()}{STAGED_SUFFIX}"


def _write(path: Path, content: Writer | bytes) -> None:
    with open(path, "wb") as fh:
        if callable(content):
            content(fh)
        else:
            fh.write(content)


def replace_file(path: Path, content: Writer | bytes | str) -> None:
    """Replace ``path`` in one step: readers (and a resume after kill -9) see the old file
    or the new one, never a torn one."""
    tmp = path.with_name(_staged_name(path.name))
    try:
        _write(tmp, content.encode() if isinstance(content, str) else content)
        with signals.deferred():
            os.replace(tmp, path)
            _written.append(path)
    finally:
        tmp.unlink(missing_ok=True)


def commit(folder: Path, files: Mapping[str, Content]) -> None:
    """Put the set ``files`` (name: bytes, a function writing a binary file, or None to
    remove an older file of that name) into ``folder`` as one (module docstring), in
    their order: the last one is the file that marks the set (a result.json). On any
    error before the journal the folder is left as it was."""
    folder.mkdir(parents=True, exist_ok=True)
    staged: dict[str, str | None] = {}
    journal = folder / JOURNAL
    started = False
    try:
        for name, content in files.items():
            if content is None:
                staged[name] = None
                continue
            staged[name] = _staged_name(name)
            _write(folder / staged[name], content)
        plan = {"pid": os.getpid(), "host": socket.gethostname(),
                "since": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "files": staged}
        tmp = folder / _staged_name(JOURNAL)
        tmp.write_text(json.dumps(plan))
        with signals.deferred():
            os.replace(tmp, journal)          # the commit point
            started = True
            _apply(folder, staged)
            journal.unlink()
            _written.extend(folder / name for name in files)
    finally:
        if not started:
            for name in [*(s for s in staged.values() if s), _staged_name(JOURNAL)]:
                (folder / name).unlink(missing_ok=True)


def _apply(folder: Path, staged: Mapping[str, str | None]) -> None:
    for name, tmp in staged.items():
        if tmp is None:
            (folder / name).unlink(missing_ok=True)
            continue
        try:
            os.replace(folder / tmp, folder / name)
        except FileNotFoundError:          # renamed before the kill
            pass


def _journal(folder: Path) -> dict | None:
    """The journal's plan, None if there is none; an unreadable one counts as none (it
    was never renamed into place whole)."""
    try:
        plan = json.loads((folder / JOURNAL).read_text())
    except FileNotFoundError:
        return None
    except (OSError, ValueError):
        return {}
    return plan if isinstance(plan, dict) else {}


def alive(pid: int) -> bool:
    """Is process ``pid`` of this host alive (a zombie is not)?"""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:        # a zombie (killed, not yet reaped) holds nothing any more
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True


def _alive(pid: object, host: object) -> bool:
    if host != socket.gethostname() or not isinstance(pid, int):
        return host != socket.gethostname()          # another host's: assume it lives
    return alive(pid)


def settle(folder: Path) -> str | None:
    """Finish the commit a dead process left in ``folder`` (call it owning the folder) and
    remove staged files no journal names; returns what was done (None: nothing)."""
    if not folder.is_dir():
        return None
    done = None
    plan = _journal(folder)
    files = plan.get("files") if isinstance(plan, dict) else None
    if plan is not None:
        if isinstance(files, dict) and all(isinstance(k, str) and (v is None or (
                isinstance(v, str) and "/" not in v and v.endswith(STAGED_SUFFIX)))
                for k, v in files.items()):
            _apply(folder, files)
            done = f"finished the commit of {', '.join(files)} that pid {plan.get('pid')} " \
                "left when it was killed"
        else:
            done = "removed an unreadable commit journal"
        (folder / JOURNAL).unlink(missing_ok=True)
    for stray in folder.glob(f".*{STAGED_SUFFIX}"):
        pid = stray.name.rsplit(".", 2)[-2]
        if not pid.isdigit() or int(pid) == os.getpid() or not _alive(int(pid),
                                                                      socket.gethostname()):
            stray.unlink(missing_ok=True)
    return done


def check_settled(folder: Path, wait: float = 2.0) -> None:
    """Raise :class:`Unsettled` if ``folder`` holds a journal that does not go away within
    ``wait`` seconds (a commit under way takes milliseconds; one cut by a kill -9 stays
    until the folder's next owner settles it)."""
    deadline = time.monotonic() + wait
    while True:
        plan = _journal(folder)
        if plan is None:
            return
        if not _alive(plan.get("pid"), plan.get("host")) or time.monotonic() > deadline:
            raise Unsettled(folder, plan)
        time.sleep(0.02)


def written(under: Path | None = None) -> list[Path]:
    """The files this process put in place (under ``under``), in order."""
    if under is None:
        return list(_written)
    root = Path(os.path.abspath(under))
    return [p for p in _written if Path(os.path.abspath(p)).is_relative_to(root)]


__all__ = ["JOURNAL", "Unsettled", "alive", "check_settled", "commit", "replace_file",
           "settle", "written"]

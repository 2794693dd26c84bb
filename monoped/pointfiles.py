"""A study point's files as a resume finds them: finished, checked, and set aside whole
when damaged, so that a damaged point is solved again instead of stopping the study.

A point folder holds ``result.json`` (with ``trajectory.npz`` and, when certified,
``motion.json``: one set, :mod:`monoped.commit`) and ``attempts.json``. :func:`open_point`
(called by the study that owns the folder) finishes a commit a kill -9 cut short, then
reads each file with its checking reader (:mod:`monoped.readers`): a result that is torn,
not a result of monoped-opt, of another point (a run's result copied in) or otherwise
unusable is moved with the files of its set and the attempts that led to it into
``damaged-<time>/`` beside them, and the point is solved again as if new; damaged
attempts alone are moved the same way (the result stays); a damaged motion.json is made
again from its sound result (a damaged committed motion.json alone, a clean clone's, is
set aside: the point is solved from its other starts), and damaged attempts of a sound
result are replaced by the record of the result's own start. Each such repair is said in
one line naming the file and what was wrong with it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from monoped.commit import commit, replace_file, settle
from monoped.config import ConfigError
from monoped.jsonio import dumps
from monoped.readers import MOTION_KEYS, read_attempts, read_motion, read_result
from monoped.studyfolder import ATTEMPTS_FILE, MOTION_FILE, RESULT_FILE, TRAJECTORY_FILE

Point = tuple[str, str, float]
SET = (RESULT_FILE, TRAJECTORY_FILE, MOTION_FILE)


def motion_document(doc: dict[str, Any]) -> dict[str, Any]:
    """The small per-point file of a certified optimum: enough to re-simulate it with
    another model (``MOTION_KEYS`` of its result.json)."""
    return {k: doc.get(k) for k in MOTION_KEYS}


def result_attempt(doc: dict[str, Any]) -> dict[str, Any]:
    """The attempt record of the start a result came from, made from the result (its
    attempts.json lost)."""
    return {"label": str(doc.get("start") or doc.get("chosen_start") or "unknown"),
            "status": doc.get("status"), "certified": bool(doc.get("certified")),
            "cot": doc.get("cot"), "seconds": None, "velocity": doc.get("velocity"),
            "reasons": list((doc.get("certificate") or {}).get("reasons", [])),
            "rebuilt": "from result.json: attempts.json was damaged"}


def set_aside(folder: Path, names: tuple[str, ...]) -> Path:
    """Move the files ``names`` of ``folder`` (those present) into a new
    ``damaged-<time>`` folder beside them; returns it."""
    stamp = time.strftime("%Y%m%dT%H%M%S")
    place = folder / f"damaged-{stamp}"
    n = 1
    while place.exists():
        n += 1
        place = folder / f"damaged-{stamp}-{n}"
    place.mkdir()
    for name in names:
        if (folder / name).exists():
            (folder / name).replace(place / name)
    return place


def open_point(folder: Path, point: Point, say: Callable[[str], None]
               ) -> dict[str, Any] | None:
    """The point's result document (None: no sound result, solve it), its folder made
    sound first (module docstring)."""
    if not folder.is_dir():
        return None
    done = settle(folder)
    label = f"{point[0]} {point[1]} v = {point[2]:g}"
    if done:
        say(f"{label}: {done}")
    doc = None
    if (folder / RESULT_FILE).exists():
        try:
            doc = read_result(folder / RESULT_FILE, point)
        except ConfigError as err:
            place = set_aside(folder, (*SET, ATTEMPTS_FILE))
            say(f"{label}: {err}; its files set aside in {place}, the point is solved again")
            return None
    if (folder / ATTEMPTS_FILE).exists():
        try:
            read_attempts(folder / ATTEMPTS_FILE)
        except ConfigError as err:
            place = set_aside(folder, (ATTEMPTS_FILE,))
            kept = "" if doc is None else ", the attempt of its result.json kept"
            say(f"{label}: {err}; set aside in {place} (its starts may be tried again"
                f"{kept})")
            if doc is not None:
                commit(folder, {ATTEMPTS_FILE: dumps([result_attempt(doc)]).encode()})
    if (folder / MOTION_FILE).exists() and (doc is None or doc.get("certified")):
        try:
            read_motion(folder / MOTION_FILE, point)
        except ConfigError as err:
            if doc is not None:
                commit(folder, {MOTION_FILE: dumps(motion_document(doc)).encode()})
                say(f"{label}: {err}; made again from its result.json")
            else:           # a committed motion alone (a clean clone's): no start from it
                place = set_aside(folder, (MOTION_FILE,))
                say(f"{label}: {err}; set aside in {place}, the point is solved from its "
                    "other starts")
    return doc


# -- a point's files read and appended (by the study that owns the folder) ------------


def load_result(folder: Path, point: Point | None = None) -> dict[str, Any] | None:
    """A point's result.json, checked (monoped.readers; a damaged one is a
    `ConfigError`), None where the point has none."""
    path = folder / RESULT_FILE
    return read_result(path, point) if path.exists() else None


def point_attempts(folder: Path) -> list[dict[str, Any]]:
    """A point's attempts.json records, [] where it has none (or a damaged one: set aside
    when the point was opened, :func:`open_point`)."""
    path = folder / ATTEMPTS_FILE
    try:
        return read_attempts(path) if path.exists() else []
    except ConfigError:
        return []


def attempts_with(folder: Path, records: list[dict[str, Any]]) -> bytes:
    """attempts.json with ``records`` after those the point has."""
    return dumps(point_attempts(folder) + records).encode()


def record_attempts(folder: Path, records: list[dict[str, Any]]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    replace_file(folder / ATTEMPTS_FILE, attempts_with(folder, records))


def record_not_attempted(folder: Path, reason: str) -> None:
    """Record in a point's attempts that its sweep did not reach it, for ``reason``; a
    point whose last record says the same already keeps it (each resume would add one)."""
    last = (point_attempts(folder) or [{}])[-1]
    if last.get("status") == "not attempted" and last.get("reasons") == [reason]:
        return
    record_attempts(folder, [{"label": "not attempted", "status": "not attempted",
                              "certified": False, "cot": None, "seconds": 0.0,
                              "reasons": [reason]}])


def is_refined(doc: dict[str, Any]) -> bool:
    """Was the point's optimum refined in its grid (it carries the refinement's record)?"""
    return doc.get("discretization") is not None


def as_optimum(motion: dict[str, Any]) -> dict[str, Any]:
    """A committed motion.json as the point's optimum (it was committed certified)."""
    return {**motion, "certified": True, "success": True, "status": "committed"}


__all__ = ["SET", "as_optimum", "attempts_with", "is_refined", "load_result", "motion_document",
           "open_point", "point_attempts", "record_attempts", "record_not_attempted",
           "result_attempt", "set_aside"]

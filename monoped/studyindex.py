"""A study's ``index.csv``: one row per problem (configuration, cost, speed) with its COT,
morphology, losses, certificate figures, grid and error bar; what figures, claims and
``compare`` read. Rows are appended as points are solved (one write each, whole lines)
and the file is rewritten at the end of a launch with exactly one row per problem."""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from monoped.commit import replace_file
from monoped.config import ConfigError
from monoped.motion import load_motion
from monoped.pointfiles import as_optimum, is_refined, load_result, point_attempts
from monoped.readers import read_index as _read_index
from monoped.studyfolder import StudyFolder

Progress = Callable[[str], None]
Point = tuple[str, str, float]

INDEX_FIELDS = (
    "configuration", "cost", "velocity", "status", "certified", "cot", "cot_smoothed",
    "start", "attempts", "reason",
    "cost_positive_motor_work", "cost_electrical_losses", "cost_positive_electrical_work",
    "k_alpha", "k_l", "ubar_alpha", "ubar_l", "u_off_alpha", "u_off_l", "apex_height",
    "T_descent", "T_stance", "T_ascent", "stride_time",
    "damping_hip", "damping_leg", "negative_work_hip", "negative_work_leg", "collision",
    "positive_work_hip", "positive_work_leg", "electrical_losses_hip",
    "electrical_losses_leg", "energy_balance_residual", "resimulation_max_error",
    "contact_drift", "peak_friction_ratio", "iterations", "seconds", "binding",
    "dcot_dv", "intervals", "discretization_error",
)


def index_row(doc: dict[str, Any]) -> dict[str, Any]:
    conf = doc.get("configuration", {})
    par = doc.get("parameters", {})
    dur = doc.get("phase_durations", {})
    losses = doc.get("losses", {})
    costs = doc.get("costs", {})
    reasons = doc.get("certificate", {}).get("reasons", [])
    row = {
        "configuration": f"{conf.get('hip')}/{conf.get('leg')}", "cost": doc.get("cost"),
        "velocity": doc.get("velocity"), "status": doc.get("status"),
        "certified": int(bool(doc.get("certified"))), "cot": doc.get("cot"),
        "cot_smoothed": doc.get("cot_smoothed"), "start": doc.get("start"),
        "attempts": doc.get("attempts"), "reason": " | ".join(reasons),
        "apex_height": doc.get("apex_height"), "T_descent": dur.get("descent"),
        "T_stance": dur.get("stance"), "T_ascent": dur.get("ascent"),
        "stride_time": doc.get("stride_time"),
        "iterations": doc.get("iterations"), "seconds": doc.get("timing", {}).get("total"),
        "binding": " ".join(doc.get("binding", [])[:5]),
        "dcot_dv": (doc.get("sensitivities") or {}).get("velocity"),
        # the final grid (descent/stance/ascent intervals) and the COT's estimated
        # relative distance from the continuous-time optimum on it
        "intervals": "/".join(str(n) for n in (doc.get("intervals") or {}).values()) or None,
        "discretization_error": doc.get("discretization_error"),
    }
    for k in ("positive_motor_work", "electrical_losses", "positive_electrical_work"):
        row[f"cost_{k}"] = costs.get(k)
    for k in ("k_alpha", "k_l", "ubar_alpha", "ubar_l", "u_off_alpha", "u_off_l"):
        row[k] = par.get(k)
    for k in ("damping_hip", "damping_leg", "negative_work_hip", "negative_work_leg",
              "collision"):
        row[k] = losses.get(k)
    for part in ("hip", "leg"):
        row[f"positive_work_{part}"] = doc.get("positive_work", {}).get(part)
        row[f"electrical_losses_{part}"] = doc.get("electrical_losses", {}).get(part)
    for k in ("energy_balance_residual", "resimulation_max_error", "contact_drift",
              "peak_friction_ratio"):
        row[k] = doc.get(k)
    return row


def _csv_line(row: dict[str, Any]) -> str:
    buf = io.StringIO()
    csv.DictWriter(buf, INDEX_FIELDS, extrasaction="ignore", lineterminator="\n").writerow(
        {k: ("" if row.get(k) is None else row.get(k)) for k in INDEX_FIELDS})
    return buf.getvalue()


def append_index(out: Path, row: dict[str, Any]) -> None:
    """One row appended with a single write (O_APPEND: whole lines, also from several
    processes); the header when the file is new."""
    path = StudyFolder(out).index
    line = _csv_line(row)
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        if os.fstat(fd).st_size == 0:
            line = ",".join(INDEX_FIELDS) + "\n" + line
        os.write(fd, line.encode())
    finally:
        os.close(fd)


def write_index(out: Path, todo: Iterable[tuple[str, str, list[float]]],
                say: Progress | None = None) -> list[dict]:
    """index.csv (:func:`index_text`) written."""
    text, rows = index_text(out, todo, say)
    replace_file(StudyFolder(out).index, text)
    return rows


def _point_folders(out: Path) -> list[Point]:
    """The points whose folders lie in ``out`` (``<hip>_<leg>_<cost>/v<speed>``)."""
    return [folder.point for folder in StudyFolder(out).points()]


def index_text(out: Path, todo: Iterable[tuple[str, str, list[float]]],
               say: Progress | None = None) -> tuple[str, list[dict]]:
    """index.csv with exactly one row per problem (never-solved points say so) and its
    rows. A launch on a subset of the chains (``--set study.configurations=...``) keeps
    the rows of the other problems, re-read from their folders: those the index names
    and those with a folder (a damaged index is rebuilt from the folders alone)."""
    points = [(c, k, v) for c, k, vs in todo for v in vs]
    listed = set(points)
    try:
        before = {(r["configuration"], r["cost"], float(r["velocity"])): r
                  for r in read_index(out)}
    except ConfigError as err:
        (say or (lambda m: None))(f"{err}; rebuilt from the point folders")
        before = {}
    named = list(before)
    points += sorted({key for key in named + _point_folders(out) if key not in listed})
    rows = []
    study = StudyFolder(out)
    for c, k, v in points:
        folder = study.point(c, k, v).path
        try:
            doc = load_result(folder, (c, k, v))
        except ConfigError:
            doc = None          # a launch sets it aside; until then the point has none
        motion = load_motion(folder) if doc is None else None
        if motion is not None and is_refined(motion):
            # a committed optimum without its result.json (a clean checkout's: as
            # committed_optimum takes it): its row as the index had it (all columns),
            # else what its motion.json holds
            row = before.get((c, k, v)) or {}
            rows.append(row if row.get("certified") == "1" and
                        _same_cot(row.get("cot"), motion["cot"]) else index_row(
                            as_optimum(motion)))
            continue
        if doc is None:
            tried = point_attempts(folder)
            row = {"configuration": c, "cost": k, "velocity": v, "status": "not solved",
                   "certified": 0, "attempts": len(tried),
                   "reason": "; ".join(tried[-1]["reasons"]) if tried else ""}
        else:
            row = index_row(doc)
            if not doc.get("certified"):
                row["status"] = f"infeasible or failed ({doc.get('status')})"
        rows.append(row)
    text = ",".join(INDEX_FIELDS) + "\n" + "".join(_csv_line(r) for r in rows)
    return text, [{k: str(v) for k, v in r.items()} for r in rows]


def _same_cot(text: str | None, cot: float) -> bool:
    """Is the index's COT ``text`` the motion's ``cot`` (as the index writes it)?"""
    try:
        return text is not None and float(text) == float(cot)
    except ValueError:
        return False


def read_index(out: Path) -> list[dict[str, str]]:
    """index.csv rows, the last one per problem (the file may hold appended duplicates),
    checked (monoped.readers: a damaged index is a `ConfigError`); [] without one."""
    path = StudyFolder(out).index
    return _read_index(path) if path.exists() else []


__all__ = ["INDEX_FIELDS", "append_index", "index_row", "index_text", "read_index",
           "write_index"]

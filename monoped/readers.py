"""One reader per kind of file monoped-opt reads back, each treating what it reads as
untrusted: result.json, motion.json, index.csv, attempts.json, timing.json,
trajectory.npz and the JSON records of a folder (the YAML config and ``--set`` are
:mod:`monoped.config`'s).

Each reader checks what the code that reads the file will use (the key's type, shape,
range and finiteness, a point record's point) and raises the configuration's error,
`ConfigError` (file, key or column, what was expected, what came), for anything a user
or a crash can put there: an empty, truncated or binary file, another kind of file, a
wrong shape, a NaN where a number must be finite. Keys and columns a later version adds
are read past when well formed. ``null`` stands for a number that is missing (a ``NaN``
written by an older version is read as ``null`` where a number may be missing).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from monoped.config import CONFIGURATIONS, COSTS, PHASES, ConfigError

Point = tuple[str, str, float]
ACTUATORS = ("PEA", "SEA")


# -- bytes, text, JSON ----------------------------------------------------------------------


def _oserror(err: OSError) -> str:
    return f"<{err.strerror or type(err).__name__}>"


def read_bytes(path: Path, what: str) -> bytes:
    try:
        return Path(path).read_bytes()
    except FileNotFoundError:
        raise ConfigError(str(path), None, what, "<no such file>") from None
    except IsADirectoryError:
        raise ConfigError(str(path), None, what, "<a directory>") from None
    except OSError as err:
        raise ConfigError(str(path), None, what, _oserror(err)) from None


def read_text(path: Path, what: str) -> str:
    data = read_bytes(path, what)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ConfigError(str(path), None, f"{what} (UTF-8 text)",
                          f"<byte 0x{data[err.start]:02x} at offset {err.start}>") from None


def read_json(path: Path, what: str) -> Any:
    """The JSON document of ``path`` (``NaN``/``Infinity`` of older writers read as such;
    the readers below decide where they may stand)."""
    text = read_text(path, what)
    if not text.strip():
        raise ConfigError(str(path), None, what, "<an empty file>")
    try:
        return json.loads(text)
    except ValueError as err:
        where = f" at line {err.lineno}, column {err.colno}" if hasattr(err, "lineno") else ""
        raise ConfigError(str(path), None, what,
                          f"<not JSON: {getattr(err, 'msg', err)}{where}>") from None


def read_json_object(path: Path, what: str) -> dict[str, Any]:
    doc = read_json(path, what)
    if not isinstance(doc, dict):
        raise ConfigError(str(path), None, f"{what}: a JSON object", _got(doc))
    return doc


# -- checks of values -------------------------------------------------------------------------


def _got(value: Any) -> Any:
    """``value`` as an error shows it: short, whole containers summarized."""
    if isinstance(value, dict):
        return f"<a mapping of {len(value)} keys>" if value else "<an empty mapping>"
    if isinstance(value, list):
        return f"<a list of {len(value)}>" if value else "<an empty list>"
    if isinstance(value, str) and len(value) > 60:
        return value[:57] + "..."
    return value


class _Doc:
    """A document being checked: its file's name for the errors."""

    def __init__(self, file: str) -> None:
        self.file = file

    def fail(self, key: str, expected: str, value: Any) -> None:
        raise ConfigError(self.file, key, expected, _got(value))

    def number(self, key: str, value: Any, *, null: bool = False, positive: bool = False
               ) -> float | None:
        if value is None and null:
            return None
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.fail(key, "a number" + (" or null" if null else ""), value)
        value = float(value)
        if math.isnan(value) and null:
            return None                     # an older writer's NaN: missing
        if not math.isfinite(value):
            self.fail(key, "a number (finite)", value)
        if positive and value <= 0.0:
            self.fail(key, "a positive number", value)
        return value

    def integer(self, key: str, value: Any, *, null: bool = False) -> int | None:
        if value is None and null:
            return None
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            self.fail(key, "a whole number >= 0" + (" or null" if null else ""), value)
        return value

    def boolean(self, key: str, value: Any) -> bool:
        if not isinstance(value, bool):
            self.fail(key, "true or false", value)
        return value

    def string(self, key: str, value: Any, *, null: bool = False,
               choices: tuple[str, ...] | None = None) -> str | None:
        if value is None and null:
            return None
        if not isinstance(value, str) or (choices is not None and value not in choices):
            self.fail(key, "a string" if choices is None else "one of " + ", ".join(choices),
                      value)
        return value

    def mapping(self, key: str, value: Any, *, null: bool = False) -> dict[str, Any] | None:
        if value is None and null:
            return None
        if not isinstance(value, dict):
            self.fail(key, "a mapping" + (" or null" if null else ""), value)
        return value

    def strings(self, key: str, value: Any) -> list[str]:
        if not isinstance(value, list):
            self.fail(key, "a list of strings", value)
        for i, item in enumerate(value):
            self.string(f"{key}[{i}]", item)
        return value

    def numbers(self, key: str, value: Any) -> dict[str, float | None]:
        """A mapping of names to numbers (null: missing)."""
        self.mapping(key, value)
        return {k: self.number(f"{key}.{k}", v, null=True) for k, v in value.items()}

    def vector(self, key: str, value: Any, size: int | None = None) -> list[float]:
        if not isinstance(value, list):
            self.fail(key, "a list of numbers", value)
        if size is not None and len(value) != size:
            self.fail(key, f"{size} numbers", f"<{len(value)}>")
        for i, item in enumerate(value):
            self.number(f"{key}[{i}]", item)
        return value

    def matrix(self, key: str, value: Any, rows: int | None = None, cols: int | None = None
               ) -> tuple[int, int]:
        """A list of at least two equally long rows of finite numbers; (rows, cols)."""
        if not isinstance(value, list) or len(value) < 2 or not all(
                isinstance(r, list) for r in value):
            self.fail(key, "a list of rows (one per node, at least 2) of numbers", value)
        width = len(value[0]) if cols is None else cols
        if rows is not None and len(value) != rows:
            self.fail(key, f"{rows} rows (one per node)", f"<{len(value)}>")
        for i, row in enumerate(value):
            self.vector(f"{key}[{i}]", row, width)
        return len(value), width

    def fields(self, doc: dict[str, Any], checks: dict[str, Callable[[str, Any], Any]],
               required: tuple[str, ...] = (), prefix: str = "") -> None:
        """Check each key of ``checks`` ``doc`` holds (``required`` ones must be there);
        other keys are read past."""
        for key in required:
            if key not in doc:
                self.fail(f"{prefix}{key}", "a value", "<missing>")
        for key, check in checks.items():
            if key in doc:
                check(f"{prefix}{key}", doc[key])


# -- the resolved config of a study ----------------------------------------------------------


def read_resolved(path: Path) -> dict[str, Any]:
    """A study's config.resolved.json, its ``model`` (and ``problem`` if present) checked
    for what readers take from them: mappings, ``model.parameters`` numbers,
    ``model.free_parameters`` mappings of ``initial``, ``lower``, ``upper`` (numbers or
    null); the rest is the config's, read by the schema where it is used."""
    what = "the resolved config of a study (JSON)"
    data = read_json_object(path, what)
    doc = _Doc(str(path))
    model = doc.mapping("model", data.get("model", {}))
    doc.mapping("problem", data.get("problem", {}))
    doc.numbers("model.parameters", model.get("parameters", {}))
    free = doc.mapping("model.free_parameters", model.get("free_parameters", {}))
    for name, fp in free.items():
        doc.mapping(f"model.free_parameters.{name}", fp)
        for k in ("initial", "lower", "upper"):
            if k in fp:
                doc.number(f"model.free_parameters.{name}.{k}", fp[k], null=True)
    data.setdefault("model", {})
    return data


# -- result.json and motion.json ------------------------------------------------------------


def check_solution(doc: _Doc, key: str, sol: Any) -> None:
    """A solution block (``result.json``'s ``solution``, a tangent): per phase node states
    and controls of one node count, durations, parameters, optional multipliers."""
    doc.mapping(key, sol)
    phases = sol.get("phases")
    if not isinstance(phases, dict):
        doc.fail(f"{key}.phases", "the solved phases (" + ", ".join(PHASES) + ")",
                 "<missing>" if phases is None else _got(phases))
    for ph in PHASES:
        block = phases.get(ph)
        where = f"{key}.phases.{ph}"
        if not isinstance(block, dict):
            doc.fail(where, "node states and controls", "<missing>" if block is None
                     else _got(block))
        for part in ("states", "controls"):
            if part not in block:
                doc.fail(f"{where}.{part}", "node values", "<missing>")
        nodes, _ = doc.matrix(f"{where}.states", block["states"])
        doc.matrix(f"{where}.controls", block["controls"], rows=nodes)
        if "times" in block:
            doc.vector(f"{where}.times", block["times"], nodes)
    durations = sol.get("durations")
    if not isinstance(durations, dict):
        doc.fail(f"{key}.durations", "a duration per phase", "<missing>" if durations is None
                 else _got(durations))
    for ph in PHASES:
        if ph not in durations:
            doc.fail(f"{key}.durations.{ph}", "a duration", "<missing>")
        doc.number(f"{key}.durations.{ph}", durations[ph])
    if "parameters" not in sol:
        doc.fail(f"{key}.parameters", "the free parameters", "<missing>")
    doc.vector(f"{key}.parameters", sol["parameters"])
    mult = sol.get("multipliers")
    if mult is not None:
        doc.mapping(f"{key}.multipliers", mult)
        for part in ("constraints", "lower", "upper"):
            if part not in mult:
                doc.fail(f"{key}.multipliers.{part}", "multipliers", "<missing>")
            doc.vector(f"{key}.multipliers.{part}", mult[part])
        if len(mult["lower"]) != len(mult["upper"]):
            doc.fail(f"{key}.multipliers.upper", f"{len(mult['lower'])} numbers (as lower)",
                     f"<{len(mult['upper'])}>")
        doc.number(f"{key}.multipliers.mu", mult.get("mu"), null=True)
        doc.string(f"{key}.layout", sol.get("layout", ""))


def _configuration(doc: _Doc, key: str, value: Any) -> None:
    doc.mapping(key, value)
    for part in ("hip", "leg"):
        doc.string(f"{key}.{part}", value.get(part), choices=ACTUATORS)


def _certificate(doc: _Doc, key: str, value: Any) -> None:
    doc.mapping(key, value)
    if "reasons" in value:
        doc.strings(f"{key}.reasons", value["reasons"])
    if "checks" in value:
        doc.mapping(f"{key}.checks", value["checks"])


def _solution_if_full(doc: _Doc, key: str, value: Any) -> None:
    """A solution block is checked whole where it is one (it holds phases, durations or
    parameters); another mapping is a stand-in's and read past."""
    doc.mapping(key, value, null=True)
    if value and any(k in value for k in ("phases", "durations", "parameters")):
        check_solution(doc, key, value)


def _result_checks(doc: _Doc) -> dict[str, Callable[[str, Any], Any]]:
    def number(key: str, v: Any) -> Any:
        return doc.number(key, v, null=True)

    return {
        "configuration": lambda k, v: _configuration(doc, k, v),
        "cost": lambda k, v: doc.string(k, v, choices=COSTS),
        "velocity": lambda k, v: doc.number(k, v, positive=True),
        "status": doc.string, "certified": doc.boolean,
        "success": doc.boolean,
        "cot": number, "cot_smoothed": number, "apex_height": number,
        "stride_time": number, "energy_balance_residual": number,
        "resimulation_max_error": number, "contact_drift": number,
        "peak_friction_ratio": number, "touchdown_foot_velocity": number,
        "constraint_violation": number,
        **{k: doc.numbers for k in ("costs", "parameters", "phase_durations", "losses",
                                     "losses_cot", "positive_work", "electrical_losses",
                                     "timing")},
        "iterations": lambda k, v: doc.integer(k, v, null=True),
        "attempts": lambda k, v: doc.integer(k, v, null=True),
        "start": lambda k, v: doc.string(k, v, null=True),
        "origin": lambda k, v: doc.mapping(k, v, null=True),
        "binding": doc.strings, "coordinates": doc.strings,
        "certificate": lambda k, v: _certificate(doc, k, v),
        "sensitivities": lambda k, v: doc.mapping(k, v, null=True),
        "solution": lambda k, v: _solution_if_full(doc, k, v),
        "tangent": lambda k, v: _solution_if_full(doc, k, v),
        "config": doc.mapping, "n_steps": lambda k, v: _steps(doc, k, v),
        "constraint_samples": lambda k, v: doc.mapping(k, v, null=True),
    }


RESULT_REQUIRED = ("configuration", "cost", "velocity", "status", "certified", "cot")


def check_point(doc: _Doc, data: dict[str, Any], point: Point) -> None:
    """The record names the point of its folder (a run's result copied there does not)."""
    configuration, cost, v = point
    hip, leg = configuration.split("/")
    theirs = data["configuration"]
    if (theirs["hip"], theirs["leg"]) != (hip, leg) or data["cost"] != cost or \
            abs(float(data["velocity"]) - v) > 1e-9:
        doc.fail("configuration, cost, velocity", f"this folder's point ({configuration}, "
                 f"{cost}, v = {v:g})", f"<{theirs['hip']}/{theirs['leg']}, {data['cost']}, "
                 f"v = {data['velocity']:g}>")


def result_document(data: Any, file: str, point: Point | None = None,
                    what: str = "a result.json of monoped-opt") -> dict[str, Any]:
    """``data`` checked as a result document (module docstring); ``point``: the point
    of the study folder it was read from, which it must name. Older writers' NaN numbers
    come back as None; a certified result needs its COT."""
    doc = _Doc(file)
    if not isinstance(data, dict):
        doc.fail("", f"{what}: a JSON object", data)
    if not data:
        doc.fail("", what, "<an empty object>")
    doc.fields(data, _result_checks(doc), RESULT_REQUIRED)
    for key in ("cot", "cot_smoothed", "apex_height", "stride_time"):
        if isinstance(data.get(key), float) and math.isnan(data[key]):
            data[key] = None
    if data["certified"] and data.get("cot") is None:
        doc.fail("cot", "a number (finite) for a certified result", data.get("cot"))
    if point is not None:
        check_point(doc, data, point)
    return data


def read_result(path: Path, point: Point | None = None) -> dict[str, Any]:
    """A result.json (a run's, or a study point's when ``point`` is given)."""
    what = "a result.json of monoped-opt"
    return result_document(read_json(path, what), str(path), point, what)


def _steps(doc: _Doc, key: str, value: Any) -> None:
    """``n_steps``: per phase a step count, or one per interval (null: not recorded)."""
    if value is None:
        return
    if not isinstance(value, list) or len(value) != len(PHASES):
        doc.fail(key, f"{len(PHASES)} step counts (one per phase)", value)
    for i, n in enumerate(value):
        counts = n if isinstance(n, list) else [n]
        if not counts or not all(isinstance(c, int) and not isinstance(c, bool) and c >= 1
                                 for c in counts):
            doc.fail(f"{key}[{i}]", "a step count >= 1, or one per interval", n)


def warm_document(data: Any, file: str) -> dict[str, Any]:
    """``data`` checked as a warm start (``run --warm-start``): its solution whole, and
    what of the rest a warm start reads (the monoped it is of, cost, speed, the step
    counts and constraint samples of its NLP)."""
    what = "a result.json of monoped-opt run"
    doc = _Doc(file)
    if not isinstance(data, dict):
        doc.fail("", f"{what}: a JSON object", data)
    if "solution" not in data:
        doc.fail("solution", f"the solution of {what}", "<missing>")
    check_solution(doc, "solution", data["solution"])
    checks = _result_checks(doc)
    doc.fields(data, {"cost": checks["cost"], "velocity": checks["velocity"],
                      "config": doc.mapping, "n_steps": lambda k, v: _steps(doc, k, v),
                      "constraint_samples": checks["constraint_samples"]})
    model = (data.get("config") or {}).get("model")
    if model is not None:
        doc.mapping("config.model", model)
        for part in ("hip", "leg"):
            if part in model:
                doc.string(f"config.model.{part}", model[part], choices=ACTUATORS)
    return data


# a committed point: the motion (to re-simulate it with another model), its COT and
# sensitivities, and the discretization its NLP had (a warm start from it rebuilds that
# NLP: results/paper's PEA/PEA optimum at 1.025 took 8 iterations on it, 115 with a
# certificate's re-solve on the config's own; monoped.warmstart). The written keys; an
# older motion.json has the first ten
MOTION_KEYS = ("configuration", "cost", "velocity", "coordinates", "initial_state",
               "controls", "parameters", "phase_durations", "cot", "sensitivities",
               "intervals", "discretization_error", "n_steps", "constraint_samples",
               "discretization")


def read_motion(path: Path, point: Point | None = None) -> dict[str, Any]:
    """A point's motion.json: its motion, morphology and sensitivities (``source``: its
    path)."""
    what = "a motion.json of a monoped-opt study"
    data = read_json(path, what)
    doc = _Doc(str(path))
    if not isinstance(data, dict):
        doc.fail("", f"{what}: a JSON object", data)
    checks = _result_checks(doc)
    doc.fields(data, {**{k: checks[k] for k in ("configuration", "cost", "velocity",
                                                 "coordinates", "parameters",
                                                 "phase_durations", "sensitivities",
                                                 "n_steps", "constraint_samples")},
                      "cot": lambda k, v: doc.number(k, v),
                      "initial_state": doc.vector,
                      "controls": lambda k, v: _controls(doc, k, v),
                      "intervals": lambda k, v: doc.mapping(k, v, null=True),
                      "discretization_error": lambda k, v: doc.number(k, v, null=True),
                      "discretization": lambda k, v: _discretization(doc, k, v)},
               MOTION_KEYS[:9])
    if point is not None:
        check_point(doc, data, point)
    data["source"] = str(path)
    return data


def _discretization(doc: _Doc, key: str, value: Any) -> None:
    """The grid refinement's record (:meth:`shooting.refinement.Discretization.to_dict`):
    the values its error bar is estimated from, re-read by a resume."""
    if value is None:
        return
    doc.mapping(key, value)
    doc.number(f"{key}.error", value.get("error"), null=True)
    rounds = value.get("rounds")
    if not isinstance(rounds, list):
        doc.fail(f"{key}.rounds", "a list of refinement rounds", rounds)
    for j, rd in enumerate(rounds):
        doc.mapping(f"{key}.rounds[{j}]", rd)
        doc.number(f"{key}.rounds[{j}].value", rd.get("value"), null=True)
        doc.boolean(f"{key}.rounds[{j}].accepted", rd.get("accepted"))
    for j, v in enumerate(value.get("history") or []):
        doc.number(f"{key}.history[{j}]", v)


def _controls(doc: _Doc, key: str, value: Any) -> None:
    doc.mapping(key, value)
    for ph in PHASES:
        block = doc.mapping(f"{key}.{ph}", value.get(ph))
        nodes, _ = doc.matrix(f"{key}.{ph}.values", block.get("values"))
        doc.vector(f"{key}.{ph}.times", block.get("times"), nodes)


def sensitivity(data: dict[str, Any], name: str) -> float:
    """dCOT*/d(name) of a result or motion document (the exact COT's if given), nan when
    not stored."""
    sens = data.get("sensitivities") or {}
    for source in (sens.get("exact"), sens):
        params = source.get("parameters") if isinstance(source, dict) else None
        value = params.get(name) if isinstance(params, dict) else None
        if isinstance(value, int | float) and not isinstance(value, bool) and \
                math.isfinite(value):
            return float(value)
    return math.nan


# -- attempts.json and timing.json ------------------------------------------------------------


def read_attempts(path: Path) -> list[dict[str, Any]]:
    """A point's attempts.json: one record per start (label, status, certified, cot, ...)."""
    what = "the attempts.json of a monoped-opt study point"
    data = read_json(path, what)
    doc = _Doc(str(path))
    if not isinstance(data, list):
        doc.fail("", f"{what}: a JSON list", data)
    for i, record in enumerate(data):
        key = f"[{i}]"
        doc.mapping(key, record)
        doc.fields(record, {
            "label": doc.string, "status": lambda k, v: doc.string(k, v, null=True),
            "certified": doc.boolean,
            "cot": lambda k, v: doc.number(k, v, null=True),
            "seconds": lambda k, v: doc.number(k, v, null=True),
            "iterations": lambda k, v: doc.integer(k, v, null=True),
            "reasons": doc.strings,
            "origin": lambda k, v: doc.mapping(k, v, null=True)},
            ("label", "certified"), prefix=key + ".")
        if isinstance(record.get("cot"), float) and math.isnan(record["cot"]):
            record["cot"] = None
    return data


def read_timing(path: Path) -> dict[str, Any]:
    """A study's timing.json: launches, and every task's kind, point and seconds."""
    what = "the timing.json of a monoped-opt study"
    data = read_json(path, what)
    doc = _Doc(str(path))
    if not isinstance(data, dict):
        doc.fail("", f"{what}: a JSON object", data)
    doc.fields(data, {"launches": doc.integer, "finished": doc.boolean,
                      "wall_s": lambda k, v: doc.number(k, v, null=True),
                      "tasks": lambda k, v: _tasks(doc, k, v)})
    return data


def _tasks(doc: _Doc, key: str, tasks: Any) -> None:
    if not isinstance(tasks, list):
        doc.fail(key, "a list of tasks", tasks)
    for i, task in enumerate(tasks):
        doc.mapping(f"{key}[{i}]", task)
        doc.fields(task, {"kind": doc.string, "seconds": doc.number,
                          "after": lambda k, v: doc.integer(k, v, null=True)},
                   ("kind", "seconds"), prefix=f"{key}[{i}].")


# -- index.csv --------------------------------------------------------------------------------

# the columns every reader of an index uses; those after the first four are numbers
INDEX_COLUMNS = ("configuration", "cost", "velocity", "certified", "cot", "stride_time",
                 "damping_hip", "damping_leg", "negative_work_hip", "negative_work_leg",
                 "collision", "k_alpha", "k_l", "ubar_alpha", "ubar_l", "apex_height",
                 "u_off_l")


def read_index(path: Path) -> list[dict[str, str]]:
    """A study's index.csv: its rows, the last one per problem (appended rows may repeat
    one). Every row full, a known configuration and cost, a positive speed, ``certified``
    0 or 1, the numeric columns numbers or empty; a certified row's COT finite."""
    name = str(path)
    text = read_text(path, "a study index (index.csv)")
    if not text.strip():
        raise ConfigError(name, None, "a study index: its header and rows", "<an empty file>")
    lines = text.splitlines()
    reader = csv.DictReader(lines)
    header = reader.fieldnames or []
    missing = [c for c in INDEX_COLUMNS if c not in header]
    if missing:
        raise ConfigError(name, "header", "the columns " + ", ".join(INDEX_COLUMNS[:5]) +
                          ", ... of a study index", f"<no column {missing[0]}>")
    last: dict[tuple[str, str, float], dict[str, str]] = {}
    try:
        for row in reader:
            _index_row(name, f"line {reader.line_num}", row, len(header))
            last[(row["configuration"], row["cost"], float(row["velocity"]))] = row
    except csv.Error as err:
        raise ConfigError(name, f"line {reader.line_num}", "CSV", f"<{err}>") from None
    if not last:
        raise ConfigError(name, None, "at least one row under the header", "<none>")
    return list(last.values())


def _index_row(name: str, line: str, row: dict[str, Any], width: int) -> None:
    if None in row:
        raise ConfigError(name, line, f"{width} columns, as the header", "<more values>")
    short = [k for k, v in row.items() if v is None]
    if short:
        raise ConfigError(name, line, f"a full row of {width} columns (a truncated file?)",
                          f"<no {short[0]}>")
    for column, choices in (("configuration", CONFIGURATIONS), ("cost", COSTS),
                            ("certified", ("0", "1"))):
        if row[column] not in choices:
            raise ConfigError(name, f"{line}, column {column}", "one of " + ", ".join(choices),
                              _got(row[column]))
    certified = row["certified"] == "1"
    for column in ("velocity", *INDEX_COLUMNS[4:]):
        text = row[column]
        if text == "" and column != "velocity" and not (certified and column == "cot"):
            continue
        try:
            value = float(text)
        except ValueError:
            value = math.nan
            text = text or "<empty>"
        finite = math.isfinite(value)
        if column == "velocity" and not (finite and value > 0.0):
            raise ConfigError(name, f"{line}, column velocity", "a positive number", text)
        if not finite and (certified or text.strip().lower() not in ("nan", "inf", "-inf")):
            raise ConfigError(name, f"{line}, column {column}", "a number (finite)" +
                              (" in a certified row" if certified else " or empty"), text)


# -- trajectory.npz ---------------------------------------------------------------------------


def read_trajectory(path: Path) -> dict[str, Any]:
    """A run's trajectory.npz: ``t`` (finite), and per sample ``x``, ``u`` and ``phase``."""
    import zipfile

    import numpy as np

    name = str(path)
    what = "a trajectory.npz of monoped-opt run (t, x, u, phase)"
    read_bytes(path, what)
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: np.asarray(npz[k]) for k in ("t", "x", "u", "phase")}
    except KeyError as err:
        raise ConfigError(name, str(err).strip("'\""), what, "<missing>") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise ConfigError(name, None, what, f"<{type(err).__name__}: {err}>") from None
    t = arrays["t"]
    if t.ndim != 1 or t.size < 2 or not np.issubdtype(t.dtype, np.number):
        raise ConfigError(name, "t", "the sample times (a list of numbers)",
                          f"<shape {t.shape}>")
    for key, ndim in (("x", 2), ("u", 2), ("phase", 1)):
        a = arrays[key]
        if a.ndim != ndim or a.shape[0] != t.size or not np.issubdtype(a.dtype, np.number):
            raise ConfigError(name, key, f"{'a row' if ndim == 2 else 'a value'} per sample "
                              f"time ({t.size})", f"<shape {a.shape}, {a.dtype}>")
    for key in ("t", "x", "u"):
        if not np.all(np.isfinite(arrays[key])):
            raise ConfigError(name, key, "finite numbers", "<NaN or infinite values>")
    if arrays["u"].shape[1] < 2 or arrays["x"].shape[1] % 2:
        raise ConfigError(name, "x, u", "states (positions and rates) and two motor forces",
                          f"<x {arrays['x'].shape}, u {arrays['u'].shape}>")
    return arrays


__all__ = ["INDEX_COLUMNS", "MOTION_KEYS", "RESULT_REQUIRED", "check_solution", "read_attempts",
           "read_bytes", "read_index", "read_json", "read_json_object", "read_motion",
           "read_resolved", "read_result", "read_text", "read_timing", "read_trajectory",
           "result_document",
           "sensitivity", "warm_document"]

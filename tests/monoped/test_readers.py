"""The readers of the files monoped-opt writes (monoped/readers.py) and the JSON it writes
(monoped/jsonio.py): every damage a user or a crash can cause is a `ConfigError` naming
the file and the key or column; keys and columns a later version adds are read past."""

from __future__ import annotations

import io
import json
import math

import numpy as np
import pytest

from monoped import readers
from monoped.config import ConfigError
from monoped.jsonio import dumps, finite

POINT = ("PEA/SEA", "positive_motor_work", 0.5)


def result_doc(**change):
    doc = {"configuration": {"hip": "PEA", "leg": "SEA"}, "cost": "positive_motor_work",
           "velocity": 0.5, "status": "Solve_Succeeded", "certified": True, "cot": 0.2,
           "parameters": {"k_l": 30.0}, "binding": ["a"], "certificate": {"reasons": []},
           "solution": {"phases": {ph: {"states": [[0.0, 1.0], [0.5, 1.0]],
                                        "controls": [[0.0], [0.1]]}
                                   for ph in ("descent", "stance", "ascent")},
                        "durations": {"descent": 0.3, "stance": 0.2, "ascent": 0.3},
                        "parameters": [1.0, 2.0]}}
    doc.update(change)
    return doc


def refused(path, **names):
    with pytest.raises(ConfigError) as err:
        readers.read_result(path, POINT)
    assert err.value.file == str(path)
    for name in names.values():
        assert name in str(err.value)
    return err.value


@pytest.mark.parametrize(("text", "key"), [
    (b"", None), (b'{"configuration": {"hip": "PE', None), (bytes(range(256)), None),
    (b"[1, 2]", None), (b"{}", None),
])
def test_a_torn_empty_binary_or_foreign_result_names_its_file(tmp_path, text, key):
    """Empty, torn, binary, a list, an empty object: one error naming the file."""
    path = tmp_path / "result.json"
    path.write_bytes(text)
    refused(path)


@pytest.mark.parametrize(("change", "key"), [
    ({"velocity": float("nan")}, "velocity"),
    ({"certified": "yes"}, "certified"),
    ({"cot": None}, "cot"),                                   # certified without a COT
    ({"parameters": [1, 2]}, "parameters"),
    ({"binding": "a b"}, "binding"),
    ({"configuration": {"hip": "XEA", "leg": "SEA"}}, "configuration.hip"),
    ({"velocity": 0.9}, "configuration, cost, velocity"),     # another point's result
])
def test_a_wrong_value_names_its_key(tmp_path, change, key):
    path = tmp_path / "result.json"
    path.write_text(json.dumps(result_doc(**change)))
    assert refused(path).path == key


@pytest.mark.parametrize(("where", "value", "key"), [
    (("stance", "states", 1), [0.5], "solution.phases.stance.states[1]"),       # ragged
    (("ascent", "controls", None), [0.1, 0.2], "solution.phases.ascent.controls"),
    (("descent", "states", 0), [float("nan"), 1.0], "solution.phases.descent.states[0][0]"),
])
def test_a_solution_of_the_wrong_shape_or_with_nan_names_the_entry(tmp_path, where, value,
                                                                   key):
    doc = result_doc()
    phase, part, row = where
    if row is None:
        doc["solution"]["phases"][phase][part] = value
    else:
        doc["solution"]["phases"][phase][part][row] = value
    path = tmp_path / "result.json"
    path.write_text(json.dumps(doc))
    assert refused(path).path == key


def test_unknown_keys_and_an_older_writers_nan_are_read(tmp_path):
    """A key a later version adds is read past; an uncertified result's NaN COT (written
    by an earlier version as the bare token NaN) reads as missing."""
    path = tmp_path / "result.json"
    doc = result_doc(certified=False, cot=float("nan"), intervals={"stance": [0.1, 0.5]},
                     discretization_error=1e-6)
    path.write_text(json.dumps(doc))          # allow_nan: NaN as older files have it
    got = readers.read_result(path, POINT)
    assert got["cot"] is None and got["discretization_error"] == 1e-6


def index_text(*rows, extra=""):
    from monoped.studyindex import INDEX_FIELDS

    head = ",".join(INDEX_FIELDS) + ("," + extra if extra else "")
    lines = []
    for row in rows:
        cells = {k: "" for k in INDEX_FIELDS}
        cells.update(row)
        lines.append(",".join(str(cells[k]) for k in INDEX_FIELDS) +
                     ("," + "x" if extra else ""))
    return head + "\n" + "\n".join(lines) + "\n"


ROW = {"configuration": "PEA/SEA", "cost": "positive_motor_work", "velocity": 0.5,
       "certified": 1, "cot": 0.2}


@pytest.mark.parametrize(("text", "where"), [
    ("", None),
    (index_text(ROW)[:-30], "line 2"),                                   # cut short
    (index_text({**ROW, "cot": "nan"}), "line 2, column cot"),
    (index_text({**ROW, "velocity": "fast"}), "line 2, column velocity"),
    (index_text({**ROW, "configuration": "PEA"}), "line 2, column configuration"),
    ("configuration,cost\nPEA/SEA,positive_motor_work\n", "header"),
    (index_text(ROW).rstrip("\n") + ",extra\n", "line 2"),
])
def test_a_damaged_index_names_its_line_and_column(tmp_path, text, where):
    path = tmp_path / "index.csv"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        readers.read_index(path)
    assert err.value.file == str(path) and err.value.path == (where or "")


def test_an_index_with_more_columns_and_repeated_rows_is_read(tmp_path):
    """A column a later version adds is kept; an appended row replaces the one before."""
    path = tmp_path / "index.csv"
    path.write_text(index_text(ROW, {**ROW, "cot": 0.19}, extra="discretization_error"))
    (row,) = readers.read_index(path)
    assert row["cot"] == "0.19" and row["discretization_error"] == "x"


def test_a_trajectory_of_the_wrong_shape_or_with_nan_names_its_array(tmp_path):
    path = tmp_path / "trajectory.npz"
    good = {"t": np.linspace(0, 1, 5), "x": np.zeros((5, 12)), "u": np.zeros((5, 2)),
            "phase": np.zeros(5, int)}
    for change, key in (({"x": np.zeros(5)}, "x"), ({"u": np.full((5, 2), np.nan)}, "u"),
                        ({"phase": np.zeros(4)}, "phase")):
        buf = io.BytesIO()
        np.savez(buf, **{**good, **change})
        path.write_bytes(buf.getvalue())
        with pytest.raises(ConfigError) as err:
            readers.read_trajectory(path)
        assert err.value.path == key
    path.write_bytes(b"PK\x03\x04 torn")
    with pytest.raises(ConfigError):
        readers.read_trajectory(path)


def test_attempts_and_timing_are_checked(tmp_path):
    path = tmp_path / "attempts.json"
    path.write_text(json.dumps([{"label": "a", "certified": True, "cot": 0.2},
                                {"label": 3, "certified": False}]))
    with pytest.raises(ConfigError) as err:
        readers.read_attempts(path)
    assert err.value.path == "[1].label"
    path = tmp_path / "timing.json"
    path.write_text(json.dumps({"launches": -1}))
    with pytest.raises(ConfigError) as err:
        readers.read_timing(path)
    assert err.value.path == "launches"


def test_json_written_has_no_nan_and_says_why_beside_each_null():
    """NaN and Infinity become null, with the reason beside them (a key's, a list entry's,
    one deeper down at the top); the text is JSON every reader takes (no NaN token)."""
    doc = {"cot": math.nan, "stages": [{"integration_tolerance": math.inf}],
           "w": [1.0, -math.inf], "m": [[1.0, math.nan]], "deep": {"a": [[[math.nan]]]},
           "n": np.float64("nan")}
    text = dumps(doc)
    assert "NaN" not in text.replace("NaN:", "").replace("NaN at", "") and \
        "Infinity," not in text
    back = json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in the JSON"))
    assert back["cot"] is None and back["cot_null"].startswith("NaN")
    assert back["stages"][0]["integration_tolerance"] is None
    assert "not checked" in back["stages"][0]["integration_tolerance_null"]
    assert back["w"] == [1.0, None] and back["w_null"] == "-Infinity at [1]"
    assert back["m_null"] == "NaN at [0][1]" and back["n"] is None
    assert back["nonfinite"] == ["deep.a[0][0][0]: NaN: not computed (no certified "
                                 "re-simulation, or a failed evaluation)"]
    assert finite({"a": 1.0}) == {"a": 1.0}

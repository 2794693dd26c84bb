"""JSON that other tools can read: no NaN or Infinity in any file monoped-opt writes.

JSON has no NaN and no infinities (Python's ``json`` writes them as bare ``NaN`` and
``Infinity``, which most other readers refuse). :func:`dumps` writes each non-finite
number as ``null`` and puts the reason beside it: in a mapping, the key ``KEY_null``
(``"cot": null, "cot_null": "NaN: not computed"``); inside a list, the mapping that holds
the list names the positions (``"values_null": "NaN at [3], [7]"``); a non-finite number
at the top level or in a list of lists of a list is named by :data:`NOTE` at the top.
Readers (:mod:`monoped.readers`) read ``null`` where a number may be missing.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

NOTE = "nonfinite"       # top-level key listing non-finite values without a mapping beside
SUFFIX = "_null"
# why a key's non-finite value is what it is, where the key says more than the value
REASONS = {
    "integration_tolerance": "Infinity: the stage's integration error is not checked",
}


def _reason(key: str | None, value: float) -> str:
    if key in REASONS and math.isinf(value):
        return REASONS[key]
    if math.isnan(value):
        return "NaN: not computed (no certified re-simulation, or a failed evaluation)"
    return f"{'-' if value < 0 else ''}Infinity"


def _plain(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, tuple):
        return list(obj)
    return obj


def _finite(obj: Any, path: str, notes: list[str]) -> Any:
    """``obj`` with non-finite numbers as None; the ones no mapping can hold a reason for
    beside them are added to ``notes``."""
    obj = _plain(obj)
    if isinstance(obj, float) and not math.isfinite(obj):
        notes.append(f"{path or '<top>'}: {_reason(None, obj)}")
        return None
    if isinstance(obj, dict):
        out: dict[str, Any] = {}
        for key, value in obj.items():
            value = _plain(value)
            if isinstance(value, float) and not math.isfinite(value):
                out[key] = None
                out[f"{key}{SUFFIX}"] = _reason(str(key), value)
            elif isinstance(value, list):
                spots: list[str] = []
                out[key] = [_item(v, f"[{i}]", spots, notes, f"{path}.{key}")
                            for i, v in enumerate(value)]
                if spots:
                    out[f"{key}{SUFFIX}"] = "; ".join(spots)
            else:
                out[key] = _finite(value, f"{path}.{key}" if path else str(key), notes)
        return out
    if isinstance(obj, list):
        return [_finite(v, f"{path}[{i}]", notes) for i, v in enumerate(obj)]
    return obj


def _item(value: Any, where: str, spots: list[str], notes: list[str], path: str) -> Any:
    """One entry of a list a mapping holds: a non-finite number (also one level down, a
    row of a matrix) is named in ``spots``, the mapping's ``KEY_null``."""
    value = _plain(value)
    if isinstance(value, float) and not math.isfinite(value):
        spots.append(f"{_reason(None, value).split(':')[0]} at {where}")
        return None
    if isinstance(value, list):
        row = []
        for j, v in enumerate(value):
            v = _plain(v)
            if isinstance(v, float) and not math.isfinite(v):
                spots.append(f"{_reason(None, v).split(':')[0]} at {where}[{j}]")
                row.append(None)
            else:
                row.append(_finite(v, f"{path}{where}[{j}]", notes))
        return row
    return _finite(value, f"{path}{where}", notes)


def finite(doc: Any) -> Any:
    """``doc`` as JSON-ready data without NaN or Infinity (module docstring)."""
    notes: list[str] = []
    out = _finite(doc, "", notes)
    if notes:
        if not isinstance(out, dict):
            raise ValueError("a non-finite value at the top of a document: " + notes[0])
        out[NOTE] = notes
    return out


def dumps(doc: Any, indent: int | None = 1) -> str:
    """``doc`` as JSON text other tools read (module docstring)."""
    return json.dumps(finite(doc), indent=indent, allow_nan=False)


__all__ = ["NOTE", "SUFFIX", "dumps", "finite"]

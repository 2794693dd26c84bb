"""A plain result object in the manner of scipy's ``OdeResult`` / ``OptimizeResult``."""

from __future__ import annotations

import json
from typing import Any

import numpy as np


class Result(dict):
    """A dict with attribute access: ``status``, ``message``, ``success`` and the arrays."""

    def __getattr__(self, name: str) -> Any:
        try:
            return self[name]
        except KeyError as exc:
            raise AttributeError(name) from exc

    __setattr__ = dict.__setitem__  # type: ignore[assignment]
    __delattr__ = dict.__delitem__  # type: ignore[assignment]

    def __repr__(self) -> str:
        def short(v: Any) -> str:
            if isinstance(v, np.ndarray):
                return f"array{v.shape}"
            if isinstance(v, list):
                return f"[{len(v)} items]"
            return repr(v)

        width = max((len(k) for k in self), default=0)
        return "\n".join(f"{k:>{width}}: {short(v)}" for k, v in self.items())

    def __dir__(self) -> list[str]:
        return list(self.keys())

    def flat(self) -> dict[str, Any]:
        """Plain data only, nested results and lists flattened to dotted keys; callables
        (e.g. a dense-output ``sol``), slices and None are left out."""
        out: dict[str, Any] = {}

        def walk(prefix: str, obj: Any) -> None:
            if isinstance(obj, dict):
                for k, v in obj.items():
                    walk(f"{prefix}{k}.", v)
            elif isinstance(obj, list | tuple):
                for i, v in enumerate(obj):
                    walk(f"{prefix}{i}.", v)
            elif obj is None or callable(obj) or isinstance(obj, slice):
                return
            else:
                out[prefix[:-1]] = obj

        walk("", self)
        return out

    def save_npz(self, path: str) -> None:
        """All arrays and scalars to one ``.npz`` (keys as in :meth:`flat`)."""
        np.savez(path, **{k: np.asarray(v) for k, v in self.flat().items()})

    def to_json(self) -> str:
        """The scalars and arrays as JSON (arrays as nested lists; keys as in :meth:`flat`)."""
        def plain(v: Any) -> Any:
            if isinstance(v, np.ndarray):
                return v.tolist()
            if isinstance(v, np.generic):
                return v.item()
            return v

        return json.dumps({k: plain(v) for k, v in self.flat().items()})

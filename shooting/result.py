"""A plain result object in the manner of scipy's ``OdeResult`` / ``OptimizeResult``."""

from __future__ import annotations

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

    def save_npz(self, path: str) -> None:
        """Arrays and scalars to one ``.npz`` (nested results are flattened with '.')."""
        flat: dict[str, Any] = {}

        def walk(prefix: str, obj: Any) -> None:
            if isinstance(obj, dict):
                for k, v in obj.items():
                    walk(f"{prefix}{k}.", v)
            elif isinstance(obj, list):
                for i, v in enumerate(obj):
                    walk(f"{prefix}{i}.", v)
            elif obj is not None:
                flat[prefix[:-1]] = np.asarray(obj)

        walk("", self)
        np.savez(path, **flat)

"""monoped-opt: the monoped model (MODEL.md) and its optimal-control study."""

# ruff: noqa: E402  (the cache is keyed before any module below defines a cached function)
import importlib

# shooting's package imports nothing but its cache's keying (every name of it is lazy), so
# ``from monoped import Monoped`` stays light
from shooting import jitcache

jitcache.track(__name__)

from monoped.model import Monoped

# the application's workflow, imported on first access (``from monoped import Monoped``
# must not import the shooting core)
_LAZY = {"solve_stride": "monoped.solve", "load_config": "monoped.config",
         "stride_ocp": "monoped.ocp"}


def __getattr__(name: str) -> object:
    if name not in _LAZY:
        raise AttributeError(f"module 'monoped' has no attribute {name!r}")
    return getattr(importlib.import_module(_LAZY[name]), name)


__all__ = ["Monoped", *_LAZY]

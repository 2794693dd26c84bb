"""monoped-opt: the monoped model (MODEL.md) and its optimal-control study."""

import importlib


def track_cache() -> None:
    """Key monoped's numba cache on its sources and those it imports (shooting.jitcache);
    called by the modules that define cached functions, before they define them (not
    here: ``import monoped`` stays light, as ``monoped-opt`` needs it to be: its signal
    handlers come before any heavy import, and the cache's keying loads numba)."""
    from shooting import jitcache

    jitcache.track(__name__)


# imported on first access: ``from monoped import Monoped`` must not import the shooting
# core, and ``monoped-opt`` installs its signal handlers before any heavy import (numba)
_LAZY = {"Monoped": "monoped.model", "solve_stride": "monoped.solve",
         "load_config": "monoped.config", "stride_ocp": "monoped.ocp"}


def __getattr__(name: str) -> object:
    if name not in _LAZY:
        raise AttributeError(f"module 'monoped' has no attribute {name!r}")
    return getattr(importlib.import_module(_LAZY[name]), name)


__all__ = list(_LAZY)

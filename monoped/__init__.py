"""monoped-opt: the monoped model (MODEL.md) and its optimal-control study."""

from monoped.model import Monoped

__all__ = ["Monoped"]

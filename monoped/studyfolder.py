"""The layout of an output folder: the name of every file a study or a run writes, and
where a study keeps each point's files, known here and nowhere else.

A study folder holds its record (:data:`STUDY_FILE`, what it is a study of:
:mod:`monoped.outdir`), its resolved config, ``index.csv``, ``summary.json`` and
``timing.json``, and one folder per point, ``<hip>_<leg>_<cost>/v<speed>/`` (lower-case
hip and leg, the speed with three decimals), holding the point's ``result.json`` with its
``trajectory.npz`` and, when certified, its ``motion.json`` (one set,
:mod:`monoped.commit`) beside its ``attempts.json``. A run's folder holds its
``result.json``, ``trajectory.npz`` and ``config.resolved.yaml``.

Only names and layout live here; the files are read by the checking readers
(:mod:`monoped.readers`). This module imports nothing but light parts of the standard
library at load (named tuples, not dataclasses: those import ``inspect``, 16 ms): the
command line imports it before it installs its signal handlers.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import NamedTuple

# a point's files (a run writes the first two as well)
RESULT_FILE = "result.json"              # the result document
TRAJECTORY_FILE = "trajectory.npz"       # the certificate's re-simulation
MOTION_FILE = "motion.json"              # a certified optimum, small: the one committed
ATTEMPTS_FILE = "attempts.json"          # every attempt of the point
# a run's folder
RUN_CONFIG_FILE = "config.resolved.yaml"
RUN_FILES = (RUN_CONFIG_FILE, TRAJECTORY_FILE, RESULT_FILE)
# a study's folder
STUDY_FILE = "study.json"                # what the folder is a study of (monoped.outdir)
RESOLVED_CONFIG_FILE = "config.resolved.json"
INDEX_FILE = "index.csv"
SUMMARY_FILE = "summary.json"
TIMING_FILE = "timing.json"


class StudyFolder(NamedTuple):
    """A study's folder (:attr:`path`) and the paths of its files."""

    path: Path

    @classmethod
    def of_point(cls, folder: Path) -> StudyFolder:
        """The study folder a point's folder ``folder`` lies in (two folders up)."""
        return cls(Path(folder).parent.parent)

    @property
    def identity(self) -> Path:
        """The study's record (:data:`STUDY_FILE`)."""
        return self.path / STUDY_FILE

    @property
    def resolved_config(self) -> Path:
        return self.path / RESOLVED_CONFIG_FILE

    @property
    def index(self) -> Path:
        return self.path / INDEX_FILE

    @property
    def summary(self) -> Path:
        return self.path / SUMMARY_FILE

    @property
    def timing(self) -> Path:
        return self.path / TIMING_FILE

    def point(self, configuration: str, cost: str, velocity: float) -> PointFolder:
        """The folder of the point (``configuration`` hip/leg, e.g. "PEA/SEA")."""
        return PointFolder(self, configuration, cost, velocity)

    def points(self) -> Iterator[PointFolder]:
        """The point folders that exist: every folder named as :meth:`point` names one
        (a known configuration and cost, a speed written as it writes it)."""
        # the schema (YAML) is no import of this module's load (module docstring)
        from monoped.config import CONFIGURATIONS, COSTS

        for configuration in CONFIGURATIONS:
            for cost in COSTS:
                chain = self.point(configuration, cost, 1.0).path.parent
                for folder in chain.glob("v*") if chain.is_dir() else ():
                    try:
                        velocity = float(folder.name[1:])
                    except ValueError:
                        continue
                    point = self.point(configuration, cost, velocity)
                    if folder.is_dir() and point.path == folder:
                        yield point


class PointFolder(NamedTuple):
    """The folder of one point (configuration, cost, speed) of a study and the paths of
    its files."""

    study: StudyFolder
    configuration: str
    cost: str
    velocity: float

    @property
    def point(self) -> tuple[str, str, float]:
        return self.configuration, self.cost, self.velocity

    @property
    def path(self) -> Path:
        hip, leg = self.configuration.split("/")
        return self.study.path / f"{hip.lower()}_{leg.lower()}_{self.cost}" / \
            f"v{self.velocity:.3f}"

    @property
    def result(self) -> Path:
        return self.path / RESULT_FILE

    @property
    def trajectory(self) -> Path:
        return self.path / TRAJECTORY_FILE

    @property
    def motion(self) -> Path:
        return self.path / MOTION_FILE

    @property
    def attempts(self) -> Path:
        return self.path / ATTEMPTS_FILE


__all__ = ["ATTEMPTS_FILE", "INDEX_FILE", "MOTION_FILE", "RESOLVED_CONFIG_FILE",
           "RESULT_FILE", "RUN_CONFIG_FILE", "RUN_FILES", "STUDY_FILE", "SUMMARY_FILE",
           "TIMING_FILE", "TRAJECTORY_FILE", "PointFolder", "StudyFolder"]

"""Initial guesses and solutions of a multi-phase OCP, on its shooting grid.

A :class:`Guess` holds what the NLP's variables are made of: per phase the node states
(N + 1, nx) and control node values (N + 1, nu), the free parameters and the phase
durations, and optionally the multipliers of an earlier solve of the *same* NLP (primal-
dual warm start). :func:`resample` moves a guess onto other grids.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from shooting.ocp import Ocp


@dataclass
class Multipliers:
    """Ipopt's multipliers: constraints (m,), lower and upper variable bounds (n,), and the
    barrier parameter they belong to (for a warm start's ``mu_init``)."""

    constraints: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    mu: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"constraints": self.constraints.tolist(), "lower": self.lower.tolist(),
                "upper": self.upper.tolist(), "mu": self.mu}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Multipliers:
        return cls(np.asarray(d["constraints"], float), np.asarray(d["lower"], float),
                   np.asarray(d["upper"], float), d.get("mu"))


@dataclass
class Guess:
    """Node states and controls per phase (phase order of the Ocp), parameters, durations."""

    states: list[np.ndarray]
    controls: list[np.ndarray]
    parameters: np.ndarray
    durations: np.ndarray
    multipliers: Multipliers | None = None
    layout: str = ""
    """The NLP layout the multipliers belong to (the transcription's ``layout_key``)."""

    def __post_init__(self) -> None:
        self.states = [np.array(s, dtype=float, ndmin=2) for s in self.states]
        self.controls = [np.array(c, dtype=float, ndmin=2) for c in self.controls]
        self.parameters = np.array(self.parameters, dtype=float).reshape(-1)
        self.durations = np.array(self.durations, dtype=float).reshape(-1)
        if len(self.states) != len(self.controls) or len(self.states) != \
                self.durations.shape[0]:
            raise ValueError("one states array, one controls array and one duration per phase")
        for s, c in zip(self.states, self.controls, strict=True):
            if s.shape[0] != c.shape[0] or s.shape[0] < 2:
                raise ValueError("states and controls need the same N + 1 >= 2 nodes per phase")

    @property
    def intervals(self) -> tuple[int, ...]:
        return tuple(s.shape[0] - 1 for s in self.states)

    def copy(self) -> Guess:
        return Guess([s.copy() for s in self.states], [c.copy() for c in self.controls],
                     self.parameters.copy(), self.durations.copy(), self.multipliers,
                     self.layout)

    def with_parameters(self, parameters: np.ndarray) -> Guess:
        return replace(self.copy(), parameters=np.asarray(parameters, float).copy(),
                       multipliers=None)

    def node_times(self, phase: int) -> np.ndarray:
        """Node times of a phase, relative to its start."""
        n = self.states[phase].shape[0] - 1
        return np.linspace(0.0, self.durations[phase], n + 1)

    @classmethod
    def from_functions(cls, ocp: Ocp, durations: Sequence[float], parameters: Sequence[float],
                       state: Callable[[int, float], np.ndarray],
                       control: Callable[[int, float], np.ndarray] | None = None) -> Guess:
        """Sample ``state(phase, tau)`` and ``control(phase, tau)`` (tau in [0, 1]) on the
        Ocp's grids; controls default to zero."""
        states, controls = [], []
        for i, ph in enumerate(ocp.phases):
            taus = np.linspace(0.0, 1.0, ph.intervals + 1)
            states.append(np.array([state(i, t) for t in taus], dtype=float))
            if control is None:
                controls.append(np.zeros((taus.shape[0], ocp.nu)))
            else:
                controls.append(np.array([control(i, t) for t in taus], dtype=float))
        return cls(states, controls, np.asarray(parameters, float), np.asarray(durations, float))

    def to_dict(self, phase_names: Sequence[str]) -> dict[str, Any]:
        out: dict[str, Any] = {
            "durations": dict(zip(phase_names, self.durations.tolist(), strict=True)),
            "parameters": self.parameters.tolist(),
            "phases": {n: {"times": self.node_times(i).tolist(),
                           "states": self.states[i].tolist(),
                           "controls": self.controls[i].tolist()}
                       for i, n in enumerate(phase_names)},
        }
        if self.multipliers is not None:
            out["multipliers"] = self.multipliers.to_dict()
            out["layout"] = self.layout
        return out

    @classmethod
    def from_dict(cls, d: dict[str, Any], phase_names: Sequence[str]) -> Guess:
        phases = d["phases"]
        g = cls([np.asarray(phases[n]["states"], float) for n in phase_names],
                [np.asarray(phases[n]["controls"], float) for n in phase_names],
                np.asarray(d["parameters"], float),
                np.asarray([d["durations"][n] for n in phase_names], float))
        if "multipliers" in d:
            g.multipliers = Multipliers.from_dict(d["multipliers"])
            g.layout = str(d.get("layout", ""))
        return g


def resample(guess: Guess, intervals: Sequence[int]) -> Guess:
    """The guess on uniform grids of ``intervals[i]`` intervals per phase: node states and
    control values interpolated linearly in normalized phase time (exact for the controls
    where the new grid contains the old nodes). Multipliers are dropped (other NLP)."""
    if len(intervals) != len(guess.states):
        raise ValueError("one interval count per phase")
    states, controls = [], []
    for s, c, n in zip(guess.states, guess.controls, intervals, strict=True):
        old = np.linspace(0.0, 1.0, s.shape[0])
        new = np.linspace(0.0, 1.0, int(n) + 1)
        states.append(np.stack([np.interp(new, old, s[:, j]) for j in range(s.shape[1])],
                               axis=1))
        controls.append(np.stack([np.interp(new, old, c[:, j]) for j in range(c.shape[1])],
                                 axis=1))
    return Guess(states, controls, guess.parameters.copy(), guess.durations.copy())


__all__ = ["Guess", "Multipliers", "resample"]

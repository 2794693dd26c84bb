"""Initial guesses and solutions of a multi-phase OCP, on its shooting grid.

A :class:`Guess` holds what the NLP's variables are made of: per phase the node states
(N + 1, nx) and control node values (N + 1, nu), the free parameters and the phase
durations, and optionally the multipliers of an earlier solve of the *same* NLP (primal-
dual warm start). :func:`resample` moves a guess onto other grids, uniform or not
(``grids``: node times in normalized phase time, as :attr:`shooting.ocp.OcpPhase.grid`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from shooting.ocp import Ocp, node_taus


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
    grids: list[np.ndarray] | None = None
    """Per phase the node times in normalized phase time (None: uniform grids)."""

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
        if self.grids is not None:
            self.grids = [np.array(g, dtype=float).reshape(-1) for g in self.grids]
            if [g.shape[0] for g in self.grids] != [s.shape[0] for s in self.states]:
                raise ValueError("one grid of N + 1 node times per phase")

    @property
    def intervals(self) -> tuple[int, ...]:
        return tuple(s.shape[0] - 1 for s in self.states)

    def copy(self) -> Guess:
        return Guess([s.copy() for s in self.states], [c.copy() for c in self.controls],
                     self.parameters.copy(), self.durations.copy(), self.multipliers,
                     self.layout, None if self.grids is None else [g.copy() for g in self.grids])

    def with_parameters(self, parameters: np.ndarray) -> Guess:
        return replace(self.copy(), parameters=np.asarray(parameters, float).copy(),
                       multipliers=None)

    def taus(self, phase: int) -> np.ndarray:
        """Node times of a phase in normalized phase time (0 .. 1)."""
        return node_taus(self.states[phase].shape[0] - 1,
                         None if self.grids is None else self.grids[phase])

    def node_times(self, phase: int) -> np.ndarray:
        """Node times of a phase, relative to its start (a uniform grid's by linspace, as
        before non-uniform grids: the certificate's control grid to the bit)."""
        if self.grids is None:
            return np.linspace(0.0, self.durations[phase], self.states[phase].shape[0])
        return self.durations[phase] * self.taus(phase)

    @classmethod
    def from_functions(cls, ocp: Ocp, durations: Sequence[float], parameters: Sequence[float],
                       state: Callable[[int, float], np.ndarray],
                       control: Callable[[int, float], np.ndarray] | None = None) -> Guess:
        """Sample ``state(phase, tau)`` and ``control(phase, tau)`` (tau in [0, 1]) on the
        Ocp's grids; controls default to zero."""
        states, controls = [], []
        for i, ph in enumerate(ocp.phases):
            taus = ph.taus
            states.append(np.array([state(i, t) for t in taus], dtype=float))
            if control is None:
                controls.append(np.zeros((taus.shape[0], ocp.nu)))
            else:
                controls.append(np.array([control(i, t) for t in taus], dtype=float))
        return cls(states, controls, np.asarray(parameters, float), np.asarray(durations, float),
                   grids=nonuniform_grids([ph.taus for ph in ocp.phases]))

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
        durations = np.asarray([d["durations"][n] for n in phase_names], float)
        # the node times tell a non-uniform grid (older files: uniform, or no times)
        times = [np.asarray(phases[n].get("times", []), float) for n in phase_names]
        taus = [t / t[-1] if t.size > 1 and t[-1] > 0 else np.linspace(0, 1, len(
            phases[n]["states"])) for t, n in zip(times, phase_names, strict=True)]
        g = cls([np.asarray(phases[n]["states"], float) for n in phase_names],
                [np.asarray(phases[n]["controls"], float) for n in phase_names],
                np.asarray(d["parameters"], float), durations, grids=nonuniform_grids(taus))
        if "multipliers" in d:
            g.multipliers = Multipliers.from_dict(d["multipliers"])
            g.layout = str(d.get("layout", ""))
        return g


def nonuniform_grids(taus: Sequence[np.ndarray]) -> list[np.ndarray] | None:
    """``taus`` as :attr:`Guess.grids`: None where every one is uniform (the common case
    stays the plain one)."""
    uniform = all(np.allclose(t, np.linspace(0.0, 1.0, t.shape[0]), rtol=0.0, atol=1e-12)
                  for t in taus)
    return None if uniform else [np.asarray(t, float) for t in taus]


def resample(guess: Guess, intervals: Sequence[int],
             grids: Sequence[Sequence[float] | None] | None = None) -> Guess:
    """The guess on grids of ``intervals[i]`` intervals per phase (uniform, or the node
    times ``grids[i]`` in normalized phase time): node states and control values
    interpolated linearly in normalized phase time (exact for the controls where the new
    grid contains the old nodes). Multipliers are dropped (other NLP)."""
    if len(intervals) != len(guess.states) or (grids is not None and
                                               len(grids) != len(intervals)):
        raise ValueError("one interval count (and grid) per phase")
    states, controls, taus = [], [], []
    for i, (s, c, n) in enumerate(zip(guess.states, guess.controls, intervals, strict=True)):
        old = guess.taus(i)
        new = node_taus(int(n), None if grids is None else grids[i])
        states.append(np.stack([np.interp(new, old, s[:, j]) for j in range(s.shape[1])],
                               axis=1))
        controls.append(np.stack([np.interp(new, old, c[:, j]) for j in range(c.shape[1])],
                                 axis=1))
        taus.append(new)
    return Guess(states, controls, guess.parameters.copy(), guess.durations.copy(),
                 grids=nonuniform_grids(taus))


__all__ = ["Guess", "Multipliers", "resample"]

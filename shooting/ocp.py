"""A multi-phase optimal-control problem as plain data (after acados' ``AcadosOcp`` and Dymos'
phases and linkages).

An :class:`Ocp` is a fixed sequence of :class:`OcpPhase` s. Each phase has its dynamics (an
:class:`~shooting.integrate.OdeSystem`), a number of shooting intervals, bounds on its
free duration and its states, path constraints, and a Lagrange integrand; the guard that
ends it and the jump map applied on leaving it describe the hybrid system for the
re-simulation (:mod:`shooting.certificate`), and, with ``switching=True``, the guard's
value is constrained to zero at the phase's last node. Phase ``i`` is linked to phase
``i + 1`` by its jump map (identity when there is none). Free parameters are global.

The objective (:class:`Ocp`) is ``J = w L (or w L / T) + sum_j c_j phi_j + T``: the sum
``L`` of the Lagrange integrals (optionally divided by the total duration T), the
terminal (Mayer) terms ``phi_j`` (:class:`TerminalCost`, at any phase end or node), and
the total duration when ``minimum_time``; ``sense="maximize"`` maximizes it. Terminal
constraints on any phase end are :class:`PointConstraint` s at ``node=-1``.

Nothing here integrates or solves: :mod:`shooting.transcription` turns an ``Ocp`` into an
NLP and :mod:`shooting.solve` hands that NLP to Ipopt.

Every kernel follows ``docs/kernel-contract.md``: ``k(t, x, u, p, data, out, jac,
want_jac)`` with Jacobian columns ``[x | u | p | t]``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from shooting.contract import check_arity
from shooting.events import Guard, Jump
from shooting.hybrid import Phase
from shooting.integrate import OdeSystem

Bound = float | Sequence[float] | np.ndarray
"""A bound: a number (every row), or one value per row."""
BoundProfile = Bound | Callable[[float], np.ndarray]
"""A bound that may vary along a phase: a :data:`Bound`, or a function of the normalized
phase time tau in [0, 1] returning one value per row."""

INF = np.inf


def row_bound(value: Bound, m: int, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return np.full(m, float(arr))
    arr = arr.reshape(-1)
    if arr.shape[0] != m:
        raise ValueError(f"{what} has {arr.shape[0]} entries, expected {m}")
    return arr.copy()


def _validate(owner: str, m: int, **bounds: Any) -> None:
    """Every bound given (not None, not a profile function) has one entry or ``m``;
    the message names the owner and the field (``phase 'slide': final_upper``)."""
    for name, value in bounds.items():
        if value is not None and not callable(value):
            row_bound(value, m, f"{owner}: {name}")


def node_taus(intervals: int, grid: Sequence[float] | None = None) -> np.ndarray:
    """Node times in normalized phase time: ``grid``, or ``intervals`` uniform ones."""
    if grid is None:
        return np.linspace(0.0, 1.0, intervals + 1)
    return np.asarray(grid, dtype=float)


def bound_at(bound: BoundProfile, tau: float, m: int, what: str = "bound") -> np.ndarray:
    """The value of a bound (profile) at normalized phase time ``tau``: (m,)."""
    if callable(bound):
        return row_bound(bound(float(tau)), m, what)
    return row_bound(bound, m, what)


@dataclass(frozen=True)
class PathConstraint:
    """``lower(tau) <= g(t, x, u, p)[rows] <= upper(tau)`` along a phase.

    ``kernel`` writes ``n_out`` values; ``rows`` selects the constrained ones (None: all).
    Imposed at the shooting nodes listed in ``nodes`` (None: every node 0..N; negative
    indices count from the end) and, with ``steps=True``, also at the integrator's interior
    steps (fixed-step schemes only: the NLP needs a fixed number of constraints).
    ``lower``/``upper`` may depend on the normalized phase time tau (a taper, say); a
    bound of -inf/+inf leaves that side free. ``scale`` is the rows' typical magnitude
    (the NLP sees g / scale).
    """

    kernel: Any
    n_out: int
    lower: BoundProfile = 0.0
    upper: BoundProfile = INF
    rows: Sequence[int] | None = None
    nodes: Sequence[int] | None = None
    steps: bool = False
    scale: Bound = 1.0
    name: str = ""
    row_names: Sequence[str] | None = None

    def __post_init__(self) -> None:
        if self.n_out < 1:
            raise ValueError("a path constraint needs n_out >= 1")
        rows = tuple(range(self.n_out)) if self.rows is None else tuple(int(r) for r in
                                                                       self.rows)
        if not rows or min(rows) < 0 or max(rows) >= self.n_out:
            raise ValueError(f"rows {rows} must lie in 0..{self.n_out - 1}")
        object.__setattr__(self, "rows", rows)
        if self.row_names is not None and len(self.row_names) != self.n_out:
            raise ValueError("row_names names every kernel output (n_out of them)")
        owner = f"path constraint {self.name!r}"
        check_arity(self.kernel, owner)
        _validate(owner, len(rows), lower=self.lower, upper=self.upper, scale=self.scale)

    @property
    def m(self) -> int:
        """Number of constrained rows."""
        return len(self.rows)

    def names(self) -> list[str]:
        """Names of the constrained rows."""
        base = self.name or "path"
        if self.row_names is None:
            return [f"{base}[{r}]" for r in self.rows]
        return [self.row_names[r] for r in self.rows]


@dataclass(frozen=True)
class PointConstraint:
    """``lower <= g(t, x, u, p)[rows] <= upper`` at one node of one phase (boundary,
    switching or event conditions: a touchdown impulse, a start condition, ...).

    ``node`` counts from the phase start (negative: from its end, -1 the last node); x and
    u are the node's state and control, t its time.
    """

    phase: str
    kernel: Any
    n_out: int
    node: int = -1
    lower: Bound = 0.0
    upper: Bound = 0.0
    rows: Sequence[int] | None = None
    scale: Bound = 1.0
    name: str = ""

    def __post_init__(self) -> None:
        rows = tuple(range(self.n_out)) if self.rows is None else tuple(int(r) for r in
                                                                       self.rows)
        if not rows or min(rows) < 0 or max(rows) >= self.n_out:
            raise ValueError(f"rows {rows} must lie in 0..{self.n_out - 1}")
        object.__setattr__(self, "rows", rows)
        owner = f"point constraint {self.name!r}"
        check_arity(self.kernel, owner)
        _validate(owner, len(rows), lower=self.lower, upper=self.upper, scale=self.scale)

    @property
    def m(self) -> int:
        return len(self.rows)


@dataclass(frozen=True)
class TerminalCost:
    """A Mayer term ``weight * phi(t, x, u, p)`` of the objective, at one node of one phase.

    ``kernel`` follows the kernel contract with one output (its Jacobian row ``[d/dx |
    d/du | d/dp | d/dt]``); ``node`` counts as in :class:`PointConstraint` (-1, the
    default: the phase's end, so ``phi(x(T_i), p, T_i)`` with t the absolute end time).
    """

    phase: str
    kernel: Any
    node: int = -1
    weight: float = 1.0
    name: str = ""

    def __post_init__(self) -> None:
        check_arity(self.kernel, f"terminal cost {self.name!r}")


SENSES = ("minimize", "maximize")


@dataclass(frozen=True)
class OcpPhase:
    """One phase: dynamics, shooting grid, duration and state bounds, constraints, cost.

    * ``system``: the dynamics (its own ``quad`` is ignored; the integrand is ``lagrange``).
    * ``intervals``: number of shooting intervals N (uniform in normalized time, unless
      ``grid`` says otherwise).
    * ``grid``: the N + 1 node times in normalized phase time, increasing from 0 to 1
      (None: uniform); :mod:`shooting.regrid` makes such grids where the solution needs
      them. The lifted transcription only: the condensed one assumes uniform intervals.
    * ``duration``: (lower, upper) bounds of the free duration; equal values fix it.
    * ``state_lower``/``state_upper``: bounds on every node state; ``initial_*`` and
      ``final_*`` tighten them at the first and last node (None: no extra bound).
    * ``path``: :class:`PathConstraint` s.
    * ``lagrange``: kernel of the Lagrange integrand (one output), or None.
    * ``guard``: the event ending the phase (re-simulation); with ``switching`` its value
      is constrained to 0 at the last node (MUSCOD's switching condition). Set
      ``switching=False`` where another constraint implies it (it would be degenerate).
    * ``section``: the guard marks a section of the motion, not an event of its physics
      (a flight apex: the dynamics and the state go on unchanged across it). The
      re-simulation then ends the phase at the NLP's time and checks the guard's value
      there; a crossing before it is reported, not failed (near a tangency, e.g. an apex
      where the body's vertical acceleration is nearly zero, the first crossing is
      ill-conditioned and can move by microseconds with the last digits of the state).
    * ``jump``: map applied on leaving the phase (linkage to the next one; None: identity).
    * ``entry_data``: the phase's ``data`` from its entry time and state, for the
      re-simulation (as :class:`shooting.hybrid.Phase`); the NLP uses ``system.data``.
    * ``state_scale``: typical magnitude of each state (scaling of nodes and of the
      matching conditions).
    """

    name: str
    system: OdeSystem
    intervals: int
    duration: tuple[float, float]
    state_lower: Bound = -INF
    state_upper: Bound = INF
    initial_lower: Bound | None = None
    initial_upper: Bound | None = None
    final_lower: Bound | None = None
    final_upper: Bound | None = None
    path: Sequence[PathConstraint] = ()
    lagrange: Any = None
    guard: Guard | None = None
    switching: bool = True
    section: bool = False
    jump: Jump | None = None
    entry_data: Callable[[float, np.ndarray], np.ndarray] | None = None
    state_scale: Bound = 1.0
    grid: Sequence[float] | None = None

    def __post_init__(self) -> None:
        if self.intervals < 1:
            raise ValueError(f"phase {self.name!r}: intervals must be >= 1")
        if self.grid is not None:
            tau = np.asarray(self.grid, dtype=float).reshape(-1)
            if tau.shape[0] != self.intervals + 1 or tau[0] != 0.0 or tau[-1] != 1.0 or \
                    np.any(np.diff(tau) <= 0.0):
                raise ValueError(f"phase {self.name!r}: grid needs {self.intervals + 1} "
                                 "increasing node times from 0 to 1")
            object.__setattr__(self, "grid", tuple(tau.tolist()))
        lo, hi = (float(v) for v in self.duration)
        if not 0.0 <= lo <= hi:
            raise ValueError(f"phase {self.name!r}: duration bounds need 0 <= lower <= upper,"
                             f" got ({lo}, {hi})")
        object.__setattr__(self, "duration", (lo, hi))
        object.__setattr__(self, "path", tuple(self.path))
        if self.switching and self.guard is None:
            object.__setattr__(self, "switching", False)
        owner = f"phase {self.name!r}"
        _validate(owner, self.nx, state_lower=self.state_lower, state_upper=self.state_upper,
                  initial_lower=self.initial_lower, initial_upper=self.initial_upper,
                  final_lower=self.final_lower, final_upper=self.final_upper,
                  state_scale=self.state_scale)
        check_arity(self.system.rhs, f"{owner}: dynamics (system.rhs)")
        for what, kernel in (("lagrange", self.lagrange),
                             ("guard", None if self.guard is None else self.guard.kernel),
                             ("jump", None if self.jump is None else self.jump.kernel)):
            if kernel is not None:
                check_arity(kernel, f"{owner}: {what}")

    @property
    def nx(self) -> int:
        return self.system.nx

    @property
    def taus(self) -> np.ndarray:
        """The node times in normalized phase time (N + 1,)."""
        return node_taus(self.intervals, self.grid)

    def as_hybrid(self) -> Phase:
        """The phase as the hybrid simulator sees it (ended by its guard, or by its grid
        where the guard is a ``section``; jump on exit)."""
        return Phase(self.system, None if self.section else self.guard, self.jump,
                     self.name, self.entry_data)


@dataclass(frozen=True)
class Ocp:
    """A multi-phase optimal-control problem.

    * ``phases``: run in this order; phase i's end is linked to phase i + 1's start by
      phase i's jump map. All phases share ``nu`` controls and the parameters.
    * controls are continuous piecewise linear on each phase's grid (MUSCOD style); with
      ``continuous_controls`` the last node value of a phase is the first of the next;
      with ``periodic_controls`` the last of the last phase is the first of the first.
    * ``parameter_lower``/``parameter_upper`` (np,): bounds of the free parameters (equal
      values fix one).
    * ``periodic``: with ``periodic_shift`` (nx,) d: ``x_end = x_start + d T`` (T the total
      duration) on ``periodic_states`` (None: all); requires equal nx at both ends.
    * ``point``: :class:`PointConstraint` s.
    * ``per_duration``: the Lagrange part of the objective is (sum of Lagrange integrals)
      / T, times ``objective_weight`` (e.g. 1 / v for a cost of transport per unit weight).
    * ``terminal``: :class:`TerminalCost` s (Mayer terms) added to the objective.
    * ``minimum_time``: the total duration T is added to the objective (with no other
      term: a minimum-time problem; beside a Lagrange term: a time-effort trade-off).
    * ``sense``: ``"minimize"`` or ``"maximize"`` the objective. Ipopt minimizes
      ``sign * J`` (:attr:`sign`); results report J itself.
    * scaling: ``control_scale`` (nu,), ``parameter_scale`` (np,), ``duration_scale``, and
      ``objective_scale`` (typical objective magnitude).
    """

    phases: Sequence[OcpPhase]
    nu: int
    np: int
    parameter_lower: Bound = -INF
    parameter_upper: Bound = INF
    parameter_names: Sequence[str] | None = None
    control_names: Sequence[str] | None = None
    control_lower: Bound = -INF
    control_upper: Bound = INF
    continuous_controls: bool = True
    periodic_controls: bool = False
    periodic: bool = False
    periodic_shift: Bound = 0.0
    periodic_states: Sequence[int] | None = None
    point: Sequence[PointConstraint] = ()
    per_duration: bool = False
    objective_weight: float = 1.0
    control_scale: Bound = 1.0
    parameter_scale: Bound = 1.0
    duration_scale: float = 1.0
    objective_scale: float = 1.0
    name: str = ""
    metadata: dict[str, Any] = field(default_factory=dict)
    terminal: Sequence[TerminalCost] = ()
    minimum_time: bool = False
    sense: str = "minimize"

    def __post_init__(self) -> None:
        phases = tuple(self.phases)
        if not phases:
            raise ValueError("an Ocp needs at least one phase")
        names = [ph.name for ph in phases]
        if len(set(names)) != len(names):
            raise ValueError(f"phase names must be distinct, got {names}")
        for ph in phases:
            if ph.system.nu != self.nu:
                raise ValueError(f"phase {ph.name!r} has nu={ph.system.nu}, the Ocp {self.nu}")
        for a, b in zip(phases[:-1], phases[1:], strict=True):
            out = a.nx if a.jump is None or a.jump.nx_plus is None else a.jump.nx_plus
            if out != b.nx:
                raise ValueError(f"phase {a.name!r} ends with nx={out}, {b.name!r} starts with"
                                 f" nx={b.nx}")
        if self.periodic and phases[0].nx != phases[-1].nx:
            raise ValueError("periodicity needs equal nx in the first and the last phase")
        for pc in self.point:
            if pc.phase not in names:
                raise ValueError(f"point constraint {pc.name!r}: no phase {pc.phase!r}")
        for tc in self.terminal:
            if tc.phase not in names:
                raise ValueError(f"terminal cost {tc.name!r}: no phase {tc.phase!r}")
        if self.sense not in SENSES:
            raise ValueError(f"sense must be one of {SENSES}, got {self.sense!r}")
        if self.parameter_names is not None and len(self.parameter_names) != self.np:
            raise ValueError("parameter_names must name all np parameters")
        _validate("Ocp", self.nu, control_lower=self.control_lower,
                  control_upper=self.control_upper, control_scale=self.control_scale)
        _validate("Ocp", self.np, parameter_lower=self.parameter_lower,
                  parameter_upper=self.parameter_upper, parameter_scale=self.parameter_scale)
        _validate("Ocp", phases[0].nx, periodic_shift=self.periodic_shift)
        object.__setattr__(self, "phases", phases)
        object.__setattr__(self, "point", tuple(self.point))
        object.__setattr__(self, "terminal", tuple(self.terminal))

    @property
    def sign(self) -> float:
        """+1 to minimize, -1 to maximize: the NLP minimizes ``sign * J``."""
        return -1.0 if self.sense == "maximize" else 1.0

    @property
    def lagrange_only(self) -> bool:
        """The objective is the Lagrange part alone, minimized (no terminal term, no time
        term, no maximize): the NLP's objective code path is then that of the Lagrange
        problems, bit for bit."""
        return not self.terminal and not self.minimum_time and self.sense == "minimize"

    def phase(self, name: str) -> OcpPhase:
        for ph in self.phases:
            if ph.name == name:
                return ph
        raise KeyError(name)

    def phase_index(self, name: str) -> int:
        return [ph.name for ph in self.phases].index(name)


__all__ = ["INF", "SENSES", "Bound", "BoundProfile", "Ocp", "OcpPhase", "PathConstraint",
           "PointConstraint", "TerminalCost", "bound_at", "node_taus"]

"""The layout of a direct multiple-shooting NLP: which variable and which constraint row
is what, and the fixed sparsity of its Jacobian, made once from an :class:`~shooting.ocp.Ocp`
and its :class:`ShootingOptions` (the evaluation at a point is :mod:`shooting.transcription`'s).

NLP variables, in this order: the node states of every phase (N_i + 1 nodes each), the
control node values (continuous piecewise-linear controls, shared across phase boundaries
and optionally periodic: see :class:`~shooting.ocp.Ocp`), the free parameters, the phase
durations. Constraints, in this order:

* matching: the end state of each shooting interval (integrated from its start node with
  the interval's linear control piece, :func:`~shooting.integrate.integrate_phase`)
  equals the next node;
* linkage: phase i + 1 starts where phase i's jump map sends its last node;
* switching: the guard of a phase is zero at its last node (MUSCOD's switching
  condition; the event is imposed, not detected, inside the NLP);
* path constraints at the selected nodes and, optionally, at the integrator's interior
  steps (their exact sensitivities come from the same integration);
* point constraints at single nodes; periodicity ``x_end = x_start + d T``.

The Jacobian has one fixed COO pattern of dense blocks: per interval, its rows against
its start node, its two control nodes, the parameters and the durations that set its
time grid (phases 0..i); per node constraint likewise with one control node. Values are
written in place into that pattern; nothing dense of the NLP's size is ever built.

Per phase, a :class:`PhaseLayout` holds its columns (state nodes, control nodes), the
time coefficients of its nodes and intervals, its fixed step counts and the
:class:`Samples` of its step constraints, and its constraint blocks; the transcriptions,
the Hessian, the certificate and refinement read the layout through these names.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from shooting.guess import Guess, nonuniform_grids
from shooting.integrate import OdeSystem
from shooting.ocp import INF, Ocp, OcpPhase, PathConstraint, bound_at, row_bound


@dataclass(frozen=True)
class ShootingOptions:
    """How the shooting intervals are integrated.

    ``n_steps`` fixed steps of ``method`` per interval: one number for every phase, or per
    phase a number or a tuple with one count per interval (fixed steps are the default,
    and required for path constraints on the integrator's steps; :mod:`shooting.accuracy`
    chooses them from an error estimate); or ``n_steps=None`` for the scheme's error
    control (``rtol``, ``atol``; derivatives then freeze the step sequence).

    ``path_samples`` and ``path_stride``: the path constraints with ``steps=True`` hold at
    interior integrator steps of every interval, at least ``path_samples`` of them (one
    number, or one per phase; None: every step) and at least one every ``path_stride``
    steps (None: no such floor), spread evenly. The accuracy of the integration and the
    density of the constraint samples are then separate choices: a stiff interval's 150
    steps need not be 150 constraint samples (the certificate checks between them).

    ``check_derivatives`` (or the environment variable ``SHOOTING_CHECK_DERIVATIVES=1``):
    at the first point evaluated, every kernel not yet checked in this process has its
    Jacobian compared with central differences (:mod:`shooting.check`), and a wrong one
    raises :class:`~shooting.check.DerivativeError` with a table of its worst entries.

    ``threads``: how many threads share the exact Hessian's interval blocks (its compiled
    core runs without the GIL); 1 where other processes use the other cores (a study's
    workers).

    ``transcription``: ``"lifted"`` (:class:`~shooting.transcription.MultipleShooting`)
    or ``"condensed"`` (:class:`~shooting.condensing.CondensedShooting`); build either
    with :func:`shooting.condensing.transcribe`, which reads it.
    """

    method: str = "rk4"
    n_steps: int | tuple[int | tuple[int, ...], ...] | None = 4
    path_samples: int | tuple[int, ...] | None = None
    path_stride: int | None = None
    refine_per_interval: bool = True  # shooting.accuracy: step counts per interval, or per phase
    rtol: float = 1e-8
    atol: float = 1e-10
    max_steps: int = 2000
    eager_derivatives: bool = True
    transcription: str = "lifted"   # or "condensed" (shooting.condensing.transcribe)
    check_derivatives: bool = False
    threads: int = 1

    def __post_init__(self) -> None:
        # read back from JSON, the counts come as lists: one hashable, comparable form
        object.__setattr__(self, "n_steps", _as_counts(self.n_steps))
        object.__setattr__(self, "path_samples", _as_counts(self.path_samples))


@dataclass
class Block:
    """A family of constraint rows whose Jacobian is a stack of dense blocks."""

    name: str
    rows: slice
    jac: slice                      # its entries in the COO value array
    shape: tuple[int, ...] = ()     # (items, rows per item, columns per item)


@dataclass
class PhaseLayout:
    index: int
    phase: OcpPhase
    system: OdeSystem               # with the Lagrange integrand as its quadrature
    N: int
    nx: int
    xcols: np.ndarray               # (N + 1, nx) NLP index of every node state
    gidx: np.ndarray                # (N + 1,) global control node of every node
    ucols: np.ndarray               # (N + 1, nu)
    taus: np.ndarray                # (N + 1,) node times in normalized phase time
    node_cols: np.ndarray           # (N + 1, nx + nu + np + i + 1) local columns of a node
    interval_cols: np.ndarray       # (N, nx + 2 nu + np + i + 1) local columns of an interval
    node_tcoef: np.ndarray          # (N + 1, i + 1) d t_k / d T_j
    interval_tcoef: np.ndarray      # (N, 2, i + 1) d (h, t0_k) / d T_j
    path_nodes: list[np.ndarray] = field(default_factory=list)
    steps: np.ndarray | None = None  # (N,) fixed steps of each interval (None: error-controlled)
    samples: Samples | None = None   # where the constraints on the steps hold
    # filled by the constraint layout
    matching: Block | None = None
    matching_dense: int = 0
    linkage: Block | None = None
    switching: Block | None = None
    path_blocks: list[tuple] = field(default_factory=list)

    @property
    def n_steps(self) -> int | tuple[int, ...] | None:
        """The phase's ``ShootingOptions.n_steps`` entry (:func:`phase_step_counts`)."""
        return None if self.steps is None else phase_step_counts(self.steps)

    # On a uniform grid (``OcpPhase.grid`` None) the times below are computed as
    # h = T / N, t_k = start + T k / N, as before non-uniform grids existed: T * diff(tau)
    # differs from T / N in the last bit, and a study re-run must reproduce its optima.

    def interval_times(self, T: np.ndarray, t_start: np.ndarray) -> tuple[np.ndarray,
                                                                          np.ndarray]:
        """Every interval's length and absolute start time (N,), (N,), for the phase
        durations ``T`` and phase start times ``t_start``."""
        if self.phase.grid is None:
            h = T[self.index] / self.N
            return np.full(self.N, h), t_start[self.index] + h * np.arange(self.N)
        return T[self.index] * np.diff(self.taus), \
            t_start[self.index] + T[self.index] * self.taus[:-1]

    def node_times(self, duration: float, start: float, nodes: np.ndarray) -> np.ndarray:
        """The absolute times of ``nodes`` for the phase's ``duration`` and ``start``."""
        if self.phase.grid is None:
            return start + duration * nodes / self.N
        return start + duration * self.taus[nodes]

    def sample_taus(self, interval: np.ndarray, fraction: np.ndarray) -> np.ndarray:
        """Normalized phase times of points ``fraction`` of the way through ``interval``."""
        if self.phase.grid is None:
            return (interval + fraction) / self.N
        return self.taus[interval] + np.diff(self.taus)[interval] * fraction


def time_coefficients(ph: OcpPhase) -> tuple[np.ndarray, np.ndarray]:
    """d h_k / d T_i (N,) and d t_k / d T_i (N + 1,) of a phase's own duration (a uniform
    grid's as 1 / N and k / N: see :meth:`PhaseLayout.interval_times`)."""
    if ph.grid is None:
        return np.full(ph.intervals, 1.0 / ph.intervals), \
            np.arange(ph.intervals + 1) / ph.intervals
    return np.diff(ph.taus), ph.taus


def phase_step_counts(steps: np.ndarray) -> int | tuple[int, ...]:
    """A phase's per-interval step counts as a ``ShootingOptions.n_steps`` entry: one
    number when every interval has the same, else one per interval."""
    if np.all(steps == steps[0]):
        return int(steps[0])
    return tuple(int(n) for n in steps)


def _as_counts(value: Any) -> Any:
    if value is None or isinstance(value, int | np.integer):
        return None if value is None else int(value)
    return tuple(_as_counts(v) for v in value)


def _interval_steps(n_steps: int | tuple[int, ...] | None, N: int,
                    phase: str) -> np.ndarray | None:
    if n_steps is None:
        return None
    steps = np.full(N, n_steps, dtype=np.int64) if isinstance(n_steps, int) else \
        np.asarray(n_steps, dtype=np.int64)
    if steps.shape != (N,) or np.any(steps < 1):
        raise ValueError(f"n_steps of phase {phase}: one count >= 1 or {N} of them, "
                         f"got {n_steps}")
    return steps


@dataclass(frozen=True)
class Samples:
    """The interior integrator steps of a phase where its step constraints hold, as flat
    arrays over the samples (interval by interval): ``interval``, ``step`` (its index in
    the interval, 1 .. n_k - 1), ``ordinal`` (1, 2, ... within the interval); ``counts``
    (N,) and ``offsets`` (N + 1,) per interval."""

    interval: np.ndarray
    step: np.ndarray
    ordinal: np.ndarray
    counts: np.ndarray
    offsets: np.ndarray

    @property
    def size(self) -> int:
        return int(self.step.size)

    @classmethod
    def of(cls, steps: np.ndarray | None, samples: int | None,
           stride: int | None) -> Samples | None:
        """Per interval of ``steps`` (N,) counts: every interior step (``samples`` None),
        or at least ``samples`` of them and at least one every ``stride`` steps, spread
        evenly (the nearest steps)."""
        if steps is None:
            return None
        if samples is not None and samples < 1:
            raise ValueError(f"path_samples must be at least 1, got {samples}")
        if stride is not None and stride < 1:
            raise ValueError(f"path_stride must be at least 1, got {stride}")
        per = []
        for n in steps.tolist():
            if samples is None:
                c = n - 1
            else:
                floor = 0 if stride is None else -(-n // stride) - 1
                c = min(n - 1, max(samples, floor))
            j = np.arange(1, c + 1)
            # c + 1 <= n: the targets are >= 1 step apart, so the nearest steps differ
            per.append(np.rint(j * n / (c + 1)).astype(np.int64))
        counts = np.array([a.size for a in per], dtype=np.int64)
        offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        cat = np.concatenate(per) if per else np.zeros(0, dtype=np.int64)
        interval = np.repeat(np.arange(steps.size), counts)
        ordinal = np.arange(cat.size) - offsets[interval] + 1
        return cls(interval, cat, ordinal, counts, offsets)

    def flat(self, which: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For integrations of the intervals ``which`` (n,), every sample of each: its
        integration row, its step index, and its index among this phase's samples."""
        counts = self.counts[which]
        rows = np.repeat(np.arange(which.size), counts)
        first = np.concatenate([[0], np.cumsum(counts)[:-1]])
        pos = np.repeat(self.offsets[which] - first, counts) + np.arange(rows.size)
        return rows, self.step[pos], pos


def _bad_node(ph: OcpPhase, c: PathConstraint, k: Any) -> int:
    raise ValueError(f"phase {ph.name!r}, path constraint {c.name!r}: node {k} outside "
                     f"0..{ph.intervals}")

def _dense(n_items: int, m: int, item_cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows/cols of a stack of n_items dense (m x L) blocks, item_cols (n_items, L)."""
    L = item_cols.shape[1]
    r = np.broadcast_to(np.arange(n_items * m).reshape(n_items, m, 1), (n_items, m, L))
    c = np.broadcast_to(item_cols[:, None, :], (n_items, m, L))
    return r, c


class _Rows:
    """The constraint rows as they are laid out: each block's rows, Jacobian entries,
    bounds, scales and names appended in order; ``const``: the Jacobian entries that are
    constants (slice, values)."""

    def __init__(self) -> None:
        self.m = self.nnz = 0
        self.blocks: list[Block] = []
        self.names: list[str] = []
        self.const: list[tuple[slice, np.ndarray]] = []
        self._rows: list[np.ndarray] = []
        self._cols: list[np.ndarray] = []
        self._lo: list[np.ndarray] = []
        self._hi: list[np.ndarray] = []
        self._scale: list[np.ndarray] = []

    def add(self, name: str, n_rows: int, r: np.ndarray, c: np.ndarray, lo: np.ndarray,
            hi: np.ndarray, scale: np.ndarray, names: list[str],
            shape: tuple[int, ...] = ()) -> Block:
        """A block of ``n_rows`` rows with Jacobian entries at (r, c), r counted from the
        block's first row."""
        blk = Block(name, slice(self.m, self.m + n_rows), slice(self.nnz, self.nnz + r.size),
                    shape)
        self._rows.append(self.m + r.ravel())
        self._cols.append(c.ravel())
        self._lo.append(lo)
        self._hi.append(hi)
        self._scale.append(scale)
        self.names.extend(names)
        self.m += n_rows
        self.nnz += r.size
        self.blocks.append(blk)
        return blk

    def pattern(self) -> tuple[np.ndarray, np.ndarray]:
        """The Jacobian's row and column indices (int64)."""
        return _stack(self._rows, np.int64), _stack(self._cols, np.int64)

    def stacked(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The rows' lower and upper bounds and scales."""
        return _stack(self._lo), _stack(self._hi), _stack(self._scale)


def _stack(parts: list[np.ndarray], dtype: Any = None) -> np.ndarray:
    """The parts one after another (empty: a float or ``dtype`` array of none)."""
    if not parts:
        return np.zeros(0, dtype or float)
    out = np.concatenate(parts)
    return out if dtype is None else out.astype(dtype)


class ShootingLayout:
    """The variables, constraint rows, bounds, scales and Jacobian pattern of the
    multiple-shooting NLP of ``ocp`` under ``options`` (module docstring): sizes ``n``,
    ``m``, ``nnz``; ``lower``/``upper``, ``cl``/``cu``; ``x_scaling``, ``g_scaling``,
    ``obj_scaling``; one :class:`PhaseLayout` per phase in ``layouts``; the columns of
    the parameters (``pcols``) and durations (``tcols``). :meth:`pack` and
    :meth:`unpack` map a :class:`~shooting.guess.Guess` to a point and back."""

    def __init__(self, ocp: Ocp, options: ShootingOptions | None = None) -> None:
        self.ocp = ocp
        self.options = options or ShootingOptions()
        if self.options.n_steps is None and any(c.steps for ph in ocp.phases for c in ph.path):
            raise ValueError("path constraints on the integrator's steps need a fixed-step "
                             "scheme (ShootingOptions.n_steps)")
        self.nph = len(ocp.phases)
        self.nu = ocp.nu
        self.np = ocp.np
        self._layout_variables()
        self._layout_constraints()
        self.terminal_items = [(tc, lay, tc.node % (lay.N + 1)) for tc in ocp.terminal
                               for lay in [self.layouts[ocp.phase_index(tc.phase)]]]
        for tc, lay, _ in self.terminal_items:
            if not -(lay.N + 1) <= tc.node <= lay.N:
                raise ValueError(f"terminal cost {tc.name!r}: node {tc.node} outside "
                                 f"0..{lay.N} of phase {lay.phase.name!r}")

    # -- variables -----------------------------------------------------------------------
    def _layout_variables(self) -> None:
        ocp, nu, npar = self.ocp, self.nu, self.np
        off = 0
        x_blocks = []
        for ph in ocp.phases:
            x_blocks.append(off + np.arange((ph.intervals + 1) * ph.nx).reshape(
                ph.intervals + 1, ph.nx))
            off += (ph.intervals + 1) * ph.nx
        self.n_states = off
        # control node numbering (module docstring of shooting.ocp)
        gidx, g = [], 0
        for ph in ocp.phases:
            if ocp.continuous_controls:
                gidx.append(g + np.arange(ph.intervals + 1))
                g += ph.intervals
            else:
                gidx.append(g + np.arange(ph.intervals + 1))
                g += ph.intervals + 1
        n_ctrl = g + 1 if ocp.continuous_controls else g
        if ocp.periodic_controls:
            gidx[-1] = gidx[-1].copy()
            gidx[-1][-1] = 0
            n_ctrl -= 1
        if n_ctrl < 2:
            raise ValueError("the control parametrization needs at least two nodes")
        self.n_controls = n_ctrl
        self.uoff = off
        off += n_ctrl * nu
        self.pcols = off + np.arange(npar)
        off += npar
        self.tcols = off + np.arange(self.nph)
        off += self.nph
        self.n = off
        self.layouts: list[PhaseLayout] = []
        for i, ph in enumerate(ocp.phases):
            N = ph.intervals
            ucols = self.uoff + gidx[i][:, None] * nu + np.arange(nu)[None, :]
            taus = ph.taus
            dh, dt = time_coefficients(ph)
            ones = np.ones((N + 1, i))
            node_tcoef = np.hstack([ones, dt[:, None]])
            node_cols = np.hstack([x_blocks[i], ucols, np.tile(self.pcols, (N + 1, 1)),
                                   np.tile(self.tcols[:i + 1], (N + 1, 1))])
            itc = np.zeros((N, 2, i + 1))
            itc[:, 0, i] = dh
            itc[:, 1, :i] = 1.0
            itc[:, 1, i] = dt[:N]
            interval_cols = np.hstack([x_blocks[i][:N], ucols[:N], ucols[1:],
                                       np.tile(self.pcols, (N, 1)),
                                       np.tile(self.tcols[:i + 1], (N, 1))])
            system = OdeSystem(ph.system.rhs, ph.nx, nu, data=ph.system.data,
                               quad=ph.lagrange, nquad=0 if ph.lagrange is None else 1,
                               name=ph.name, autonomous=ph.system.autonomous)
            lay = PhaseLayout(i, ph, system, N, ph.nx, x_blocks[i], gidx[i], ucols,
                               taus, node_cols, interval_cols, node_tcoef, itc,
                               steps=_interval_steps(self.phase_steps(i), N, ph.name))
            lay.samples = Samples.of(lay.steps, self._per_phase(
                self.options.path_samples, i, "path_samples"), self.options.path_stride)
            for c in ph.path:
                nodes = range(N + 1) if c.nodes is None else c.nodes
                sel = sorted({int(k_) % (N + 1) if -(N + 1) <= int(k_) <= N else
                              _bad_node(ph, c, k_) for k_ in nodes})
                lay.path_nodes.append(np.asarray(sel, dtype=np.int64))
            self.layouts.append(lay)
        self.lower, self.upper = self._variable_bounds()
        self.x_scaling = 1.0 / self._variable_scale()

    def phase_steps(self, i: int) -> int | tuple[int, ...] | None:
        """Fixed integrator steps of phase i: one count, or one per interval (None:
        error-controlled)."""
        return self._per_phase(self.options.n_steps, i, "n_steps")

    def phase_samples(self, i: int) -> int | None:
        """The step-constraint samples per interval of phase i (``ShootingOptions.
        path_samples``; None: every step)."""
        return self._per_phase(self.options.path_samples, i, "path_samples")

    def _per_phase(self, value: Any, i: int, name: str) -> Any:
        if value is None or isinstance(value, int | np.integer):
            return value
        if len(value) != self.nph:
            raise ValueError(f"{name} has {len(value)} entries, the Ocp {self.nph} phases")
        return value[i]

    def _variable_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        ocp = self.ocp
        lo = np.full(self.n, -INF)
        hi = np.full(self.n, INF)
        for lay in self.layouts:
            ph = lay.phase
            lo[lay.xcols] = row_bound(ph.state_lower, lay.nx, f"{ph.name}.state_lower")
            hi[lay.xcols] = row_bound(ph.state_upper, lay.nx, f"{ph.name}.state_upper")
            for node, blo, bhi in ((0, ph.initial_lower, ph.initial_upper),
                                   (lay.N, ph.final_lower, ph.final_upper)):
                cols = lay.xcols[node]
                if blo is not None:
                    lo[cols] = np.maximum(lo[cols], row_bound(blo, lay.nx, ph.name))
                if bhi is not None:
                    hi[cols] = np.minimum(hi[cols], row_bound(bhi, lay.nx, ph.name))
        uc = self.uoff + np.arange(self.n_controls * self.nu).reshape(-1, self.nu)
        lo[uc] = row_bound(ocp.control_lower, self.nu, "control_lower")
        hi[uc] = row_bound(ocp.control_upper, self.nu, "control_upper")
        lo[self.pcols] = row_bound(ocp.parameter_lower, self.np, "parameter_lower")
        hi[self.pcols] = row_bound(ocp.parameter_upper, self.np, "parameter_upper")
        for lay in self.layouts:
            lo[self.tcols[lay.index]], hi[self.tcols[lay.index]] = lay.phase.duration
        bad = np.flatnonzero(lo > hi)
        if bad.size:
            raise ValueError(f"empty bounds for variable(s) {[self.variable_name(j) for j in bad]}")
        return lo, hi

    def _variable_scale(self) -> np.ndarray:
        sc = np.ones(self.n)
        for lay in self.layouts:
            sc[lay.xcols] = row_bound(lay.phase.state_scale, lay.nx, "state_scale")
        uc = self.uoff + np.arange(self.n_controls * self.nu).reshape(-1, self.nu)
        sc[uc] = row_bound(self.ocp.control_scale, self.nu, "control_scale")
        sc[self.pcols] = row_bound(self.ocp.parameter_scale, self.np, "parameter_scale")
        sc[self.tcols] = self.ocp.duration_scale
        if not np.all(sc > 0.0):
            raise ValueError("scales must be positive")
        return sc

    def variable_name(self, j: int) -> str:
        """A readable name of NLP variable j (for messages and reports)."""
        for lay in self.layouts:
            if lay.xcols[0, 0] <= j <= lay.xcols[-1, -1]:
                k, c = divmod(j - int(lay.xcols[0, 0]), lay.nx)
                return f"{lay.phase.name}.x[{k}][{c}]"
        if j < (self.pcols[0] if self.np else self.tcols[0]):
            g, c = divmod(j - self.uoff, self.nu)
            names = self.ocp.control_names
            return f"u[{g}].{names[c]}" if names else f"u[{g}][{c}]"
        if self.np and j <= self.pcols[-1]:
            c = j - int(self.pcols[0])
            names = self.ocp.parameter_names
            return f"p.{names[c]}" if names else f"p[{c}]"
        return f"T.{self.ocp.phases[j - int(self.tcols[0])].name}"

    @property
    def layout_key(self) -> str:
        """Identifies the NLP's layout, as a digest that survives JSON: multipliers can be
        reused between NLPs of equal keys (same variables, same constraint rows)."""
        import hashlib

        text = repr((self.n, self.m, self.nnz, self.row_names))
        return hashlib.sha1(text.encode()).hexdigest()

    # -- constraints ---------------------------------------------------------------------
    def _layout_constraints(self) -> None:
        """Every constraint row, in the order the NLP stacks them: the phases' matching
        conditions, the linkages between phases, the switching conditions, the path
        constraints (at the nodes, then between them), the point constraints and the
        periodicity; then the stacked bounds, scales and Jacobian template."""
        rows = _Rows()
        self._const = rows.const
        self._matching_rows(rows)
        self._linkage_rows(rows)
        self._switching_rows(rows)
        self._path_rows(rows)
        self._point_rows(rows)
        self._periodic_rows(rows)
        self.blocks, self.row_names = rows.blocks, rows.names
        self.m, self.nnz = rows.m, rows.nnz
        self._rows, self._cols = rows.pattern()
        self.cl, self.cu, gscale = rows.stacked()
        self.g_scaling = 1.0 / gscale if gscale.size else gscale
        self.obj_scaling = 1.0 / self.ocp.objective_scale
        self._jac_template = np.zeros(self.nnz)
        for sl, vals in self._const:
            self._jac_template[sl] = vals
        self._addresses: dict[int, int] = {}

    def _matching_rows(self, rows: _Rows) -> None:
        """Per phase x_end(node k) - node k+1 = 0: a dense block per interval, and the
        next node's -1 (a constant of the Jacobian)."""
        for lay in self.layouts:
            ph, N, nx = lay.phase, lay.N, lay.nx
            sscale = row_bound(ph.state_scale, nx, "state_scale")
            r, c = _dense(N, nx, lay.interval_cols)
            ri = np.arange(N * nx)
            r_all = np.concatenate([r.ravel(), ri])
            c_all = np.concatenate([c.ravel(), lay.xcols[1:].ravel()])
            names = [f"{ph.name}.matching[{k}][{j}]" for k in range(N) for j in range(nx)]
            blk = rows.add(f"{ph.name}.matching", N * nx, r_all, c_all, np.zeros(N * nx),
                           np.zeros(N * nx), np.tile(sscale, N), names,
                           (N, nx, lay.interval_cols.shape[1]))
            ndense = r.size
            rows.const.append((slice(blk.jac.start + ndense, blk.jac.stop),
                               -np.ones(N * nx)))
            lay.matching = blk
            lay.matching_dense = ndense

    def _linkage_rows(self, rows: _Rows) -> None:
        """Each phase's last node to the next phase's first: the identity, or the phase's
        jump map (a dense block of the node) minus the next start."""
        for lay in self.layouts[:-1]:
            nxt = self.layouts[lay.index + 1]
            nx1 = nxt.nx
            sscale = row_bound(nxt.phase.state_scale, nx1, "state_scale")
            names = [f"{lay.phase.name}->{nxt.phase.name}.linkage[{j}]" for j in range(nx1)]
            eye = np.arange(nx1)
            if lay.phase.jump is None:
                r_all = np.concatenate([eye, eye])
                c_all = np.concatenate([nxt.xcols[0], lay.xcols[-1]])
                blk = rows.add(f"{lay.phase.name}.linkage", nx1, r_all, c_all, np.zeros(nx1),
                               np.zeros(nx1), sscale, names)
                rows.const.append((blk.jac, np.concatenate([np.ones(nx1), -np.ones(nx1)])))
            else:
                r, c = _dense(1, nx1, lay.node_cols[-1:])
                r_all = np.concatenate([r.ravel(), eye])
                c_all = np.concatenate([c.ravel(), nxt.xcols[0]])
                blk = rows.add(f"{lay.phase.name}.linkage", nx1, r_all, c_all, np.zeros(nx1),
                               np.zeros(nx1), sscale, names, (1, nx1, lay.node_cols.shape[1]))
                rows.const.append((slice(blk.jac.start + r.size, blk.jac.stop),
                                   np.ones(nx1)))
            lay.linkage = blk

    def _switching_rows(self, rows: _Rows) -> None:
        """The guard at a switching phase's last node."""
        for lay in self.layouts:
            ph = lay.phase
            lay.switching = None
            if ph.switching:
                r, c = _dense(1, 1, lay.node_cols[-1:])
                lay.switching = rows.add(f"{ph.name}.switching", 1, r, c, np.zeros(1),
                                         np.zeros(1), np.ones(1),
                                         [f"{ph.name}.switching({ph.guard.name})"],
                                         (1, 1, lay.node_cols.shape[1]))

    def _path_rows(self, rows: _Rows) -> None:
        """Per phase and path constraint: its rows at the nodes that carry it, then at the
        integrator's sampled steps (a constraint ``steps`` holds between the nodes)."""
        for lay in self.layouts:
            ph = lay.phase
            lay.path_blocks = []
            for c, nodes in zip(ph.path, lay.path_nodes, strict=True):
                m = c.m
                rn = c.names()
                scale = row_bound(c.scale, m, f"{c.name}.scale")
                blk_n = None
                if nodes.size:
                    r, cc = _dense(nodes.size, m, lay.node_cols[nodes])
                    times = [lay.node_times(1.0, 0.0, k) for k in nodes]
                    lo = np.concatenate([bound_at(c.lower, t, m, c.name) for t in times])
                    hi = np.concatenate([bound_at(c.upper, t, m, c.name) for t in times])
                    names = [f"{ph.name}.{n}@node{k}" for k in nodes for n in rn]
                    blk_n = rows.add(f"{ph.name}.{c.name}@nodes", nodes.size * m, r, cc, lo,
                                     hi, np.tile(scale, nodes.size), names,
                                     (nodes.size, m, lay.node_cols.shape[1]))
                blk_s = None
                sm = lay.samples
                if c.steps and sm is not None and sm.size:
                    K = sm.size
                    items = lay.interval_cols[sm.interval]
                    r, cc = _dense(K, m, items)
                    taus = lay.sample_taus(sm.interval, sm.step / lay.steps[sm.interval])
                    lo = np.concatenate([bound_at(c.lower, t, m, c.name) for t in taus])
                    hi = np.concatenate([bound_at(c.upper, t, m, c.name) for t in taus])
                    # named by the sample's ordinal; a re-solve on other steps carries
                    # their multipliers by position instead (transfer)
                    names = [f"{ph.name}.{n}@step{k}.{j}" for k, j in
                             zip(sm.interval.tolist(), sm.ordinal.tolist(), strict=True)
                             for n in rn]
                    blk_s = rows.add(f"{ph.name}.{c.name}@steps", K * m, r, cc, lo, hi,
                                     np.tile(scale, K), names, (K, m, items.shape[1]))
                lay.path_blocks.append((c, nodes, blk_n, blk_s))

    def _point_rows(self, rows: _Rows) -> None:
        """Each point constraint at its node."""
        self.point_blocks = []
        for pc in self.ocp.point:
            lay = self.layouts[self.ocp.phase_index(pc.phase)]
            node = pc.node % (lay.N + 1)
            r, c = _dense(1, pc.m, lay.node_cols[node:node + 1])
            blk = rows.add(f"point.{pc.name}", pc.m, r, c, row_bound(pc.lower, pc.m, pc.name),
                           row_bound(pc.upper, pc.m, pc.name),
                           row_bound(pc.scale, pc.m, pc.name),
                           [f"{pc.name}[{j}]" for j in pc.rows],
                           (1, pc.m, lay.node_cols.shape[1]))
            self.point_blocks.append((pc, lay, node, blk))

    def _periodic_rows(self, rows: _Rows) -> None:
        """last node - first node - shift x (sum of the durations) = 0 for the periodic
        states: constants of the Jacobian."""
        self.periodic_block = None
        if not self.ocp.periodic:
            return
        first, last = self.layouts[0], self.layouts[-1]
        idx = np.arange(first.nx) if self.ocp.periodic_states is None else \
            np.asarray(self.ocp.periodic_states, dtype=np.int64)
        d = row_bound(self.ocp.periodic_shift, first.nx, "periodic_shift")[idx]
        k = idx.size
        rr = np.arange(k)
        r_all = np.concatenate([rr, rr, np.repeat(rr, self.nph)])
        c_all = np.concatenate([last.xcols[-1][idx], first.xcols[0][idx],
                                np.tile(self.tcols, k)])
        vals = np.concatenate([np.ones(k), -np.ones(k), np.repeat(-d, self.nph)])
        sscale = row_bound(first.phase.state_scale, first.nx, "state_scale")[idx]
        blk = rows.add("periodicity", k, r_all, c_all, np.zeros(k), np.zeros(k), sscale,
                       [f"periodicity[{j}]" for j in idx])
        rows.const.append((blk.jac, vals))
        self.periodic_block = (blk, idx, d)

    # -- guesses ---------------------------------------------------------------------------
    def pack(self, guess: Guess) -> np.ndarray:
        """NLP point from a guess on this transcription's grids (:func:`resample` first
        if the grids differ); at a shared control node the earliest phase's value wins."""
        if guess.intervals != tuple(lay.N for lay in self.layouts):
            raise ValueError(f"guess has intervals {guess.intervals}, the NLP "
                             f"{tuple(lay.N for lay in self.layouts)}: resample it first")
        for i, lay in enumerate(self.layouts):
            if not np.allclose(guess.taus(i), lay.taus, rtol=0.0, atol=1e-12):
                raise ValueError(f"phase {lay.phase.name}: the guess's node times differ from"
                                 " the NLP's grid: resample it first")
        w = np.zeros(self.n)
        for lay, s in zip(self.layouts, guess.states, strict=True):
            if s.shape != lay.xcols.shape:
                raise ValueError(f"phase {lay.phase.name}: states {s.shape}, expected "
                                 f"{lay.xcols.shape}")
            w[lay.xcols] = s
        for lay, c in reversed(list(zip(self.layouts, guess.controls, strict=True))):
            w[lay.ucols[::-1]] = c[::-1]
        w[self.pcols] = guess.parameters
        w[self.tcols] = guess.durations
        return w

    def unpack(self, w: np.ndarray) -> Guess:
        """The guess (solution) a point stands for."""
        return Guess([w[lay.xcols].copy() for lay in self.layouts],
                     [w[lay.ucols].copy() for lay in self.layouts], w[self.pcols].copy(),
                     w[self.tcols].copy(),
                     grids=nonuniform_grids([lay.taus for lay in self.layouts]))

    def step_samples(self) -> dict[str, tuple[np.ndarray, np.ndarray, float]]:
        """The rows of the path constraints held at integrator steps, by constraint row
        and interval (``"ascent.l_max@step3"``): their row indices, their positions in
        the interval (0 .. 1), and the mean spacing of the interval's samples."""
        out: dict[str, tuple[np.ndarray, np.ndarray, float]] = {}
        for lay in self.layouts:
            sm = lay.samples
            for c, _nodes, _blk_n, blk_s in lay.path_blocks:
                if blk_s is None:
                    continue
                rows = np.arange(blk_s.rows.start, blk_s.rows.stop).reshape(sm.size, c.m)
                pos = sm.step / lay.steps[sm.interval]
                for k in range(lay.N):
                    sel = slice(int(sm.offsets[k]), int(sm.offsets[k + 1]))
                    spacing = 1.0 / (int(sm.counts[k]) + 1)
                    for j, name in enumerate(c.names()):
                        out[f"{lay.phase.name}.{name}@step{k}"] = (rows[sel, j], pos[sel],
                                                                   spacing)
        return out


__all__ = ["Block", "PhaseLayout", "Samples", "ShootingLayout", "ShootingOptions",
           "phase_step_counts", "time_coefficients"]

"""The one-stride optimal-control problem of MODEL.md section 4 as a `shooting.Ocp`.

descent flight (apex -> touchdown) --impact--> stance --liftoff--> ascent flight (-> apex),
each phase with a free duration and its own shooting grid (uniform unless refined):

* start at apex: x(0) = 0, ydot(0) = 0 (apex height y(0) free), body pitch phi(0) = 0
  (a symmetry direction otherwise; README, departures);
* switching: touchdown (foot height = 0) at the end of descent, liftoff (lambda_y = 0) at
  the end of stance; the apex at the end of ascent (ydot = 0) is implied by periodicity
  and the start condition, so it is not imposed a second time (it would be degenerate);
* linkage: descent -> stance through the plastic impact map, stance -> ascent identity;
  touchdown impulse Lambda_y >= 0 at the last descent node;
* periodicity of every coordinate and velocity, x(T) = x(0) + v T; controls continuous
  and periodic (MUSCOD-style piecewise linear);
* bounds on every node state: l_min <= l <= l_max, SEA |u_l| <= 0.15, |u_alpha| <= pi/4;
* path constraints at the nodes: motor force |F| <= c_lim P_max / ubar and speed
  |w| <= ubar (1 - c_lim); on the nodes and the integrator's steps: stance lambda_y >= 0,
  flight swing clearance y_f - r_foot >= c s(tau) (`clearance_taper`, cubic), optional friction
  cone |lambda_x| <= mu lambda_y;
* objective: the cost of transport, (integral of the cost rate) / (m g v T), with max(., 0)
  smoothed for the solver; or the motor effort integral(F^2) / T of a homotopy stage.

Nodes where a constraint is implied by another (the switching node of a guard row, the
ascent's first node, a copy of the stance's last, and its last, a copy of the descent's
first through periodicity) do not carry that constraint again: duplicates would make the
constraint Jacobian rank deficient wherever they are active.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from monoped import kernels as kn
from monoped.config import ProblemConfig
from monoped.model import COST_NAMES, Monoped
from monoped.parameters import FREE_PARAMETERS
from monoped.stride import PHASE_NAMES, apex_guard
from shooting import Guard, Jump, OdeSystem
from shooting.ocp import INF, Ocp, OcpPhase, PathConstraint, PointConstraint

EFFORT = "effort"
OBJECTIVES = (*COST_NAMES, EFFORT)

# the YAML's problem defaults are the spec's (one definition: monoped.config)
_PROBLEM = ProblemConfig()
_IV, _C = _PROBLEM.intervals, _PROBLEM.constraints


@dataclass(frozen=True)
class StrideSpec:
    """Everything that defines one stride OCP (one homotopy stage of it).

    ``parameter_lower``/``parameter_upper`` are the free parameters' bounds
    (FREE_PARAMETER_NAMES order; equal values fix one), ``durations`` the (lower, upper)
    bounds of the descent, stance and ascent durations. ``motor_limits=False`` drops the
    motor force and speed rows, ``limit_scale`` r > 1 loosens them to r times MODEL.md's,
    ``limit_slack`` s > 0 by s absolute (relaxed homotopy stages); ``clearance`` is c of the swing
    clearance (0: plain y_f >= r_foot), tapered over ``taper`` of a phase at the
    touchdown and liftoff ends; ``touchdown_speed`` the least downward speed of the foot
    at touchdown; ``friction`` is mu (0: no friction cone).
    """

    objective: str = _PROBLEM.cost
    velocity: float = _PROBLEM.velocity
    intervals: tuple[int, int, int] = (_IV.descent, _IV.stance, _IV.ascent)
    smoothing: float = _PROBLEM.smoothing
    leg_length: bool = _C.leg_length
    motor_position: bool = _C.motor_position
    motor_force: bool = _C.motor_force
    motor_velocity: bool = _C.motor_velocity
    motor_limits: bool = True
    limit_scale: float = 1.0
    limit_slack: float = 0.0
    clearance: float = _C.swing_clearance
    taper: float = 0.25
    touchdown_speed: float = _C.touchdown_speed
    friction: float = _C.friction_coefficient if _C.friction_cone else 0.0
    parameter_lower: tuple[float, ...] = ()
    parameter_upper: tuple[float, ...] = ()
    durations: tuple[tuple[float, float], ...] = ((0.02, 2.0), (0.05, 2.0), (0.02, 2.0))
    parameter_scale: tuple[float, ...] = (10.0, 10.0, 1.0, 1.0, 0.1, 0.1)
    objective_scale: float = 0.3
    grids: tuple[tuple[float, ...] | None, ...] | None = None
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.objective not in OBJECTIVES:
            raise ValueError(f"objective must be one of {OBJECTIVES}, got {self.objective!r}")
        if len(self.intervals) != 3 or min(self.intervals) < 1:
            raise ValueError(f"intervals: three positive counts, got {self.intervals}")
        if self.grids is not None:
            if len(self.grids) != 3 or any(g is not None and len(g) != n + 1 for g, n in
                                           zip(self.grids, self.intervals, strict=True)):
                raise ValueError(f"grids: per phase None or intervals + 1 node times, got "
                                 f"{self.grids} for intervals {self.intervals}")

    def grid(self, phase: int) -> tuple[float, ...] | None:
        """The node times of phase ``phase`` (None: uniform)."""
        return None if self.grids is None else self.grids[phase]


def clearance_taper(tau: float, phase: str, width: float = 0.25) -> float:
    """s(tau) of the swing clearance: 1 away from the contact end of a flight phase,
    falling to 0 at touchdown (descent, tau = 1) or liftoff (ascent, tau = 0) as the cube
    of the distance to that end over the fraction ``width`` of the phase. Cubic, not
    linear: the foot leaves the ground with zero velocity (rolling contact), so its height
    grows like t^2 after liftoff and no linear margin can be met close to it."""
    d = 1.0 - tau if phase == PHASE_NAMES[0] else tau
    return min(1.0, max(d, 0.0) / width) ** 3 if width > 0.0 else 1.0


def _rows(model: Monoped, phase: str, names: Sequence[str], mu: float) -> list[int]:
    all_names = model.path_constraint_names(phase, mu)
    return [all_names.index(n) for n in names]


def _limit_names(spec: StrideSpec) -> list[str]:
    names: list[str] = []
    if not spec.motor_limits:
        return names
    for joint in ("alpha", "l"):
        if spec.motor_force:
            names += [f"F_{joint}_upper", f"F_{joint}_lower"]
        if spec.motor_velocity:
            names += [f"w_{joint}_upper", f"w_{joint}_lower"]
    return names


def state_bounds(model: Monoped, spec: StrideSpec) -> tuple[np.ndarray, np.ndarray]:
    """Bounds on every node state: leg length and SEA motor positions (MODEL.md sec. 4)."""
    lo = np.full(model.nx, -INF)
    hi = np.full(model.nx, INF)
    f = model.fixed
    names = model.coordinates
    if spec.leg_length:
        lo[kn.Q_L], hi[kn.Q_L] = f.l_min, f.l_max
    if spec.motor_position:
        for coord, bound in (("u_alpha", f.u_max_alpha), ("u_l", f.u_max_l)):
            if coord in names:
                i = names.index(coord)
                lo[i], hi[i] = -bound, bound
    return lo, hi


def state_scale(model: Monoped) -> np.ndarray:
    """Typical state magnitudes: positions ~ l_o, angles ~ 0.3 rad, motors ~ 0.1."""
    q = np.ones(model.nq)
    q[kn.Q_PHI] = q[kn.Q_ALPHA] = 0.3
    q[5:] = 0.1
    return np.concatenate([q, np.ones(model.nq)])


def stride_ocp(model: Monoped, spec: StrideSpec) -> Ocp:
    """The stride OCP (module docstring) of ``model`` for ``spec``."""
    nq, nx = model.nq, model.nx
    mu = spec.friction
    if spec.objective == EFFORT:
        lagrange, cost = kn.effort_quad, None
    else:
        lagrange, cost = kn.objective_quad, spec.objective
    flight_data = model.kernel_data(smoothing=spec.smoothing, cost=cost,
                                    limit_scale=spec.limit_scale)
    stance_data = model.kernel_data(contact=0.0, smoothing=spec.smoothing, cost=cost, mu=mu,
                                    limit_scale=spec.limit_scale)
    flight = OdeSystem(kn.flight_rhs, nx, model.nu, data=flight_data, name="flight",
                       autonomous=True)
    stance = OdeSystem(kn.stance_rhs, nx, model.nu, data=stance_data, name="stance",
                       autonomous=True)
    lo, hi = state_bounds(model, spec)
    scale = state_scale(model)
    limits = _limit_names(spec)
    Nd, Ns, Na = spec.intervals

    def limit_rows(phase: str, nodes: Sequence[int] | None) -> list[PathConstraint]:
        """Motor force rows at the nodes (linear in the piecewise-linear control, so the
        nodes bound it everywhere); motor speed rows at the nodes and on the steps."""
        kernel = kn.flight_path if phase == "flight" else kn.stance_path
        names = model.path_constraint_names(phase, mu)
        out = []
        for name, rows, steps in (("motor_force", [r for r in limits if r.startswith("F")],
                                   False),
                                  ("motor_speed", [r for r in limits if r.startswith("w")],
                                   True)):
            if rows:
                out.append(PathConstraint(kernel, len(names), rows=_rows(model, phase, rows, mu),
                                          lower=-spec.limit_slack, nodes=nodes, steps=steps,
                                          name=name, row_names=names))
        return out

    def bounds_on_steps(phase: str) -> list[PathConstraint]:
        """The state bounds (variable bounds at the nodes) between the nodes, on the
        integrator's interior steps: a stiff leg overshoots l_max between two nodes."""
        names = model.path_constraint_names(phase, mu)
        rows = []
        if spec.leg_length:
            rows += ["l_min", "l_max"]
        if spec.motor_position:
            rows += [n for n in names if n.startswith("u_")]
        if not rows:
            return []
        kernel = kn.flight_path if phase == "flight" else kn.stance_path
        return [PathConstraint(kernel, len(names), rows=_rows(model, phase, rows, mu),
                               nodes=(), steps=True, name="state_bounds", row_names=names)]

    def clearance(phase: str, nodes: Sequence[int]) -> PathConstraint:
        c, width = spec.clearance, spec.taper
        return PathConstraint(kn.touchdown_guard, 1,
                              lower=lambda tau: np.array([c * clearance_taper(tau, phase,
                                                                              width)]),
                              nodes=nodes, steps=True, scale=0.1, name="swing_clearance",
                              row_names=("foot_height",))

    stance_path = limit_rows("stance", None) + bounds_on_steps("stance") + [
        PathConstraint(kn.liftoff_guard, 1, lower=0.0, nodes=range(Ns), steps=True,
                       name="normal_force", row_names=("lambda_y",))]
    if mu > 0.0:
        n_out = len(model.path_constraint_names("stance", mu))
        stance_path.append(PathConstraint(
            kn.stance_path, n_out, rows=_rows(model, "stance", ["friction_upper",
                                                                 "friction_lower"], mu),
            nodes=range(Ns), steps=True, name="friction_cone",
            row_names=model.path_constraint_names("stance", mu)))

    def contact_at_entry(t: float, x: np.ndarray) -> np.ndarray:
        return model.kernel_data(contact=model.contact_constraints(x[:nq], 0.0)[0],
                                 smoothing=spec.smoothing, cost=cost, mu=mu,
                                 limit_scale=spec.limit_scale)

    start_lo = np.full(nx, -INF)
    start_hi = np.full(nx, INF)
    start_lo[kn.Q_X] = start_hi[kn.Q_X] = 0.0
    start_lo[nq + kn.Q_Y] = start_hi[nq + kn.Q_Y] = 0.0
    # The body pitch enters the dynamics only through gamma = phi + alpha, the hip spring
    # only through alpha - offset (PEA) or u_alpha - alpha (SEA): shifting phi by c and
    # alpha by -c is free, and acts like a spring offset of any size. Pinning phi at apex
    # removes that flat direction and leaves the offset the bounds MODEL.md gives it.
    start_lo[kn.Q_PHI] = start_hi[kn.Q_PHI] = 0.0
    durations = spec.durations
    phases = [
        OcpPhase(PHASE_NAMES[0], flight, Nd, durations[0], lo, hi, start_lo, start_hi,
                 path=limit_rows("flight", None) + bounds_on_steps("flight")
                 + [clearance(PHASE_NAMES[0], range(Nd))],
                 lagrange=lagrange, guard=Guard(kn.touchdown_guard, -1, name="touchdown"),
                 jump=Jump(kn.impact_jump, name="impact"), state_scale=scale,
                 grid=spec.grid(0)),
        OcpPhase(PHASE_NAMES[1], stance, Ns, durations[1], lo, hi, path=stance_path,
                 lagrange=lagrange, guard=Guard(kn.liftoff_guard, -1, name="liftoff"),
                 entry_data=contact_at_entry, state_scale=scale, grid=spec.grid(1)),
        OcpPhase(PHASE_NAMES[2], flight, Na, durations[2], lo, hi,
                 path=limit_rows("flight", range(1, Na)) + bounds_on_steps("flight")
                 + [clearance(PHASE_NAMES[2], range(1, Na))],
                 lagrange=lagrange, guard=Guard(apex_guard, -1, name="apex"), switching=False,
                 section=True, state_scale=scale, grid=spec.grid(2)),
    ]
    shift = np.zeros(nx)
    shift[kn.Q_X] = spec.velocity
    dlo, dhi = default_parameter_bounds(model)
    plo = np.array(spec.parameter_lower, float) if spec.parameter_lower else dlo
    phi = np.array(spec.parameter_upper, float) if spec.parameter_upper else dhi
    weight = 1.0 if spec.objective == EFFORT else 1.0 / spec.velocity
    return Ocp(
        phases, nu=model.nu, np=model.np, parameter_lower=plo, parameter_upper=phi,
        parameter_names=model.parameter_names, control_names=("F_alpha", "F_l"),
        periodic=True, periodic_shift=shift, periodic_controls=True,
        point=[PointConstraint(PHASE_NAMES[0], kn.impact_impulse, 2, node=-1, rows=[1],
                               lower=0.0, upper=INF, name="touchdown_impulse"),
               # the guard crosses zero downward (section 4: the foot descending), by a
               # margin: an optimum with electrical losses (SEA/PEA, v = 1.025) landed
               # with the foot rising after a dip below the ground between the clearance
               # samples, and held to "descending" it landed grazing, where a height
               # error of 2e-7 moved the re-simulated touchdown by 6 ms
               PointConstraint(PHASE_NAMES[0], kn.touchdown_rate, 1, node=-1, lower=-INF,
                               upper=-spec.touchdown_speed, name="touchdown_descending")],
        per_duration=True, objective_weight=weight, control_scale=np.ones(model.nu),
        parameter_scale=np.asarray(spec.parameter_scale, float), duration_scale=0.3,
        objective_scale=spec.objective_scale, name=f"{model.hip}/{model.leg} stride",
    )


def default_parameter_bounds(model: Monoped) -> tuple[np.ndarray, np.ndarray]:
    """MODEL.md's parameter bounds; a SEA joint's offset (it has none) is fixed at 0."""
    lo, hi = [], []
    actuator = {"hip": model.hip, "leg": model.leg}
    for fp in FREE_PARAMETERS:
        if fp.pea_only and actuator[fp.joint] == "SEA":
            lo.append(0.0)
            hi.append(0.0)
        else:
            lo.append(fp.lower)
            hi.append(fp.upper)
    return np.array(lo), np.array(hi)


__all__ = ["EFFORT", "OBJECTIVES", "StrideSpec", "clearance_taper",
           "default_parameter_bounds", "state_bounds", "state_scale", "stride_ocp"]

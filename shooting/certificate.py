"""The certificate of an OCP solution: re-simulated with events, not imposed.

The NLP imposes each phase switch as a constraint at the phase's last node and checks
path constraints only at nodes (and integrator steps). :func:`certify` re-runs the
solution's initial state and controls through :func:`shooting.hybrid.simulate`, where the
guards decide when each phase ends (events located on the dense output), with a tight
error-controlled integrator, and checks

* ``phase_sequence``: the phases occur in the Ocp's order and each one ends by its own
  guard (a guard that fires early, e.g. a foot grazing the ground between two nodes, ends
  its phase early and shows here, with the reason);
* ``switching_times``: each phase ends when the NLP says, within ``time_tolerance``;
* ``sections``: a phase whose guard is a ``section`` (no event of the physics) is
  simulated for the NLP's duration, and its guard's value at the end must be zero within
  ``constraint_tolerance``; crossings of the guard before the end are listed, not failed;
* ``node_states``: at every node time (relative to its phase start) the simulated state
  equals the NLP's node state within ``state_tolerance`` (in units of the state scale);
* ``path_constraints`` and ``state_bounds``: every path constraint and state bound of every
  phase holds at every step of the re-simulation, within ``constraint_tolerance`` (in
  units of the rows' scale), not only at the nodes.

A model adds its own checks (an energy balance, say) on the returned ``simulation``,
integrated with its ``quad`` kernel.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from shooting._locate import crossed
from shooting.check import HINT
from shooting.guess import Guess
from shooting.hybrid import ControlGrid, HybridSolution, control_at, simulate
from shooting.nlp import Nlp
from shooting.ocp import bound_at, row_bound
from shooting.result import Result
from shooting.transcription import MultipleShooting


@dataclass(frozen=True)
class CertificateOptions:
    """Integrator and tolerances of the re-simulation."""

    method: str = "dopri5"
    rtol: float = 1e-11
    atol: float = 1e-12
    state_tolerance: float = 1e-6
    time_tolerance: float = 1e-6
    constraint_tolerance: float = 1e-6


def _check(value: float, tolerance: float, **extra: Any) -> dict[str, Any]:
    return {"value": float(value), "tolerance": float(tolerance),
            "passed": bool(value <= tolerance), **extra}


def certify(nlp: Nlp, solution: Guess, options: CertificateOptions | None = None,
            quad: Any = None, nquad: int = 0) -> Result:
    """Re-simulate ``solution`` with events and check it (module docstring).

    Returns ``success`` (every check passed), ``checks`` {name: {value, tolerance, passed,
    ...}}, ``reasons`` (one sentence per failed check, then, once, a pointer to the
    derivative checks of :mod:`shooting.check`: a wrong hand-written Jacobian converges
    to a wrong point that only the re-simulation notices) and ``simulation`` (the
    :func:`~shooting.hybrid.simulate` result, integrating ``quad`` if given).
    """
    opt = options or CertificateOptions()
    ocp = nlp.ocp
    grid = nlp.lifted      # the phase layouts and their kernels, whichever the transcription
    p = solution.parameters
    T = solution.durations
    phases = [ph.as_hybrid() for ph in ocp.phases]
    if quad is not None:
        phases = [replace(h, system=replace(h.system, quad=quad, nquad=nquad)) for h in phases]
    grids = [ControlGrid(solution.node_times(i), solution.controls[i])
             for i in range(len(phases))]
    sim = simulate(phases, solution.states[0][0], p, controls=grids, switching="guard",
                   method=opt.method, rtol=opt.rtol, atol=opt.atol,
                   max_phase_duration=2.0 * float(T.max()) + 1.0, sensitivities=False)
    checks: dict[str, dict[str, Any]] = {}
    reasons: list[str] = []
    names = [ph.name for ph in ocp.phases]
    got = [ph.name for ph in sim.phases]
    complete = sim.success and got == names and all(
        ph.event for ph, oph in zip(sim.phases, ocp.phases, strict=False)
        if oph.guard is not None and not oph.section)
    checks["phase_sequence"] = {"value": got, "expected": names, "passed": bool(complete),
                                "message": sim.message}
    if not complete:
        reasons.append(f"the re-simulation ran {got} ({sim.message}), expected {names}")
    t_nlp = np.cumsum(T)
    t_sim = np.array([ph.t1 for ph in sim.phases])
    n = min(len(t_sim), len(t_nlp))
    dt = np.abs(t_sim[:n] - t_nlp[:n])
    # the first phase to end off time names the cause (those after it inherit its error)
    late = np.flatnonzero(dt > opt.time_tolerance)
    worst = int(late[0]) if late.size else (int(np.argmax(dt)) if n else 0)
    checks["switching_times"] = _check(dt.max(initial=0.0) if complete else np.inf,
                                       opt.time_tolerance, simulated=t_sim.tolist(),
                                       nlp=t_nlp.tolist())
    if complete and not checks["switching_times"]["passed"]:
        ph = ocp.phases[worst]
        when = "before" if t_sim[worst] < t_nlp[worst] else "after"
        guard = ph.guard.name if ph.guard is not None and ph.guard.name else "its guard"
        reasons.append(f"phase {ph.name} ended at t = {t_sim[worst]:.9g} in the "
                       f"re-simulation, {dt[worst]:.3g} {when} the NLP's {t_nlp[worst]:.9g}"
                       + (f": {guard} fired between nodes" if when == "before" else ""))
    sections = _sections(grid, solution, sim, n)
    if sections:
        worst_section = max(sections, key=lambda k: sections[k]["value"])
        checks["sections"] = _check(sections[worst_section]["value"],
                                    opt.constraint_tolerance, phase=worst_section,
                                    per_phase=sections)
        if not checks["sections"]["passed"]:
            reasons.append(f"phase {worst_section} ends {sections[worst_section]['value']:.3g}"
                           " off its section guard in the re-simulation")
    node_dev, where, phase = _node_deviation(grid, solution, sim, n)
    checks["node_states"] = _check(node_dev, opt.state_tolerance, where=where, phase=phase)
    if not checks["node_states"]["passed"]:
        reasons.append(f"the re-simulated state departs from the NLP's nodes by {node_dev:.3g}"
                       f" (state-scale units) at {where}")
    path, bounds = _constraint_violations(grid, solution, sim, n)
    worst_path = max(path.items(), key=lambda kv: kv[1][0], default=(None, (0.0, "")))
    checks["path_constraints"] = _check(worst_path[1][0], opt.constraint_tolerance,
                                        worst=worst_path[0], where=worst_path[1][1],
                                        phase=(worst_path[0] or "").split(".")[0] or None,
                                        per_constraint={k: v[0] for k, v in path.items()})
    if not checks["path_constraints"]["passed"]:
        reasons.append(f"path constraint {worst_path[0]} is violated by {worst_path[1][0]:.3g}"
                       f" at {worst_path[1][1]} between the nodes")
    checks["state_bounds"] = _check(bounds[0], opt.constraint_tolerance, where=bounds[1],
                                    phase=bounds[2])
    if not checks["state_bounds"]["passed"]:
        reasons.append(f"a state bound is violated by {bounds[0]:.3g} at {bounds[1]}")
    success = all(c["passed"] for c in checks.values())
    if reasons:
        reasons.append(HINT)
    return Result(success=success, checks=checks, reasons=reasons, simulation=sim)


def _sections(nlp: MultipleShooting, solution: Guess, sim: Result,
              n: int) -> dict[str, dict[str, Any]]:
    """Per section phase: |guard| at its end and the times its guard crossed zero in its
    direction before that (located on the dense output to a 64th of a step)."""
    out: dict[str, dict[str, Any]] = {}
    for i in range(n):
        lay = nlp.layouts[i]
        oph = lay.phase
        if not oph.section or oph.guard is None:
            continue
        ph = sim.phases[i]
        grid = ControlGrid(solution.node_times(i), solution.controls[i])

        def guard(t: np.ndarray, X: np.ndarray) -> np.ndarray:
            g, _ = nlp._points(oph.guard.kernel, 1, t, X,  # noqa: B023
                               control_at(grid, t - ph.t0, nlp.nu),  # noqa: B023
                               solution.parameters, lay.system.data, False)  # noqa: B023
            return g[:, 0]

        def crossings_in(g: np.ndarray) -> list[int]:
            d = oph.guard.direction  # noqa: B023
            return [k for k in range(len(g) - 1) if crossed(g[k], g[k + 1], d)]

        t, g = ph.t_steps, guard(ph.t_steps, ph.x_steps)
        crossings = []
        for k in crossings_in(g[:-1]):           # the last step is the section itself
            fine = np.linspace(t[k], t[k + 1], 65)
            gf = guard(fine, HybridSolution([ph])(fine))
            j = (crossings_in(gf) or [0])[0]
            crossings.append(float(fine[j] + (fine[j + 1] - fine[j]) * gf[j] /
                                   (gf[j] - gf[j + 1] or 1.0)))
        out[oph.name] = {"value": float(abs(g[-1])), "guard": oph.guard.name or "guard",
                         "earlier_crossings": crossings}
    return out


def _node_deviation(nlp: MultipleShooting, solution: Guess, sim: Result,
                    n: int) -> tuple[float, str, str | None]:
    worst, where, phase = 0.0, "", None
    if n == 0:
        return np.inf, "no phase was simulated", None
    for i in range(n):
        lay = nlp.layouts[i]
        ph = sim.phases[i]
        if ph.x_steps.shape[1] != lay.nx:
            return np.inf, f"phase {lay.phase.name}: state size differs", lay.phase.name
        dense = HybridSolution([ph])
        times = ph.t0 + solution.node_times(i)
        xs = dense(times)
        scale = row_bound(lay.phase.state_scale, lay.nx, "state_scale")
        dev = np.abs(xs - solution.states[i]) / scale
        k, j = np.unravel_index(int(np.argmax(dev)), dev.shape)
        if dev[k, j] > worst:
            worst, where = float(dev[k, j]), f"phase {lay.phase.name}, node {k}, state {j}"
            phase = lay.phase.name
    return worst, where, phase


def _constraint_violations(nlp: MultipleShooting, solution: Guess, sim: Result,
                           n: int) -> tuple[dict[str, tuple[float, str]],
                                            tuple[float, str, str | None]]:
    path: dict[str, tuple[float, str]] = {}
    bound_worst, bound_where, bound_phase = 0.0, "", None
    p = solution.parameters
    for i in range(n):
        lay = nlp.layouts[i]
        oph = lay.phase
        ph = sim.phases[i]
        t, X = ph.t_steps, ph.x_steps
        dur = max(ph.t1 - ph.t0, 1e-300)
        tau = np.clip((t - ph.t0) / dur, 0.0, 1.0)
        grid = ControlGrid(solution.node_times(i), solution.controls[i])
        U = control_at(grid, t - ph.t0, nlp.nu)
        lo = row_bound(oph.state_lower, lay.nx, "state_lower")
        hi = row_bound(oph.state_upper, lay.nx, "state_upper")
        viol = np.maximum(np.maximum(lo - X, X - hi), 0.0) / row_bound(oph.state_scale,
                                                                        lay.nx, "state_scale")
        if viol.size and viol.max() > bound_worst:
            k, j = np.unravel_index(int(np.argmax(viol)), viol.shape)
            bound_worst = float(viol[k, j])
            bound_where = f"phase {oph.name}, t = {t[k]:.6g}, state {j}"
            bound_phase = oph.name
        for c in oph.path:
            out, _ = nlp._points(c.kernel, c.n_out, t, X, U, p, lay.system.data, False)
            g = out[:, c.rows]
            glo = np.array([bound_at(c.lower, tt, c.m, c.name) for tt in tau])
            ghi = np.array([bound_at(c.upper, tt, c.m, c.name) for tt in tau])
            v = np.maximum(np.maximum(glo - g, g - ghi), 0.0) / row_bound(c.scale, c.m, c.name)
            k, j = np.unravel_index(int(np.argmax(v)), v.shape)
            name = f"{oph.name}.{c.names()[j]}"
            prev = path.get(name, (0.0, ""))
            if v[k, j] >= prev[0]:
                path[name] = (float(v[k, j]), f"phase {oph.name}, t = {t[k]:.6g} (tau = "
                              f"{tau[k]:.4f})")
    return path, (bound_worst, bound_where, bound_phase)


__all__ = ["CertificateOptions", "certify"]

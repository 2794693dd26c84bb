"""Ours against the CasADi peer, side by side in one process, from the same initial guess.

    python benchmarks/casadi_baseline.py [--hip PEA --leg SEA --cost positive_motor_work
                                          --velocity 1.025] [--peer-hessian exact]
                                         [--json PATH]

The default problem on the default grid (8/12/8), ours not refined (the peer has no grid
refinement: both solve the same grid). The initial guess is the project's built-in hop
(the first of `solver.starts`), handed to both:

* ours: `monoped.solve.solve_stride` with that one start (its homotopy, accuracy control,
  certificate), as `monoped-opt run` would;
* the peer (`benchmarks/casadi_stride.py`, CasADi direct collocation, Legendre degree 3,
  Ipopt with the same tolerance): its staged homotopy (fixed-parameter effort, free
  effort, the cost) from the same guess.

Printed and written (--json): ``ours_wall_s``, ``casadi_wall_s``, ``ratio`` (ours /
CasADi), the same per iteration, ``ours_cot`` (exact, re-simulated), ``casadi_cot`` (its
transcription's exact quadrature), both statuses and iterations. CasADi is the optional
`benchmark` extra.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import sys
import time
from typing import Any

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

import casadi_stride as peer  # noqa: E402

from monoped.config import config_from_dict  # noqa: E402
from monoped.guess import hop_guess  # noqa: E402
from monoped.parameters import FREE_PARAMETER_NAMES  # noqa: E402
from monoped.solve import base_spec, build_model, solve_stride, start_knobs  # noqa: E402
from monoped.stride import PHASE_NAMES  # noqa: E402


def plain_guess(config: Any) -> dict[str, Any]:
    """The built-in hop of the first start, in the peer's plain-data guess format."""
    model = build_model(config)
    spec = base_spec(config, model)
    g = hop_guess(model, spec.velocity, spec.intervals,
                  start_knobs(config.solver.starts[0], model, config))
    d = g.to_dict(PHASE_NAMES)
    d["parameters"] = dict(zip(FREE_PARAMETER_NAMES, d["parameters"], strict=True))
    return d


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--hip", default="PEA")
    ap.add_argument("--leg", default="SEA")
    ap.add_argument("--cost", default="positive_motor_work")
    ap.add_argument("--velocity", type=float, default=1.025)
    ap.add_argument("--peer-hessian", default="exact", choices=("exact", "limited-memory"))
    ap.add_argument("--json", type=pathlib.Path, default=None)
    a = ap.parse_args()
    base = config_from_dict({"model": {"hip": a.hip, "leg": a.leg},
                             "problem": {"cost": a.cost, "velocity": a.velocity,
                                         "discretization": {"tolerance": None}}})
    config = dataclasses.replace(base, solver=dataclasses.replace(
        base.solver, starts=base.solver.starts[:1]))
    guess = plain_guess(config)
    iv = config.problem.intervals
    out: dict[str, Any] = {"problem": {"hip": a.hip, "leg": a.leg, "cost": a.cost,
                                       "velocity": a.velocity,
                                       "intervals": [iv.descent, iv.stance, iv.ascent]}}

    t = time.perf_counter()
    best, _ = solve_stride(config)
    out["ours_wall_s"] = time.perf_counter() - t
    rep = best.report
    out.update(ours_cot=rep["cot"], ours_status=rep["status"],
               ours_certified=rep["certified"], ours_iterations=rep["iterations"],
               ours_parameters=rep["parameters"])
    print(f"ours:   {out['ours_wall_s']:7.1f} s, {rep['status']}, certified "
          f"{rep['certified']}, COT {rep['cot']:.6g}, {rep['iterations']} iterations")

    t = time.perf_counter()
    stages = peer.staged_solve(a.hip, a.leg, a.cost, a.velocity, guess,
                               {"hessian_approximation": a.peer_hessian,
                                "tol": config.solver.tolerance,
                                "max_iter": config.solver.max_iterations * 4},
                               intervals=(iv.descent, iv.stance, iv.ascent))
    out["casadi_wall_s"] = time.perf_counter() - t
    last = stages[-1]
    out.update(casadi_status=last["status"], casadi_success=bool(last["success"]),
               casadi_stage=last["stage"],
               casadi_cot=float(last["costs"][a.cost]) if last["success"] else None,
               casadi_iterations=int(sum(s["iterations"] for s in stages)),
               casadi_parameters=last["parameters"])
    print(f"CasADi: {out['casadi_wall_s']:7.1f} s, {last['status']} (stage {last['stage']}), "
          f"COT {out['casadi_cot']}, {out['casadi_iterations']} iterations")
    out["ratio"] = out["ours_wall_s"] / out["casadi_wall_s"]
    out["ours_per_iteration_ms"] = 1e3 * out["ours_wall_s"] / max(1, out["ours_iterations"])
    out["casadi_per_iteration_ms"] = 1e3 * out["casadi_wall_s"] / max(
        1, out["casadi_iterations"])
    out["per_iteration_ratio"] = out["ours_per_iteration_ms"] / out["casadi_per_iteration_ms"]
    if out["casadi_cot"] and rep["cot"] == rep["cot"]:
        out["cot_difference"] = rep["cot"] / out["casadi_cot"] - 1.0
    print(f"ratio ours / CasADi {out['ratio']:.3f}; COT difference "
          f"{100 * out.get('cot_difference', float('nan')):+.2f} %")
    if a.json:
        a.json.write_text(json.dumps(out, indent=1, default=float))


if __name__ == "__main__":
    main()

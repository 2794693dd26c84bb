"""Solver timing on the default problem (PEA hip, SEA leg, positive motor work, v = 1.025).

    python benchmarks/solve.py [--starts 1] [--skip-hessian] [--skip-warm]
                               [--transcription lifted|condensed] [--json PATH]

* cold: `solve_stride` from the built-in guess (the first ``--starts`` starts), wall time
  split into kernel loading (first evaluations), evaluation (functions, derivatives,
  Hessians) and Ipopt's own time, iterations, time per iteration, per stage; then the
  optimum's NLP evaluated afresh (functions and derivatives, and the exact Hessian) at a
  few points around it, seconds per evaluation (``--transcription``: the
  ``problem.transcription`` of the solve, to compare lifted and condensed);
* warm: from that optimum, a 0.1 speed step (v = 1.125) warm-started with its primal and
  dual solution (one stage, Ipopt's warm-start options, mu_init `solver.warm_start_mu`);
* Hessian (unless ``--skip-hessian``: limited-memory can take 3000 iterations, 20 min): the
  last stage re-solved from the previous stage's solution with the block-wise exact
  Hessian and with Ipopt's limited-memory quasi-Newton (same NLP, same start).

Numbers go to stdout (and to --json); run it on a quiet machine, twice (the first run of
a fresh checkout also compiles).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from monoped.config import config_from_dict
from monoped.homotopy import run_homotopy
from monoped.solve import (
    base_spec,
    build_model,
    shooting_options,
    solve_stride,
    solver_options,
    stages_of,
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--starts", type=int, default=1)
    ap.add_argument("--skip-hessian", action="store_true")
    ap.add_argument("--skip-warm", action="store_true")
    ap.add_argument("--transcription", choices=("lifted", "condensed"), default="lifted")
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args()
    base = config_from_dict({"problem": {"transcription": a.transcription}})
    config = dataclasses.replace(base, solver=dataclasses.replace(
        base.solver, starts=base.solver.starts[:a.starts]))
    out: dict = {"transcription": a.transcription}

    t = time.perf_counter()
    best, _ = solve_stride(config)
    cold = time.perf_counter() - t
    rep = best.report
    its = rep["iterations"]
    out["cold"] = {"wall_s": cold, "iterations": its, "per_iteration_ms": 1e3 * cold / its,
                   "timing": rep["timing"], "cot": rep["cot"], "certified": rep["certified"],
                   "stages": [{k: s[k] for k in ("name", "iterations", "seconds", "n_steps")}
                              for s in rep["stages"]]}
    print(f"cold solve: {cold:.1f} s, {its} iterations ({1e3 * cold / its:.0f} ms each), "
          f"COT {rep['cot']:.6g}, certified {rep['certified']}")
    for key in ("compile", "evaluation", "ipopt"):
        print(f"  {key:<11} {rep['timing'][key]:6.1f} s")
    for s in rep["stages"]:
        print(f"  stage {s['name']:<10} {s['iterations']:5d} it {s['seconds']:6.2f} s "
              f"steps {s['n_steps']}")

    out["evaluation"] = both_transcriptions(best.homotopy.nlp, best.homotopy.result.w)
    for name, cost in out["evaluation"].items():
        print(f"  {name:<9} at the optimum: n = {cost['n']}, m = {cost['m']}, per evaluation "
              f"(functions and derivatives) {1e3 * cost['evaluation_s']:.1f} ms, per exact "
              f"Hessian {1e3 * cost['hessian_s']:.1f} ms")
    if a.skip_warm:
        if a.json:
            a.json.write_text(json.dumps(out, indent=1))
        return

    sol = best.homotopy.result.solution
    warm_doc = {"solution": sol.to_dict(("descent", "stance", "ascent")),
                "n_steps": rep["n_steps"], "velocity": 1.025, "source": "cold solve"}
    faster = dataclasses.replace(config, problem=dataclasses.replace(config.problem,
                                                                     velocity=1.125))
    t = time.perf_counter()
    wbest, _ = solve_stride(faster, warm_doc)
    warm = time.perf_counter() - t
    out["warm_step"] = {"wall_s": warm, "iterations": wbest.report["iterations"],
                        "cot": wbest.report["cot"], "certified": wbest.report["certified"]}
    print(f"warm 0.1 step (v = 1.125): {warm:.1f} s, {wbest.report['iterations']} "
          f"iterations, COT {wbest.report['cot']:.6g}, certified {wbest.report['certified']}")

    if not a.skip_hessian:
        out["hessian"] = hessian_comparison(config, best, rep)
    if a.json:
        a.json.write_text(json.dumps(out, indent=1))


def both_transcriptions(nlp: Any, w: np.ndarray) -> dict:
    """:func:`evaluation_cost` of the solved NLP and of the other transcription of its
    Ocp at the same point."""
    from shooting.condensing import transcribe

    other = transcribe(nlp.ocp, dataclasses.replace(
        nlp.options, transcription="lifted" if nlp.options.transcription == "condensed"
        else "condensed"))
    lifted, condensed = (nlp, other) if other.options.transcription == "condensed" else \
        (other, nlp)
    w_lifted = w if nlp is lifted else condensed.lifted_point(w)
    return {"lifted": evaluation_cost(lifted, w_lifted),
            "condensed": evaluation_cost(condensed, w_lifted[condensed.keep])}


def evaluation_cost(nlp: Any, w: np.ndarray, points: int = 8) -> dict:
    """Seconds per evaluation with derivatives, and per exact Hessian, of ``nlp`` at
    ``points`` points around ``w`` (each new, so no cached evaluation is reused)."""
    rng = np.random.default_rng(0)
    ws = [nlp.clip_to_bounds(w + 1e-6 * rng.normal(size=w.size) / nlp.x_scaling)
          for _ in range(points)]
    hess = nlp.exact_hessian()
    lam = np.zeros(nlp.m)
    t_eval = t_hess = 0.0
    for z in ws:
        t0 = time.perf_counter()
        nlp.evaluate(z, True)
        t1 = time.perf_counter()
        hess.values(z, lam, 1.0)            # on the evaluation just cached, as Ipopt asks
        t_eval += t1 - t0
        t_hess += time.perf_counter() - t1
    return {"points": points, "n": nlp.n, "m": nlp.m, "evaluation_s": t_eval / points,
            "hessian_s": t_hess / points}


def hessian_comparison(config: Any, best: Any, rep: dict) -> dict:
    """The last stage from the previous stage's solution, once per Hessian."""
    model = build_model(config)
    spec = base_spec(config, model)
    stages = stages_of(config)
    pre = run_homotopy(model, spec, best.homotopy.result.solution, stages[-2:-1],
                       solver_options(config), shooting_options(config, tuple(rep["n_steps"])))
    out = {}
    for hess in ("exact", "limited-memory"):
        opts = dataclasses.replace(solver_options(config), hessian_approximation=hess,
                                   max_iterations=3000)
        start = pre.result.solution.copy()
        start.multipliers = None
        t = time.perf_counter()
        # one solve per Hessian: the last stage without its warm/afresh pair
        h = run_homotopy(model, spec, start, [dataclasses.replace(stages[-1], restart=False)],
                         opts,
                         shooting_options(config, tuple(rep["n_steps"])), max_resolves=0)
        dt = time.perf_counter() - t
        r = h.result
        out[hess] = {"status": r.status_name, "iterations": r.iterations, "wall_s": dt,
                     "objective": r.objective,
                     "ms_per_iteration": 1e3 * dt / max(r.iterations, 1)}
        print(f"last stage, {hess:<14}: {r.status_name}, {r.iterations} iterations, "
              f"{dt:.2f} s ({1e3 * dt / max(r.iterations, 1):.0f} ms each), "
              f"objective {r.objective:.8g}")
    return out


if __name__ == "__main__":
    main()

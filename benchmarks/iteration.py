"""What one Ipopt iteration costs, by part, on the default problem's optimum (issue 30).

    python benchmarks/iteration.py [--result RUN/result.json] [--repeat 20]
                                   [--baseline CHECKOUT] [--rounds 2] [--json PATH]

At a certified optimum (``--result``: a run's result.json; default: the default problem
solved here from its first start, on the starting grid), the NLP of its last stage is
built and each part of an iteration timed on its own, ``--repeat`` times (median):

* ``integration``: the phases integrated without sensitivities (the functions only);
* ``evaluation``: the functions with their derivatives (integration with sensitivities,
  the constraint kernels, the Jacobian's values written into its pattern);
* ``hessian``: the exact Hessian of the Lagrangian, with ``hessian_intervals`` (the
  shooting intervals' blocks) and ``hessian_nodes`` (the node kernels' blocks) apart;
* ``ipopt``: Ipopt's own time per iteration (a 10-iteration solve from the optimum's
  neighbourhood, minus its callbacks).

The script reads only what every version of the project has had (``nlp.evaluate``,
``BlockHessian.values``, ``shooting.solve.solve``), so ``--baseline CHECKOUT`` times
another checkout of the project (e.g. a ``git worktree`` of an older commit) side by side
with this one: both in turn, ``--rounds`` times, on the same optimum, and the ratios
(this one / the baseline) of the medians.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np


def _median(fn: Any, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def side_by_side(a: argparse.Namespace) -> dict[str, Any]:
    """This checkout and ``a.baseline`` in turn on one optimum (module docstring)."""
    import os
    import subprocess
    import sys
    import tempfile

    here = Path(__file__).resolve()
    runs: dict[str, list[dict[str, Any]]] = {"current": [], "baseline": []}
    with tempfile.TemporaryDirectory() as tmp:
        result = a.result
        if result is None:
            result = Path(tmp) / "result.json"
            subprocess.run([sys.executable, str(here), "--solve-to", str(result)], check=True)
        doc = json.loads(Path(result).read_text())
        # a baseline older than problem.discretization would refuse the key
        doc["config"]["problem"].pop("discretization", None)
        start = Path(tmp) / "start.json"
        start.write_text(json.dumps(doc))
        for _ in range(a.rounds):
            for name, root in (("current", here.parents[1]), ("baseline", a.baseline)):
                out = Path(tmp) / f"{name}.json"
                env = dict(os.environ, PYTHONPATH=str(Path(root).resolve()))
                threads = a.threads if name == "current" else a.baseline_threads
                subprocess.run([sys.executable, str(here),
                                "--result", str(start), "--repeat", str(a.repeat),
                                "--json", str(out),
                                *([] if threads is None else ["--threads", str(threads)])],
                               cwd=root, env=env, check=True)
                runs[name].append(json.loads(out.read_text()))
    med = {name: {k: statistics.median(r[k] for r in rs) for k in rs[0]
                  if isinstance(rs[0][k], float)} for name, rs in runs.items()}
    return {"rounds": runs, "current": med["current"], "baseline": med["baseline"],
            "ratio": {k: med["current"][k] / med["baseline"][k] for k in med["current"]
                      if med["baseline"].get(k)},
            "baseline_checkout": str(a.baseline)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--result", type=Path, default=None)
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--baseline", type=Path, default=None)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--solve-to", type=Path, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--json", type=Path, default=None)
    # solver.threads of this checkout's and of the baseline's runs (unset: the config's;
    # --baseline . --threads 2 --baseline-threads 1 times the threads side by side)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--baseline-threads", type=int, default=None)
    a = ap.parse_args()
    if a.baseline is not None:
        out = side_by_side(a)
        for k, v in out["ratio"].items():
            print(f"{k:26s} {out['current'][k]:9.4g} {out['baseline'][k]:9.4g}  ratio {v:.3g}")
        if a.json:
            a.json.write_text(json.dumps(out, indent=1))
        return

    from monoped import solve as ms
    from monoped.config import config_from_dict
    from monoped.homotopy import stage_spec
    from monoped.ocp import stride_ocp
    from monoped.stride import PHASE_NAMES
    from shooting.condensing import transcribe
    from shooting.guess import Guess
    from shooting.hessian import BlockHessian
    from shooting.solve import solve

    if a.result is None:
        # the default problem on its starting grid, from its first start
        config = config_from_dict({"problem": {"discretization": {"tolerance": None}}})
        config = dataclasses.replace(config, solver=dataclasses.replace(
            config.solver, starts=config.solver.starts[:1]))
        best, _ = ms.solve_stride(config)
        from monoped.config import config_to_dict

        doc = {"solution": best.homotopy.result.solution.to_dict(PHASE_NAMES),
               "n_steps": best.report["n_steps"],
               "constraint_samples": best.report["constraint_samples"],
               "config": config_to_dict(config)}
        if a.solve_to is not None:
            a.solve_to.write_text(json.dumps(doc))
            return
        raw = {k: doc["config"][k] for k in ("model", "problem")}
    else:
        doc = json.loads(a.result.read_text())
        # the problem alone (other sections differ between versions)
        raw = {k: doc["config"][k] for k in ("model", "problem") if k in doc["config"]}
    config = config_from_dict(raw) if raw else config_from_dict({})
    if a.threads is not None:
        config = dataclasses.replace(config, solver=dataclasses.replace(
            config.solver, threads=a.threads))
    model = ms.build_model(config)
    sol = Guess.from_dict(doc["solution"], PHASE_NAMES)
    spec = stage_spec(ms.base_spec(config, model), ms.stages_of(config)[-1], sol)
    samples = doc["constraint_samples"] or {}

    def counts(x: Any) -> Any:
        return x if x is None or isinstance(x, int) else tuple(counts(v) for v in x)

    shoot = dataclasses.replace(ms.shooting_options(config), n_steps=counts(doc["n_steps"]),
                                path_samples=counts(samples.get("per_interval")),
                                path_stride=samples.get("stride"))
    nlp = transcribe(stride_ocp(model, spec), shoot)
    w = nlp.pack(sol)
    lam = sol.multipliers.constraints
    hess = BlockHessian(nlp)
    rng = np.random.default_rng(0)
    jitter = [w + 1e-9 * rng.standard_normal(w.shape) * (1.0 / nlp.x_scaling)
              for _ in range(a.repeat + 2)]
    it = iter(jitter)
    nlp.evaluate(next(it), True)                  # compile or load, once
    hess.values(w, lam, 1.0)
    out: dict[str, Any] = {"intervals": [lay.N for lay in nlp.layouts],
                           "steps": [int(np.sum(lay.steps)) for lay in nlp.layouts],
                           "n": nlp.n, "m": nlp.m, "jacobian_nnz": nlp.nnz,
                           "hessian_nnz": int(hess.nnz)}
    out["integration_ms"] = 1e3 * _median(lambda: nlp.evaluate(next(it), False), a.repeat)
    it = iter(jitter)
    out["evaluation_ms"] = 1e3 * _median(lambda: nlp.evaluate(next(it), True), a.repeat)
    out["hessian_ms"] = 1e3 * _median(lambda: hess.values(w, lam, 1.0), a.repeat)
    out["hessian_intervals_ms"] = 1e3 * _median(
        lambda: [hess._interval_blocks(lay, w, lam, 1.0) for lay in nlp.layouts], a.repeat)
    out["hessian_nodes_ms"] = 1e3 * _median(
        lambda: [hess._node_blocks(item, w, lam, 1.0) for item in hess._node_items],
        a.repeat)
    opts = ms.solver_options(config)
    start = Guess.from_dict(doc["solution"], PHASE_NAMES)
    start.multipliers = None
    start.layout = ""
    perturbed = start.with_parameters(start.parameters * 1.01)
    opts = dataclasses.replace(opts, max_iterations=10)
    res = solve(nlp, perturbed, opts)
    t = res.timing
    out["ipopt_iterations"] = int(res.iterations)
    out["ipopt_ms_per_iteration"] = 1e3 * t["ipopt"] / max(res.iterations, 1)
    out["total_ms_per_iteration"] = 1e3 * (t["total"] - t["first_evaluation"]) / max(
        res.iterations, 1)
    for k, v in out.items():
        print(f"{k:26s} {v:.4g}" if isinstance(v, float) else f"{k:26s} {v}")
    if a.json:
        a.json.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

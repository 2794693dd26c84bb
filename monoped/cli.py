"""The `monoped-opt` command line: wires a YAML configuration to the model and the solver.

Exit status: 0 success (for `run`: a certified optimum), 2 user error (bad configuration
or arguments, reported in one line without a traceback), 4 `run` ended without a
certified optimum, or `study` with some problem without one (results are written all the
same, with the reasons).
"""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from monoped import signals
from monoped.config import Config, ConfigError, config_to_dict, load_config
from monoped.parameters import active_free_parameters

EXIT_USAGE = 2
EXIT_NOT_CERTIFIED = 4


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="monoped-opt",
        description="Optimize the motion and morphology of a 2D hopping monoped "
        "(multiple shooting + Ipopt).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    run = sub.add_parser("run", help="solve the one-stride optimal-control problem of a config")
    run.add_argument("config", type=Path, help="YAML configuration file")
    run.add_argument("--out", type=Path, default=None,
                     help="output folder (default: output.directory of the config)")
    run.add_argument("--warm-start", type=Path, default=None, metavar="RESULT",
                     help="start from a result.json (or its folder): primal and dual")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="override one config key, e.g. problem.velocity=0.825 "
                     "(validated like the file; repeatable)")
    study = sub.add_parser("study", help="solve the study (configurations x costs x velocities)")
    study.add_argument("config", type=Path, help="YAML configuration file")
    study.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                       help="override one config key (as for run)")
    plot = sub.add_parser("plot", help="plot the results of a run or a study")
    plot.add_argument("results", type=Path, help="results folder (a run's or a study's)")
    compare = sub.add_parser("compare", help="the paper's comparison table and claims for a "
                             "study and its variants")
    compare.add_argument("results", type=Path, nargs="+",
                         help="study folder, then its variants' folders (monoped.claims)")
    return parser


def describe_problem(config: Config) -> str:
    """A human-readable summary of the optimal-control problem a config defines."""
    from monoped import Monoped

    m, p = config.model, config.problem
    model = Monoped(hip=m.hip, leg=m.leg, damping=m.damping, **m.parameters)
    lines = [
        f"config        {config.source}",
        f"monoped       {m.hip} hip / {m.leg} leg, q = [{', '.join(model.coordinates)}]",
        f"cost          {p.cost} (cost of transport), velocity v = {p.velocity}",
        "phases        descent flight -> stance -> ascent flight, intervals "
        f"{p.intervals.descent}/{p.intervals.stance}/{p.intervals.ascent}",
        f"integrator    {p.integrator.scheme}",
        "free parameters:",
    ]
    from monoped.solve import base_spec

    spec = base_spec(config, model)
    for fp in active_free_parameters(m.hip, m.leg):
        i = model.parameter_names.index(fp.name)
        lower, upper = spec.parameter_lower[i], spec.parameter_upper[i]
        if lower == upper:
            lines.append(f"  {fp.name:<12} fixed at {lower:g}")
        else:
            lines.append(f"  {fp.name:<12} in [{lower:g}, {upper:g}]")
    c = p.constraints
    switches = [k for k in ("leg_length", "motor_position", "motor_force", "motor_velocity",
                            "friction_cone") if getattr(c, k)]
    lines.append(f"constraints   {', '.join(switches)}; swing clearance {c.swing_clearance}")
    s = config.solver
    n_fallback = sum(st.fallback for st in s.starts)
    fallbacks = f" ({n_fallback} fallback)" if n_fallback else ""
    lines.append(f"solver        Ipopt, tol {s.tolerance:g}, max_iter {s.max_iterations} per "
                 f"stage, hessian {s.hessian_approximation}; {len(s.starts)} start(s)"
                 f"{fallbacks} x {len(s.homotopy)} homotopy stages")
    return "\n".join(lines)


RUN_FILES = ("config.resolved.yaml", "trajectory.npz", "result.json")


def _run(args: argparse.Namespace) -> int:
    from monoped import outdir
    from monoped.solve import solve_stride, write_result
    from monoped.warmstart import load_warm_start

    config = load_config(args.config, overrides=args.set)
    key = "--out" if args.out is not None else f"output.directory of {config.source}"
    out = args.out if args.out is not None else Path(config.output.directory)
    outdir.check_folder(out, key, RUN_FILES)
    notes: list[str] = []
    warm = None if args.warm_start is None else \
        load_warm_start(args.warm_start, config, notes.append)
    with outdir.claim(out, key):
        print(describe_problem(config))
        for note in notes:
            print(note)
        best, candidates = solve_stride(config, warm, log=lambda m: print(m, flush=True))
        if signals.received() is not None:       # a solve stopped by it, nothing raised
            raise signals.Interrupted(signals.received())
        resolved = config_to_dict(config)
        extra = {"sensitivities": _sensitivities(config, best)} if best.certified else None
        write_result(out, best, candidates, resolved, extra=extra,
                     files={"config.resolved.yaml": yaml.safe_dump(resolved, sort_keys=False)})
    print(summary(best.report))
    written = [p for p in (out / "result.json", out / "trajectory.npz") if p.exists()]
    print("written: " + ", ".join(map(str, written)))
    return 0 if best.certified else EXIT_NOT_CERTIFIED


def _grid_line(report: dict) -> str:
    """The intervals per phase and how far the COT is from its continuous-time value."""
    grid = "/".join(str(n) for n in report["intervals"].values())
    err = report.get("discretization_error")
    rec = report.get("discretization")
    if rec is None:
        return f"{grid} intervals (not refined: no estimate of the COT's grid error)"
    rounds = sum(1 for r in rec["rounds"][1:])
    verdict = "within the tolerance" if rec["converged"] else f"NOT converged: {rec['reason']}"
    shown = "unknown" if err is None else f"{err:.2g}"
    return (f"{grid} intervals after {rounds} refinement round(s); COT within {shown} "
            f"(relative) of the continuous-time optimum, {verdict}")


def _sensitivities(config: Config, best: Any) -> dict[str, Any]:
    """The certified optimum's dCOT*/dv and dCOT*/dtheta (as a study's points have them),
    with one line said about them."""
    from monoped.point_sensitivities import optimum_sensitivities

    sens, _ = optimum_sensitivities(config, best)
    if "error" in sens:
        print(f"sensitivities  not computed: {sens['error']}", flush=True)
    else:
        rates = sorted(sens["parameters"].items(), key=lambda kv: -abs(kv[1]))[:3]
        print(f"sensitivities dCOT*/dv {sens['velocity']:.4g}; largest dCOT*/dtheta: "
              + ", ".join(f"{k} {v:.3g}" for k, v in rates), flush=True)
    return sens


def summary(report: dict) -> str:
    """The few lines a run ends with: status, COT, morphology, iterations, times."""
    t = report["timing"]
    cert = report["certificate"]
    lines = [
        f"status        {report['status']}, "
        + ("certified" if report["certified"] else "NOT certified"),
        f"COT           {report['cot']:.6g} ({report['cost']}, exact on the re-simulation;"
        f" solver's smoothed {report['cot_smoothed']})",
        "parameters    " + ", ".join(f"{k} {v:.5g}" for k, v in report["parameters"].items()),
        "grid          " + _grid_line(report),
        f"apex height   {report['apex_height']:.5g}, durations "
        + ", ".join(f"{k} {v:.4g}" for k, v in report["phase_durations"].items()),
        f"iterations    {report['iterations']} over {len(report['stages'])} stages",
        f"time          {t['total']:.1f} s (compile/load {t['compile']:.1f}, evaluation "
        f"{t['evaluation']:.1f}, Ipopt {t['ipopt']:.1f})",
        f"checks        energy balance {report['energy_balance_residual']:.2g}, "
        f"re-simulation {report['resimulation_max_error']:.2g}, contact drift "
        f"{report['contact_drift']:.2g}, peak |lambda_x|/lambda_y "
        f"{report['peak_friction_ratio']:.3g}",
    ]
    for reason in cert["reasons"]:
        lines.append(f"  failed: {reason}")
    return "\n".join(lines)


def _study(args: argparse.Namespace) -> int:
    from monoped.study import check_basin_from, run_study
    from monoped.variants import study_configs

    config = load_config(args.config, overrides=args.set)
    runs = study_configs(config)
    if config.study.variants_only and not Path(config.study.output).is_dir():
        raise ConfigError(config.source, "study.variants_only", "study.output to be the "
                          "folder of a study made before (its variants start from it)",
                          config.study.output)
    for i, (name, cfg) in enumerate(runs):     # before the first solve, not hours into it
        check_basin_from(cfg, made=[c.study.output for _, c in runs[:i]],
                         key="study.basin_from" if name is None
                         else f"study.variants.{name}.study.basin_from")
    status = 0
    for name, cfg in runs:                     # the base study, then each study.variants
        if name is not None:
            print(f"variant {name}: {cfg.study.output}", flush=True)
        summary = run_study(cfg, progress=lambda m: print(m, flush=True))
        if summary["certified"] != summary["problems"]:
            status = EXIT_NOT_CERTIFIED
    return status


def check_index(folder: Path) -> None:
    """A `ConfigError` unless ``folder/index.csv`` is a study's index: UTF-8, its header,
    at least one row, no row cut short, each velocity a number."""
    import csv

    from monoped.study import INDEX_FIELDS

    path = folder / "index.csv"
    try:
        text = path.read_bytes().decode("utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(str(path), None, "a readable study index (UTF-8 CSV)",
                          f"<{getattr(err, 'strerror', None) or err}>") from None
    reader = csv.DictReader(text.splitlines())
    missing = [f for f in ("configuration", "cost", "velocity", "certified")
               if f not in (reader.fieldnames or [])]
    if missing:
        raise ConfigError(str(path), "header", "the columns " + ", ".join(INDEX_FIELDS[:5]) +
                          ", ...", "<an empty file>" if not text else f"<no {missing[0]}>")
    rows = 0
    for row in reader:
        rows += 1
        short = [k for k, v in row.items() if v is None]
        try:
            float(row["velocity"] or "")
        except ValueError:
            short = short or ["velocity"]
        if short:
            raise ConfigError(str(path), f"line {reader.line_num}", "a full row of "
                              f"{len(reader.fieldnames)} columns (a truncated file?)",
                              f"<no {short[0]}>")
    if rows == 0:
        raise ConfigError(str(path), None, "at least one row under the header", "<none>")


def check_run_folder(folder: Path) -> None:
    """A `ConfigError` unless ``folder`` holds a readable result.json and trajectory.npz."""
    import json
    import zipfile

    import numpy as np

    path = folder / "result.json"
    try:
        doc = json.loads(path.read_bytes().decode("utf-8"))
    except (OSError, ValueError) as err:
        raise ConfigError(str(path), None, "a result.json of monoped-opt run",
                          f"<{getattr(err, 'strerror', None) or err}>") from None
    if not isinstance(doc, dict):
        raise ConfigError(str(path), None, "a result.json (a JSON object)", doc)
    path = folder / "trajectory.npz"
    try:
        with np.load(path) as npz:
            for name in ("t", "x", "u", "phase"):
                npz[name]
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as err:
        raise ConfigError(str(path), None, "a trajectory.npz of monoped-opt run (t, x, u, "
                          "phase)", f"<{type(err).__name__}: {err}>") from None


def _plot(args: argparse.Namespace) -> int:
    from monoped.figures import run_figures, study_figures

    folder = args.results
    if (folder / "index.csv").exists():
        check_index(folder)
        paths = study_figures(folder)
    elif (folder / "result.json").exists() or (folder / "trajectory.npz").exists():
        check_run_folder(folder)
        paths = run_figures(folder)
    elif (folder / "motion.json").exists():       # a committed study point
        paths = run_figures(folder)
    else:
        print(f"monoped-opt: error: {folder}: expected a study folder (index.csv), a run "
              "folder (result.json, trajectory.npz) or a study point (motion.json)",
              file=sys.stderr)
        return EXIT_USAGE
    for p in paths:
        print(f"written: {p}")
    return 0


def _compare(args: argparse.Namespace) -> int:
    from monoped.figures import comparison
    from monoped.solve import write_text_atomic

    missing = [f for f in args.results if not (f / "index.csv").exists()]
    folder = missing[0] if missing else args.results[0]   # the first without an index
    if not (folder / "index.csv").exists():
        print(f"monoped-opt: error: {folder}: expected a study folder (index.csv)",
              file=sys.stderr)
        return EXIT_USAGE
    for study in args.results:          # every folder whole before anything is written
        check_index(study)
    text = comparison(folder)
    write_text_atomic(folder / "comparison.md", text + "\n")
    print(text)
    print(f"written: {folder / 'comparison.md'}")
    from monoped.claims import compare_claims

    section, written = compare_claims(args.results)
    print(section)
    for path in written:
        print(f"written: {path}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    handler = {"run": _run, "study": _study, "plot": _plot, "compare": _compare}[args.command]
    signals.install()
    try:
        return handler(args)
    except ConfigError as err:
        print(f"monoped-opt: error: {err}", file=sys.stderr)
        return EXIT_USAGE
    except Exception:
        signum = signals.received()
        if signum is None:
            raise
        # an interrupt, possibly re-raised as another exception by the code it hit
        kept = {"run": "the output folder is as it was before the run",
                "study": "the points finished so far are kept"}.get(args.command, "")
        print(f"monoped-opt: {args.command} interrupted by {signal.Signals(signum).name}; "
              f"{kept or 'nothing written'}", file=sys.stderr)
        return signals.exit_status(signum)


if __name__ == "__main__":
    sys.exit(main())

"""The `monoped-opt` command line: wires a YAML configuration to the model and the solver.

Exit status (README, "Exit status"): 0 success (for `run`: a certified optimum), 1 a
worker process of a study died (the points written are kept, the same command
resumes), 2 user error (bad configuration, arguments or input files, reported in one line
without a traceback, nothing written), 4 `run` ended without a certified optimum, or
`study` with some problem without one (results are written all the same, with the
reasons), 130 / 143 interrupted by SIGINT / SIGTERM at any moment (one line saying what
the output folders hold).

The signal handlers are installed by :func:`main`'s first instruction: this module
imports only the standard library, :mod:`monoped.signals` and the file names of
:mod:`monoped.studyfolder` (itself the standard library's only) at load; everything
else is imported by the command that needs it.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from monoped import signals
from monoped.studyfolder import (
    MOTION_FILE,
    RESULT_FILE,
    RUN_CONFIG_FILE,
    RUN_FILES,
    TRAJECTORY_FILE,
    StudyFolder,
)

if TYPE_CHECKING:
    from monoped.config import Config

EXIT_FAILURE = 1
EXIT_USAGE = 2
EXIT_NOT_CERTIFIED = 4
# the figures `plot` draws from a run's files: a new result removes the old one's
RUN_FIGURES = ("trajectories.png", "trajectories.pdf", "gait.gif")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="monoped-opt",
        description="Optimize the motion and morphology of a 2D hopping monoped "
        "(multiple shooting + Ipopt).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    run = sub.add_parser("run", help="solve the one-stride optimal-control problem of a config")
    run.add_argument("config", help="YAML configuration file")
    run.add_argument("--out", default=None,
                     help="output folder (default: output.directory of the config)")
    run.add_argument("--warm-start", default=None, metavar="RESULT",
                     help="start from a result.json (or its folder): primal and dual")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="override one config key, e.g. problem.velocity=0.825 "
                     "(validated like the file; repeatable)")
    study = sub.add_parser("study", help="solve the study (configurations x costs x velocities)")
    study.add_argument("config", help="YAML configuration file")
    study.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                       help="override one config key (as for run)")
    plot = sub.add_parser("plot", help="plot the results of a run or a study")
    plot.add_argument("results", help="results folder (a run's or a study's)")
    compare = sub.add_parser("compare", help="the paper's comparison table and claims for a "
                             "study and its variants")
    compare.add_argument("results", nargs="+",
                         help="study folder, then its variants' folders (monoped.claims)")
    return parser


def _path(option: str, text: str) -> Path:
    """A path given on the command line: not empty, printable."""
    from monoped.config import ConfigError

    if not text.strip() or not text.isprintable():
        raise ConfigError(option, None, "a path (printable, not empty)", text)
    return Path(text)


def describe_problem(config: Config) -> str:
    """A human-readable summary of the optimal-control problem a config defines."""
    from monoped import Monoped
    from monoped.parameters import active_free_parameters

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


def _run(args: argparse.Namespace) -> int:
    import yaml

    from monoped import outdir
    from monoped.config import config_to_dict, load_config
    from monoped.ipoptcheck import check_solver_options
    from monoped.warmstart import load_warm_start

    config = load_config(_path("config", args.config), overrides=args.set)
    key = "--out" if args.out is not None else f"output.directory of {config.source}"
    out = _path("--out", args.out) if args.out is not None else Path(config.output.directory)
    args.folders = [out]
    outdir.check_folder(out, key, RUN_FILES)
    outdir.check_run_place(out, key)
    check_solver_options(config.solver, config.source)
    from monoped.warmup import compile_all

    # the kernels compiled on every core before the first solve needs them (a fresh
    # machine's cache: monoped.warmup), after the config's checks
    compile_all(log=lambda m: print(m, flush=True))
    notes: list[str] = []
    warm = None if args.warm_start is None else \
        load_warm_start(_path("--warm-start", args.warm_start), config, notes.append)
    from monoped.solve import solve_stride, write_result

    signals.attach_solver()
    with outdir.claim(out, key) as lock:
        if lock.settled:
            print(f"{out}: {lock.settled}")
        print(describe_problem(config))
        for note in notes:
            print(note)
        best, candidates = solve_stride(config, warm, log=lambda m: print(m, flush=True),
                                        processes=config.solver.processes or
                                        os.cpu_count() or 1)
        signals.raise_if_received()         # a solve stopped by it, nothing raised
        resolved = config_to_dict(config)
        extra = {"sensitivities": _sensitivities(config, best)} if best.certified else None
        write_result(out, best, candidates, resolved, extra=extra,
                     files={RUN_CONFIG_FILE: yaml.safe_dump(resolved, sort_keys=False),
                            **dict.fromkeys(RUN_FIGURES)})
    print(summary(best.report))
    written = [p for p in (out / RESULT_FILE, out / TRAJECTORY_FILE) if p.exists()]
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

    def num(x: Any, fmt: str) -> str:
        return "-" if x is None else format(x, fmt)

    lines = [
        f"status        {report['status']}, "
        + ("certified" if report["certified"] else "NOT certified"),
        f"COT           {num(report['cot'], '.6g')} ({report['cost']}, exact on the "
        f"re-simulation; solver's smoothed {report['cot_smoothed']})",
        "parameters    " + ", ".join(f"{k} {v:.5g}" for k, v in report["parameters"].items()),
        "grid          " + _grid_line(report),
        f"apex height   {report['apex_height']:.5g}, durations "
        + ", ".join(f"{k} {v:.4g}" for k, v in report["phase_durations"].items()),
        f"iterations    {report['iterations']} over {len(report['stages'])} stages",
        f"time          {t['total']:.1f} s (compile/load {t['compile']:.1f}, evaluation "
        f"{t['evaluation']:.1f}, Ipopt {t['ipopt']:.1f})",
        f"checks        energy balance {num(report['energy_balance_residual'], '.2g')}, "
        f"re-simulation {num(report['resimulation_max_error'], '.2g')}, contact drift "
        f"{num(report['contact_drift'], '.2g')}, peak |lambda_x|/lambda_y "
        f"{num(report['peak_friction_ratio'], '.3g')}",
    ]
    for reason in cert["reasons"]:
        lines.append(f"  failed: {reason}")
    return "\n".join(lines)


def _study(args: argparse.Namespace) -> int:
    from monoped.config import ConfigError, ipopt_option_sets, load_config
    from monoped.ipoptcheck import check_options
    from monoped.study import check_basin_from, run_study
    from monoped.variants import study_configs

    config = load_config(_path("config", args.config), overrides=args.set)
    runs = study_configs(config)
    args.folders = [Path(c.study.output) for _, c in runs]
    if config.study.variants_only and not Path(config.study.output).is_dir():
        raise ConfigError(config.source, "study.variants_only", "study.output to be the "
                          "folder of a study made before (its variants start from it)",
                          config.study.output)
    for i, (name, cfg) in enumerate(runs):     # before the first solve, not hours into it
        check_basin_from(cfg, made=[c.study.output for _, c in runs[:i]],
                         key="study.basin_from" if name is None
                         else f"study.variants.{name}.study.basin_from")
    sets = {(prefix, repr(options)): (prefix, options)
            for _, c in runs for prefix, options in ipopt_option_sets(c.solver)}
    for prefix, options in sets.values():
        check_options(options, config.source, prefix)
    signals.attach_solver()
    status = 0
    for name, cfg in runs:                     # the base study, then each study.variants
        if name is not None:
            print(f"variant {name}: {cfg.study.output}", flush=True)
        summary = run_study(cfg, progress=lambda m: print(m, flush=True))
        if summary["certified"] != summary["problems"]:
            status = EXIT_NOT_CERTIFIED
    return status


def _writable(folder: Path, command: str) -> None:
    from monoped.config import ConfigError

    if not os.access(folder, os.W_OK | os.X_OK):
        raise ConfigError(str(folder), None, f"a folder this user can write to ({command} "
                          "writes into it)", "<read-only>")


def _plot(args: argparse.Namespace) -> int:
    from monoped import outdir, readers
    from monoped.config import ConfigError

    folder = _path("RESULTS", args.results)
    args.folders = [folder]
    kind = outdir.folder_kind(folder)
    index = StudyFolder(folder).index
    if kind == "study" and index.is_file():
        rows = readers.read_index(index)
        _writable(folder, "plot")
        from monoped.claims import study_label
        from monoped.figures import study_figures

        paths = study_figures(folder, rows, study_label(folder))
    elif kind == "run" or (folder / TRAJECTORY_FILE).is_file() or \
            (folder / MOTION_FILE).is_file():     # a run, or a committed study point
        with outdir.claim(folder, "RESULTS"):
            from monoped.stride_plots import stride_figures

            paths = stride_figures(folder)          # its files read by monoped.readers
    else:
        raise ConfigError(str(folder), None, "a study folder (index.csv), a run folder "
                          "(result.json, trajectory.npz) or a study point (motion.json)",
                          "<neither>" if folder.is_dir() else "<no such folder>")
    for p in paths:
        print(f"written: {p}")
    return 0


def _compare(args: argparse.Namespace) -> int:
    from monoped.claims import Study, compare_claims
    from monoped.commit import replace_file
    from monoped.config import ConfigError
    from monoped.figures import comparison
    from monoped.readers import read_index, read_text

    folders = [_path("STUDY", f) for f in args.results]
    args.folders = folders[:1]
    for folder in folders:          # every folder whole before anything is written
        index = StudyFolder(folder).index
        if not index.is_file():
            raise ConfigError(str(folder), None, "a study folder (index.csv)",
                              "<no index.csv>" if folder.is_dir() else "<no such folder>")
        read_index(index)
        Study.read(folder)
    first = folders[0]
    if (first / "README.md").exists():
        read_text(first / "README.md", "a README (its claims section is replaced)")
    _writable(first, "compare")
    text = comparison(first)
    replace_file(first / "comparison.md", text + "\n")
    print(text)
    print(f"written: {first / 'comparison.md'}")
    section, written, unsound = compare_claims(folders)
    print(section)
    for path in written:
        print(f"written: {path}")
    for note in unsound:
        print(f"monoped-opt: compare: left out: {note}", file=sys.stderr)
    return 0


HANDLERS = {"run": _run, "study": _study, "plot": _plot, "compare": _compare}


def _holds(args: argparse.Namespace | None) -> str:
    """What the command's output folders hold after an interrupt (truthfully: from the
    files this process put in place)."""
    # what this process put in place (monoped.commit, if a signal let its import finish:
    # nothing is written without it); nothing imported after a signal, which may have
    # cut an import short
    written = getattr(sys.modules.get("monoped.commit"), "written", lambda under: [])
    command = getattr(args, "command", None)
    folders = getattr(args, "folders", [])
    if command == "run" and folders:
        new = [p.name for p in written(folders[0])]
        return (f"{folders[0]} holds this run's result (written before the signal was "
                "handled)") if RESULT_FILE in new else \
            f"{folders[0]} is as it was before the run"
    if command == "study":
        points = {p.parent for f in folders for p in written(f) if p.name == RESULT_FILE
                  and p.parent != f}
        return (f"the {len(points)} point(s) written in this launch are kept, each whole; "
                "the same command resumes")
    new = [str(p) for f in folders for p in written(f)]
    return "written before it, whole: " + ", ".join(new) if new else "nothing written"


def _failed(err: BaseException, args: argparse.Namespace | None) -> int:
    """The exit status of a command that raised ``err`` (a signal decides over any error;
    a user error is one line; anything else is a bug, its traceback shown)."""
    if signals.received() is not None:      # before any import (see _holds)
        return signals.exit_status(signals.received())
    from concurrent.futures import BrokenExecutor

    from monoped.commit import Unsettled
    from monoped.config import ConfigError

    if isinstance(err, ConfigError | Unsettled):
        print(f"monoped-opt: error: {err}", file=sys.stderr)
        return EXIT_USAGE
    if isinstance(err, BrokenExecutor):
        print(f"monoped-opt: {args.command}: a worker process died ({err}); {_holds(args)}",
              file=sys.stderr)
        return EXIT_FAILURE
    raise err


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (module docstring). Called with ``argv`` (as a function, not as
    the ``monoped-opt`` program), it leaves the caller's signal handlers as they were."""
    previous: dict = {}
    args: argparse.Namespace | None = None
    try:
        try:
            previous = signals.install()
            args = _parser().parse_args(argv)
            status = HANDLERS[args.command](args)
        finally:
            signals.quiet()     # from here a signal is recorded, not raised
    except SystemExit as done:  # argparse: --help (0) or its usage error (2)
        status = done.code if isinstance(done.code, int) else EXIT_USAGE
    except KeyboardInterrupt:   # a Ctrl-C before the handlers were in place
        signals.note(signals.HANDLED[0])
        status = signals.exit_status(signals.HANDLED[0])
    except BaseException as err:  # noqa: BLE001 - every outcome has its exit status
        status = _failed(err, args)
    command = getattr(args, "command", "monoped-opt")
    if argv is None:        # from now on a signal ends the program at once, saying so
        signals.decided(lambda signum: f"monoped-opt: {command} interrupted by "
                        f"{signals.name(signum)} as it exited; {_holds(args)}")
    if signals.received() is not None:
        print(f"monoped-opt: {command} interrupted by {signals.describe()}; {_holds(args)}",
              file=sys.stderr)
        status = signals.exit_status(signals.received())
    if argv is not None:
        signals.restore(previous)
        return status
    # the program ends here: every file is closed and every lock released, and the
    # interpreter's own shutdown, during which a signal would end it without a word (its
    # handlers reset), is not needed
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)


if __name__ == "__main__":
    sys.exit(main())

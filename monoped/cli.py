"""The `monoped-opt` command line: wires a YAML configuration to the model and the solver.

Exit status: 0 success, 2 user error (bad configuration or arguments, reported in one
line without a traceback), 3 a subcommand whose capability has not landed yet.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import yaml

from monoped.config import Config, ConfigError, config_to_dict, load_config
from monoped.parameters import active_free_parameters

EXIT_USAGE = 2
EXIT_NOT_IMPLEMENTED = 3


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
    study = sub.add_parser("study", help="solve the study (configurations x costs x velocities)")
    study.add_argument("config", type=Path, help="YAML configuration file")
    plot = sub.add_parser("plot", help="plot the results of a run or a study")
    plot.add_argument("results", type=Path, help="results folder")
    return parser


def describe_problem(config: Config) -> str:
    """A human-readable summary of the optimal-control problem a config defines."""
    from monoped import Monoped

    m, p = config.model, config.problem
    model = Monoped(hip=m.hip, leg=m.leg, **m.parameters)
    lines = [
        f"config        {config.source}",
        f"monoped       {m.hip} hip / {m.leg} leg, q = [{', '.join(model.coordinates)}]",
        f"cost          {p.cost} (cost of transport), velocity v = {p.velocity}",
        "phases        descent flight -> stance -> ascent flight, intervals "
        f"{p.intervals.descent}/{p.intervals.stance}/{p.intervals.ascent}",
        f"integrator    {p.integrator.scheme}",
        "free parameters:",
    ]
    for fp in active_free_parameters(m.hip, m.leg):
        own = m.free_parameters.get(fp.name)
        lower = fp.lower if own is None or own.lower is None else own.lower
        upper = fp.upper if own is None or own.upper is None else own.upper
        initial = fp.initial if own is None or own.initial is None else own.initial
        lines.append(f"  {fp.name:<12} in [{lower:g}, {upper:g}], initial {initial:g}")
    c = p.constraints
    switches = [k for k in ("leg_length", "motor_position", "motor_force", "motor_velocity",
                            "friction_cone") if getattr(c, k)]
    lines.append(f"constraints   {', '.join(switches)}; swing clearance {c.swing_clearance}")
    s = config.solver
    lines.append(f"solver        Ipopt, tol {s.tolerance:g}, max_iter {s.max_iterations}, "
                 f"hessian {s.hessian_approximation}")
    return "\n".join(lines)


def _run(args: argparse.Namespace) -> int:
    config = load_config(args.config)
    out = args.out if args.out is not None else Path(config.output.directory)
    print(describe_problem(config))
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.resolved.yaml").write_text(yaml.safe_dump(config_to_dict(config),
                                                             sort_keys=False))
    print(f"resolved configuration written to {out / 'config.resolved.yaml'}")
    print("the optimal-control solver has not landed yet: validated only")
    return 0


def _not_yet(what: str) -> int:
    print(f"monoped-opt: {what} is not yet implemented", file=sys.stderr)
    return EXIT_NOT_IMPLEMENTED


def _study(args: argparse.Namespace) -> int:
    load_config(args.config)
    return _not_yet("study")


def _plot(args: argparse.Namespace) -> int:
    if not args.results.exists():
        print(f"monoped-opt: error: {args.results}: no such results folder", file=sys.stderr)
        return EXIT_USAGE
    return _not_yet("plot")


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    handler = {"run": _run, "study": _study, "plot": _plot}[args.command]
    try:
        return handler(args)
    except ConfigError as err:
        print(f"monoped-opt: error: {err}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())

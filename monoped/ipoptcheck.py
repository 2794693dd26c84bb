"""``solver.options`` checked against the Ipopt that is installed, before the first solve.

The schema lets any name and a number or string through (Ipopt has hundreds of options,
and which linear solvers a build can load is known only to it). Each option is given to
Ipopt on a one-variable problem that takes a millisecond to solve: an unknown name, a
value of the wrong type or out of range, a setting that is not one of the option's, or a
setting Ipopt accepts but cannot use (``linear_solver: ma57`` in a build without the HSL
library: Ipopt stops with Invalid_Option) is a `ConfigError` naming the option, with what
Ipopt says it takes. Ipopt prints its explanation to the standard output; it is read
from there, never shown.
"""

from __future__ import annotations

import os
import re
import sys
import tempfile
from collections.abc import Mapping
from typing import Any

from monoped.config import ConfigError, SolverConfig, ipopt_option_sets

INVALID_OPTION = -12


class _Square:
    """min (x - 1)^2, one variable, no constraints: Ipopt's shortest solve."""

    def objective(self, x: Any) -> float:
        return float((x[0] - 1.0) ** 2)

    def gradient(self, x: Any) -> Any:
        import numpy as np

        return np.array([2.0 * (x[0] - 1.0)])

    def constraints(self, x: Any) -> Any:
        import numpy as np

        return np.zeros(0)

    def jacobian(self, x: Any) -> Any:
        import numpy as np

        return np.zeros(0)

    def jacobianstructure(self) -> tuple[Any, Any]:
        import numpy as np

        return np.zeros(0, int), np.zeros(0, int)


def _trial(name: str, value: int | float | str) -> tuple[bool, int | None, str]:
    """(accepted, status of the solve or None, what Ipopt printed) for one option."""
    import cyipopt
    import numpy as np

    sys.stdout.flush()
    with tempfile.TemporaryFile() as out:
        saved = os.dup(1)
        os.dup2(out.fileno(), 1)
        try:
            problem = cyipopt.Problem(n=1, m=0, problem_obj=_Square(), lb=[-10.0],
                                      ub=[10.0], cl=[], cu=[])
            for key, v in (("print_level", 0), ("sb", "yes"),
                           ("hessian_approximation", "limited-memory"), ("max_iter", 50)):
                problem.add_option(key, v)
            try:
                problem.add_option(name, value)
            except TypeError:
                accepted, status = False, None
            else:
                accepted = True
                _, info = problem.solve(np.array([0.0]))
                status = int(info["status"])
            problem.close()
        finally:
            os.dup2(saved, 1)
            os.close(saved)
        out.seek(0)
        text = out.read().decode(errors="replace")
    return accepted, status, text


def _expected(name: str, text: str, value: Any) -> str:
    """What Ipopt's explanation says the option takes."""
    if "It is not a valid option" in text:
        return "the name of an Ipopt option (Ipopt has none of this name)"
    kind = re.search(r"### \S+ \(([^)]+)\)", text)
    settings = re.findall(r"^\t(\S+) \(", text, flags=re.M)
    bounds = re.search(r"^(\S+) (<=?) \(\S+\) (<=?) (\S+)$", text, flags=re.M)
    if settings:
        return "one of " + ", ".join(settings)
    real = "a number" if isinstance(value, float) else "a number with a decimal point (1.0, " \
        "1e-6)"
    what = {"Integer": "an integer", "Real Number": real, "String": "a string"}.get(
        kind.group(1), kind.group(1)) if kind else "a value Ipopt accepts"
    if bounds is None:
        return what
    lo, lo_op, hi_op, hi = bounds.groups()
    return f"{what} in {'[' if lo_op == '<=' else '('}{lo}, {hi}{']' if hi_op == '<=' else ')'}"


def _trials(options: list[tuple[str, Any]]) -> tuple[list[tuple[bool, int | None, str]], bool]:
    """The trial of each option, in a process of its own (an Ipopt that cannot load a
    linear solver may crash, and must not take this process with it): the results of the
    options tried, and whether the last one tried ended that process."""
    import json
    import subprocess

    with tempfile.NamedTemporaryFile("r", suffix=".jsonl") as results:
        proc = subprocess.run([sys.executable, "-m", "monoped.ipoptcheck", results.name],
                              input=json.dumps(options), text=True,
                              capture_output=True, timeout=120)
        done = [tuple(json.loads(line)) for line in results.read().splitlines()]
    return done, proc.returncode != 0


def check_options(options: Mapping[str, Any], file: str, prefix: str = "solver.options"
                  ) -> None:
    """Raise a `ConfigError` at ``prefix.NAME`` for the first option Ipopt refuses
    (module docstring)."""
    if not options:
        return
    names = list(options)
    done, crashed = _trials(list(options.items()) + ([("linear_solver", "mumps")] if
                                                     "linear_solver" in options else []))
    for i, name in enumerate(names):
        value = options[name]
        if i >= len(done):
            what = "a linear solver this Ipopt can load" if name == "linear_solver" else \
                "an option value this Ipopt can use"
            raise ConfigError(file, f"{prefix}.{name}", what, f"<{value!r}: Ipopt crashed "
                              "with it>" if crashed else value)
        accepted, status, text = done[i]
        if accepted and status != INVALID_OPTION:
            continue
        if accepted and name == "linear_solver":
            mumps = len(done) > len(names) and done[-1][0] and done[-1][1] != INVALID_OPTION
            raise ConfigError(file, f"{prefix}.{name}", "a linear solver this Ipopt can load"
                              + (" (mumps is built in)" if mumps else ""), value)
        if accepted:
            raise ConfigError(file, f"{prefix}.{name}", "an option value this Ipopt can use",
                              value)
        raise ConfigError(file, f"{prefix}.{name}", _expected(name, text, value), value)


def check_solver_options(solver: SolverConfig, file: str) -> None:
    """:func:`check_options` on every set of Ipopt options of ``solver``
    (``solver.options`` and each homotopy stage's), each at its own key path."""
    for prefix, options in ipopt_option_sets(solver):
        check_options(options, file, prefix)


def _main(results: str) -> None:
    """The trial process: options [[name, value], ...] on stdin, one JSON line per trial
    appended to ``results`` as it ends."""
    import json

    options = json.loads(sys.stdin.read())
    with open(results, "w") as out:
        for name, value in options:
            out.write(json.dumps(_trial(name, value)) + "\n")
            out.flush()


if __name__ == "__main__":
    _main(sys.argv[1])


__all__ = ["check_options", "check_solver_options"]

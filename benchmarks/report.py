"""docs/performance.md from the benchmarks' ``--json`` outputs, with where they came from.

    python benchmarks/report.py                                # regenerate the page
    python benchmarks/report.py --measure solve -- --skip-hessian   # run, record, regenerate
    python benchmarks/report.py --measure all          # every benchmark (hours), then the page

``--measure NAME ...`` runs ``benchmarks/NAME.py --json ...`` (with the arguments after
``--`` for a single NAME, else each one's defaults in ``BENCHMARKS``; ``all``: every
benchmark in turn) and stores its output in ``benchmarks/results/NAME.json`` together with the
commit, whether the work tree had local changes, the date, the command, the wall time
and the machine (CPU model, cores, OS, Python, numba): a number without its machine and
commit cannot be compared with another one. Without ``--measure`` the page is rebuilt
from the stored records: one section per benchmark, its numbers flattened into a table
(lists of rows as tables of their own), "not measured" where no record exists.
Measurements live in these records and on that page, never in docstrings or the README.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
PAGE = ROOT / "docs" / "performance.md"

# the benchmarks that write --json, in the page's order, with the arguments of the
# stored record when none are given (what the page's "measure" line suggests)
BENCHMARKS: dict[str, list[str]] = {
    "integrator": [],
    "compile_time": [],
    "solve": ["--skip-hessian"],
    "convergence": [],
    "honesty": [],
    "iteration": [],
    "scaling": [],
    "study": [],
    "configurations": ["--velocities", "1.025", "--jobs", "2"],
    "hessians": [],
    "casadi_baseline": [],
    "sensitivity": [],
    "parametric": [],
    "complex_step": [],
    "run_sensitivity": ["--jobs", "1"],
}
# scripts with a --json that are not benchmarks: the CasADi peer's own solver
NOT_BENCHMARKS = {"casadi_stride": "the CasADi peer's solver, timed by casadi_baseline.py"}


def _git(*args: str) -> str:
    try:
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ""


def machine() -> dict[str, Any]:
    """What the numbers depend on: CPU model and count, OS, Python and numba versions, and
    the 1-minute load average when the run started (other processes on the cores)."""
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        import numba
        numba_version = numba.__version__
    except ImportError:
        numba_version = None
    return {"cpu": cpu, "cores": os.cpu_count(), "os": platform.platform(),
            "python": platform.python_version(), "numba": numba_version,
            "load_average": round(os.getloadavg()[0], 2)}


def measure(name: str, args: list[str]) -> Path:
    """Run one benchmark with ``--json`` and store its output with its provenance."""
    if name not in BENCHMARKS:
        raise SystemExit(f"report.py: unknown benchmark {name!r}; one of {sorted(BENCHMARKS)}")
    args = args or BENCHMARKS[name]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.json"
        command = [sys.executable, str(ROOT / "benchmarks" / f"{name}.py"), *args,
                   "--json", str(out)]
        host = machine()
        t = time.perf_counter()
        subprocess.run(command, cwd=ROOT, check=True)
        wall = time.perf_counter() - t
        result = json.loads(out.read_text())
    record = {"benchmark": name, "command": f"python benchmarks/{name}.py {' '.join(args)}"
              .strip(), "commit": _git("rev-parse", "--short", "HEAD"),
              "dirty": bool(_git("status", "--porcelain", "--untracked-files=no")),
              "date": dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
              "wall_s": wall, "machine": host, "result": result}
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"{name}.json"
    path.write_text(json.dumps(record, indent=1, default=str) + "\n")
    return path


def _cell(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return str(value).lower() if value is not None else "-"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, list | dict):
        text = json.dumps(value, default=str)
        return text if len(text) <= 60 else text[:57] + "..."
    return str(value).replace("|", "/")


def _is_rows(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def flatten(value: Any, prefix: str = "") -> tuple[list[tuple[str, Any]],
                                                     list[tuple[str, list[dict]]]]:
    """Scalars as (dotted key, value) and lists of rows as (dotted key, rows)."""
    scalars: list[tuple[str, Any]] = []
    tables: list[tuple[str, list[dict]]] = []
    if isinstance(value, dict):
        for key, item in value.items():
            name = f"{prefix}.{key}" if prefix else str(key)
            if isinstance(item, dict):
                s, t = flatten(item, name)
                scalars += s
                tables += t
            elif _is_rows(item):
                tables.append((name, item))
            else:
                scalars.append((name, item))
    elif _is_rows(value):
        tables.append((prefix or "rows", value))
    else:
        scalars.append((prefix or "value", value))
    return scalars, tables


def _rows_table(rows: list[dict]) -> list[str]:
    columns: list[str] = []
    flat = [dict(flatten(r)[0]) for r in rows]
    for r in flat:
        columns += [k for k in r if k not in columns]
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(_cell(r.get(c)) for c in columns) + " |" for r in flat]
    return lines


def _doc_line(name: str) -> str:
    """The first paragraph of the benchmark's module docstring: what it measures."""
    path = ROOT / "benchmarks" / f"{name}.py"
    try:
        text = path.read_text()
    except OSError:
        return ""
    start = text.find('"""')
    if start < 0:
        return ""
    first = text[start + 3:].split("\n\n")[0].split('"""')[0]
    return " ".join(first.split())


def section(name: str, record: dict[str, Any] | None) -> list[str]:
    """One benchmark's section of the page: provenance, then its numbers."""
    lines = [f"## {name}", "", _doc_line(name), ""]
    if record is None:
        command = " ".join(["python benchmarks/report.py --measure", name,
                            *(["--", *BENCHMARKS[name]] if BENCHMARKS[name] else [])])
        return lines + [f"Not measured. Measure with `{command}`.", ""]
    m = record.get("machine", {})
    dirty = " (with local changes)" if record.get("dirty") else ""
    lines += [f"`{record.get('command')}` at commit `{record.get('commit')}`{dirty}, "
              f"{record.get('date')}, {record.get('wall_s', 0.0):.0f} s wall; machine: "
              f"{m.get('cpu')}, {m.get('cores')} cores, {m.get('os')}, Python "
              f"{m.get('python')}, numba {m.get('numba')}, load average "
              f"{m.get('load_average', '-')} at the start.", ""]
    scalars, tables = flatten(record.get("result"))
    if scalars:
        lines += ["| quantity | value |", "|---|---|"]
        lines += [f"| {key} | {_cell(value)} |" for key, value in scalars]
        lines.append("")
    for key, rows in tables:
        lines += [f"`{key}`:", "", *_rows_table(rows), ""]
    return lines


def page(records: dict[str, dict[str, Any] | None]) -> str:
    lines = ["# Performance", "",
             "Generated by `python benchmarks/report.py` from `benchmarks/results/*.json`; "
             "do not edit by hand. Each section says which command produced it, at which "
             "commit and on which machine. Seconds depend on the machine and on what else "
             "ran beside the benchmark; iteration counts and optima do not. Re-measure one "
             "benchmark with `python benchmarks/report.py --measure NAME [-- ARGS]`, or "
             "every one with `--measure all` (hours: `configurations` and `hessians` solve "
             "all twelve configurations); either also regenerates this page.", ""]
    for name, record in records.items():
        lines += section(name, record)
    return "\n".join(lines).rstrip() + "\n"


def load_records() -> dict[str, dict[str, Any] | None]:
    out: dict[str, dict[str, Any] | None] = {}
    for name in BENCHMARKS:
        path = RESULTS / f"{name}.json"
        out[name] = json.loads(path.read_text()) if path.exists() else None
    return out


def main(argv: list[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    extra: list[str] = []
    if "--" in argv:
        i = argv.index("--")
        argv, extra = argv[:i], argv[i + 1:]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--measure", metavar="NAME", nargs="+", default=[],
                    choices=[*BENCHMARKS, "all"],
                    help="run these benchmarks ('all': every one) first and store their "
                    "records")
    ap.add_argument("--page", type=Path, default=PAGE, help="where to write the page")
    a = ap.parse_args(argv)
    names = list(BENCHMARKS) if "all" in a.measure else a.measure
    if extra and len(names) != 1:
        ap.error("arguments after -- need exactly one benchmark")
    for name in names:
        print(f"recorded {measure(name, extra)}")
    a.page.write_text(page(load_records()))
    print(f"written: {a.page}")


if __name__ == "__main__":
    main()

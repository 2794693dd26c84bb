"""benchmarks/report.py, which generates docs/performance.md: every benchmark gets a
section, a record shows its numbers with the commit and machine it came from, a missing
one says "not measured" with the command that measures it, and the page on disk is what
the stored records generate (so it is never edited by hand or left stale)."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("report", ROOT / "benchmarks" / "report.py")
report = importlib.util.module_from_spec(spec)
spec.loader.exec_module(report)

RECORD = {"benchmark": "solve", "command": "python benchmarks/solve.py --skip-hessian",
          "commit": "abc1234", "dirty": False, "date": "2026-12-17 12:00 UTC", "wall_s": 61.0,
          "machine": {"cpu": "Test CPU", "cores": 2, "os": "Linux", "python": "3.11.7",
                      "numba": "0.68.1", "load_average": 0.5},
          "result": {"cold": {"wall_s": 28.61, "iterations": 514, "certified": True,
                              "stages": [{"name": "settle", "iterations": 25},
                                         {"name": "cost", "iterations": 147}]}}}


def test_a_record_shows_its_numbers_commit_and_machine():
    """A record's section names its command, commit and machine, flattens nested numbers
    into key/value rows and lists of rows into a table of their own."""
    text = "\n".join(report.section("solve", RECORD))
    assert "`python benchmarks/solve.py --skip-hessian` at commit `abc1234`" in text
    assert "Test CPU, 2 cores" in text and "load average 0.5" in text
    assert "| cold.wall_s | 28.61 |" in text and "| cold.iterations | 514 |" in text
    assert "| cold.certified | true |" in text
    assert "| name | iterations |" in text and "| cost | 147 |" in text


def test_a_missing_record_says_not_measured_and_how_to_measure():
    """Without a record the section says "Not measured" and gives the measure command."""
    text = "\n".join(report.section("solve", None))
    assert "Not measured" in text
    assert "python benchmarks/report.py --measure solve -- --skip-hessian" in text


def test_every_benchmark_with_json_output_is_listed_and_exists():
    """Every listed benchmark is a script of benchmarks/ that takes --json, and every
    script that takes --json is listed (or said not to be a benchmark)."""
    takes_json = {p.stem for p in (ROOT / "benchmarks").glob("*.py")
                  if '"--json"' in p.read_text() and p.stem != "report"}
    assert set(report.BENCHMARKS) | set(report.NOT_BENCHMARKS) == takes_json
    assert not set(report.BENCHMARKS) & set(report.NOT_BENCHMARKS)


def test_the_committed_page_is_what_the_records_generate():
    """docs/performance.md equals the page generated from benchmarks/results/ now."""
    assert (ROOT / "docs" / "performance.md").read_text() == report.page(report.load_records())

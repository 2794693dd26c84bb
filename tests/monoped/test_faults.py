"""The fault census (tests/helpers/fault_census.py, issue 33) in the suite: a slice of each family
by default, every probe with ``-m slow``.

Each family runs the command line in subprocesses (the solver a stand-in where a solve
would take minutes, tests/helpers/faultshim.py) and counts what went wrong: tracebacks, folders
holding files of two result sets, optima lost, exit statuses other than the expected
one, folders touched that must not be, other faults (an interrupt's line that is not
the truth about the folder, a damage not named). Every count must be zero.
"""

from __future__ import annotations

import pytest
from fault_census import FAMILIES, Outcome, study_kills, summary_line


def assert_clean(name: str, outcomes: list[Outcome]) -> None:
    assert outcomes, f"{name}: no probe ran"
    bad = [str(o) for o in outcomes if o.bad]
    assert not bad, summary_line(name, outcomes) + "\n" + "\n".join(bad)


@pytest.mark.parametrize("family", list(FAMILIES))
def test_a_slice_of_each_fault_family_leaves_nothing_lost_mixed_or_unexplained(family):
    """A signal after a slice of the writes of a run and of a study (then resumed); each
    reader fed empty, truncated, binary, wrong-shape and NaN files (a slice); the places
    a run or a study must not write; the unclear inputs; signals in a run's first second,
    and in its last moments."""
    assert_clean(family, list(FAMILIES[family](True)))


def test_a_study_killed_at_random_moments_loses_nothing_and_resumes_to_its_end():
    """kill -9 and SIGTERM, 2 of each at random moments of a study, each time resumed:
    nothing mixed, no certified optimum lost, the last resume certifies every point."""
    assert_clean("study-kills", list(study_kills(2, per_round=2)))


@pytest.mark.slow
@pytest.mark.parametrize("family", list(FAMILIES))
def test_every_probe_of_each_fault_family(family):
    """The whole family: a signal after every write (SIGTERM, SIGINT, SIGKILL), every
    reader with every kind of damage, every place, signals every 25 ms of the first
    second, 20 late signals."""
    assert_clean(family, list(FAMILIES[family](False)))


@pytest.mark.slow
def test_a_study_killed_twenty_times_with_each_signal():
    """The issue's goal: kill -9 and SIGTERM at random moments of a study, 20 times each."""
    assert_clean("study-kills", list(study_kills(20)))

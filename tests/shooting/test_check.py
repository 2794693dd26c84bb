"""shooting.check: a kernel's hand-written Jacobian against central differences.

A copy of the example pendulum kernel (shooting.examples.pendulum_rhs) with one wrong
entry must be caught and named (output row and column by name); the correct kernels of
the examples must pass; the automatic check of ShootingOptions(check_derivatives=True)
must stop a transcription whose kernel is wrong at its first evaluation; a failed
certificate must point to these checks.
"""

import numpy as np
import pytest
from numba import njit

from shooting import OdeSystem
from shooting.certificate import certify
from shooting.check import HINT, DerivativeError, check_kernel, check_ocp
from shooting.examples import ball_rhs, effort_quad, pendulum_rhs
from shooting.guess import Guess
from shooting.layout import ShootingOptions
from shooting.ocp import Ocp, OcpPhase
from shooting.transcription import MultipleShooting


@njit(cache=True)
def wrong_pendulum_rhs(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """pendulum_rhs with d(theta'')/d(theta) off by a factor 2 (a typical slip)."""
    pendulum_rhs(t, x, u, p, data, out, jac, want_jac)
    if want_jac:
        jac[1, 0] *= 2.0


@njit(cache=True)
def overrunning_pendulum_rhs(t, x, u, p, data, out, jac, want_jac):  # noqa: ANN001, ANN201
    """pendulum_rhs plus a term from data[1], one past the end of its one-entry data (a
    kernel written for a longer data layout than the phase hands it)."""
    pendulum_rhs(t, x, u, p, data, out, jac, want_jac)
    out[1] += 0.0 * x[0] + data[1]


PENDULUM_DATA = np.array([0.5])                  # the drive amplitude a
P = [9.81, 0.1, 1.0]                             # g/l, damping, gain
NAMES = ["theta", "omega", "torque", "g/l", "damping", "gain"]


def test_a_wrong_entry_is_caught_and_named():
    """A wrong Jacobian entry fails the check, named by output and column, off by its factor."""
    good = check_kernel(pendulum_rhs, 2, 1, 3, 2, PENDULUM_DATA, names=NAMES, seed=1,
                        output_names=["theta'", "omega'"])
    assert good.success, good.table
    # central differences of a smooth kernel: small but not exactly zero errors
    assert 0.0 < good.max_error < 1e-7
    bad = check_kernel(wrong_pendulum_rhs, 2, 1, 3, 2, PENDULUM_DATA, names=NAMES, seed=1,
                       output_names=["theta'", "omega'"], points=[(0.0, [0.3, 0.0], [0.0], P)])
    assert not bad.success
    worst = bad.worst[0]
    assert (worst.output, worst.column) == ("omega'", "theta")
    assert worst.analytic == pytest.approx(2 * worst.finite_difference, rel=1e-6)
    # only that entry is wrong
    assert {(e.output, e.column) for e in bad.worst if e.error > bad.tolerance} == \
        {("omega'", "theta")}
    assert "omega'" in bad.table and "theta" in bad.table and "WRONG" in bad.table
    assert bad.points == 5          # the given point and 4 random ones


def test_a_kernel_reading_past_its_data_is_caught():
    """Compiled code has no bounds checks: a kernel reading data[1] of a one-entry data
    computes with whatever lies behind the array. Its Jacobian is right (the term is
    constant), so only the read past the end can fail it, and the table says so."""
    ok = check_kernel(pendulum_rhs, 2, 1, 3, 2, PENDULUM_DATA)
    assert ok.success and not ok.reads_past_data
    bad = check_kernel(overrunning_pendulum_rhs, 2, 1, 3, 2, PENDULUM_DATA)
    assert bad.reads_past_data and not bad.success
    assert "reads past the end of its data (1 entries)" in bad.table
    # given the data it reads, the same kernel passes
    assert check_kernel(overrunning_pendulum_rhs, 2, 1, 3, 2, np.array([0.5, 0.0])).success


def test_random_points_catch_what_a_given_point_hides():
    """At g/l = 0 the wrong entry is 2 * 0: the given point alone cannot see it."""
    hidden = [(0.0, [0.3, 0.0], [0.0], [0.0, 0.1, 1.0])]
    alone = check_kernel(wrong_pendulum_rhs, 2, 1, 3, 2, PENDULUM_DATA, points=hidden,
                         n_random=0)
    assert alone.success and alone.points == 1
    assert not check_kernel(wrong_pendulum_rhs, 2, 1, 3, 2, PENDULUM_DATA,
                            points=hidden).success


def test_example_kernels_pass():
    """The example kernels' hand-written Jacobians pass the check."""
    for kernel, nx, nu, npar, n_out, data in [
            (ball_rhs, 4, 2, 3, 4, np.zeros(0)), (effort_quad, 2, 3, 0, 1, np.zeros(0))]:
        r = check_kernel(kernel, nx, nu, npar, n_out, data)
        assert r.success, r.table


def test_a_point_of_the_wrong_size_is_refused():
    """A check point of the wrong size is refused, naming the entry count."""
    with pytest.raises(ValueError, match="x has 3 entries, expected 2"):
        check_kernel(pendulum_rhs, 2, 1, 3, 2, PENDULUM_DATA, points=[(0.0, [1, 2, 3], [0],
                                                                        P)])


def pendulum_ocp(rhs):
    sys = OdeSystem(rhs, 2, 1, data=PENDULUM_DATA)
    phase = OcpPhase("swing", sys, 4, (1.0, 1.0), initial_lower=[0.5, 0.0],
                     initial_upper=[0.5, 0.0], lagrange=effort_quad)
    return Ocp([phase], nu=1, np=3, control_names=["torque"], parameter_lower=P,
               parameter_upper=P, parameter_names=NAMES[3:])


def guess():
    return Guess([np.tile([0.5, 0.0], (5, 1))], [np.zeros((5, 1))], np.array(P),
                 np.array([1.0]))


def test_check_ocp_names_the_phase_and_the_kernel():
    """check_ocp reports each kernel as phase.role and finds the wrong one."""
    results = {r.name: r for r in check_ocp(pendulum_ocp(wrong_pendulum_rhs), guess())}
    assert set(results) == {"swing.rhs", "swing.lagrange"}
    assert results["swing.lagrange"].success
    assert not results["swing.rhs"].success
    assert results["swing.rhs"].worst[0].column == "x[0]"


def test_the_debug_option_stops_a_wrong_kernel_at_the_first_evaluation():
    """check_derivatives stops a wrong kernel at the first evaluation, once per process."""
    ok = MultipleShooting(pendulum_ocp(pendulum_rhs), ShootingOptions(check_derivatives=True))
    ok.evaluate(ok.pack(guess()))
    nlp = MultipleShooting(pendulum_ocp(wrong_pendulum_rhs),
                           ShootingOptions(check_derivatives=True))
    with pytest.raises(DerivativeError, match="swing.rhs: WRONG"):
        nlp.evaluate(nlp.pack(guess()))
    # once per kernel and process: the next evaluation goes on
    nlp.evaluate(nlp.pack(guess()))


def test_the_environment_variable_turns_the_check_on(monkeypatch):
    """The environment variable turns the derivative check on without the option."""
    from shooting import check

    monkeypatch.setattr(check, "_checked", set())
    monkeypatch.setenv(check.ENV_VARIABLE, "1")
    nlp = MultipleShooting(pendulum_ocp(wrong_pendulum_rhs))
    with pytest.raises(DerivativeError):
        nlp.evaluate(nlp.pack(guess()))


def test_a_failed_certificate_points_to_the_checks():
    """A failed certificate's reasons end with one hint to run the derivative checks."""
    nlp = MultipleShooting(pendulum_ocp(pendulum_rhs))
    bad = guess()
    bad.states[0][2:, 0] += 0.2                    # nodes the dynamics do not reach
    cert = certify(nlp, bad)
    assert not cert.success
    assert cert.reasons[-1] == HINT and cert.reasons.count(HINT) == 1

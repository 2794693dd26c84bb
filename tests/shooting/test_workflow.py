"""The OCP workflow exported from ``shooting`` and ``monoped``, the one call from an Ocp
to a certified result (shooting.workflow.solve_ocp), and the transcription choice: a
condensed ShootingOptions never builds the lifted NLP silently."""

import subprocess
import sys

import numpy as np
import pytest
from numba import njit

import shooting
from shooting.examples import effort_quad, linear_data, linear_rhs


def light_import(statement: str) -> set[str]:
    """The project modules a fresh interpreter has loaded after ``statement``."""
    code = (f"{statement}\nimport sys\n"
            "print(' '.join(m for m in sys.modules if m.startswith(('shooting', 'monoped'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    return set(out.stdout.split())


def test_the_exports_resolve_and_import_lazily():
    """shooting's exports resolve, and importing it or Monoped stays light."""
    for name in shooting.__all__:
        assert getattr(shooting, name) is not None, name
    assert shooting.solve_nlp is __import__("shooting.solve").solve.solve
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        _ = shooting.nothing
    assert "shooting.transcription" not in light_import("import shooting")
    assert "shooting.transcription" not in light_import("from monoped import Monoped")


def test_monoped_exports_its_workflow():
    """monoped exports solve_stride, load_config and stride_ocp."""
    import monoped
    from monoped.config import load_config
    from monoped.ocp import stride_ocp
    from monoped.solve import solve_stride

    assert (monoped.solve_stride, monoped.load_config, monoped.stride_ocp) == \
        (solve_stride, load_config, stride_ocp)


def ocp_and_guess():
    """Rest-to-rest double integrator over T = 1 to d = 1.5, min int u^2: J* = 12 d^2."""
    data = linear_data(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]),
                       np.zeros((2, 0)), np.zeros(2))
    phase = shooting.OcpPhase("move", shooting.OdeSystem(linear_rhs, 2, 1, data=data), 4,
                              (1.0, 1.0), initial_lower=[0, 0], initial_upper=[0, 0],
                              final_lower=[1.5, 0], final_upper=[1.5, 0], lagrange=effort_quad)
    guess = shooting.Guess([np.zeros((5, 2))], [np.zeros((5, 1))], np.zeros(0),
                           np.array([1.0]))
    return shooting.Ocp([phase], nu=1, np=0), guess


@pytest.mark.parametrize("transcription", ["lifted", "condensed"])
def test_solve_ocp_gives_a_certified_optimum(transcription):
    """solve_ocp returns the analytic optimum 12 d^2 with a passing certificate."""
    ocp, guess = ocp_and_guess()
    options = shooting.ShootingOptions("rk4", 3, transcription=transcription)
    result, cert = shooting.solve_ocp(ocp, guess, options, shooting.EXACT)
    assert result.success, result.message
    assert result.objective == pytest.approx(12 * 1.5**2, rel=1e-8)
    assert cert.success, cert.reasons


def test_a_condensed_option_never_builds_the_lifted_nlp():
    """A condensed option goes through transcribe, and stays condensed on re-solves."""
    ocp, _ = ocp_and_guess()
    condensed = shooting.ShootingOptions(transcription="condensed")
    with pytest.raises(ValueError, match="transcribe"):
        shooting.MultipleShooting(ocp, condensed)
    nlp = shooting.transcribe(ocp, condensed)
    assert isinstance(nlp, shooting.CondensedShooting)
    # options read back from the NLP (a re-solve on finer steps) stay condensed
    assert nlp.options.transcription == "condensed"
    assert nlp.lifted.options.transcription == "lifted"
    assert isinstance(shooting.transcribe(ocp), shooting.MultipleShooting)


def test_a_wrong_length_bound_names_its_field():
    """A bound of the wrong length is refused, naming its field and owner."""
    ocp, _ = ocp_and_guess()
    with pytest.raises(ValueError, match=r"phase 'move': final_upper has 3 entries, "
                                         r"expected 2"):
        shooting.OcpPhase("move", ocp.phases[0].system, 4, (1.0, 1.0), final_upper=[1, 2, 3])
    with pytest.raises(ValueError, match="Ocp: control_lower has 2 entries, expected 1"):
        shooting.Ocp(ocp.phases, nu=1, np=0, control_lower=[0.0, 1.0])
    with pytest.raises(ValueError, match="point constraint 'end': upper has 2 entries"):
        shooting.PointConstraint("move", effort_quad, 1, upper=[0.0, 1.0], name="end")


@njit(cache=True)
def seven_arguments(t, x, u, p, data, out, jac):  # noqa: ANN001, ANN201
    out[0] = x[0]


def test_a_kernel_of_the_wrong_arity_is_refused_where_it_is_given():
    """A kernel of the wrong arity or kind is refused where it is given."""
    ocp, _ = ocp_and_guess()
    with pytest.raises(TypeError, match=r"phase 'move': lagrange: kernel seven_arguments\("
                                        r"t, x, u, p, data, out, jac\) takes 7 arguments, "
                                        r"the kernel contract 8"):
        shooting.OcpPhase("move", ocp.phases[0].system, 4, (1.0, 1.0),
                          lagrange=seven_arguments)
    with pytest.raises(TypeError, match="terminal cost 'x': a kernel must be a numba @njit"):
        shooting.TerminalCost("move", lambda *a: None, name="x")

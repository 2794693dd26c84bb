"""The stride OCP of MODEL.md section 4 (monoped/ocp.py) as the NLP Ipopt sees.

* Exact first derivatives: the full NLP Jacobian (matching through flight and stance,
  the impact linkage, touchdown/liftoff switching, motor limits at nodes and on steps,
  swing clearance and lambda_y on steps, touchdown impulse, periodicity with the x shift
  v T) and the objective gradient (cost of transport per duration) equal central finite
  differences, in configurations with parallel and series joints and with the friction
  cone on.
* The block-wise exact Hessian of the Lagrangian equals central differences of the
  Lagrangian's exact gradient.
* The built-in guess is a periodic hop: x(T) = v T, the ascent ends where the descent
  starts, touchdown and liftoff at the foot height r_foot, the foot rolling in stance.
"""

import numpy as np
import pytest
from finite_differences import central_fd
from stride_points import SMALL, stride_point

from monoped import Monoped
from monoped import kernels as kn
from monoped.guess import HopGuess, hop_guess
from monoped.ocp import StrideSpec
from shooting.hessian import BlockHessian


@pytest.mark.parametrize(("hip", "leg", "friction"), [("PEA", "SEA", 0.0), ("SEA", "PEA", 0.8)])
def test_stride_jacobian_and_gradient_match_finite_differences(hip, leg, friction):
    """The stride NLP's Jacobian and gradient match central FD (PEA/SEA joints, friction)."""
    model, nlp, w = stride_point(hip, leg, friction)
    ev = nlp.evaluate(w)
    rows, cols = nlp.jacobian_structure()
    J = np.zeros((nlp.m, nlp.n))
    J[rows, cols] = ev.jac
    fd = central_fd(lambda z: nlp.evaluate(z, derivatives=False).g, w)
    scale = np.maximum(1.0, np.abs(fd).max(axis=1, keepdims=True))
    err = np.abs(J - fd) / scale
    worst = np.unravel_index(err.argmax(), err.shape)
    assert err.max() < 1e-6, (nlp.row_names[worst[0]], nlp.variable_name(worst[1]), err.max())
    fd_f = central_fd(lambda z: np.array([nlp.evaluate(z, derivatives=False).f]), w)[0]
    np.testing.assert_allclose(ev.grad, fd_f, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize(("n_steps", "samples", "stride", "proximal"),
                         [(3, None, None, False), ((3, (3, 5, 4, 9), 4), 2, 3, False),
                          ((3, (3, 5, 4, 7), 4), None, None, False),
                          ((3, (3, 5, 4, 9), 4), 2, 3, True)])
def test_stride_hessian_matches_finite_differences_of_the_gradient(n_steps, samples, stride,
                                                                   proximal):
    """The stride's block Hessian matches FD of the Lagrangian's gradient, also with a
    proximal term on (the `settle` and first `limits` stages have one on the durations;
    here on every variable group)."""
    model, nlp, w = stride_point("SEA", "SEA", seed=2, n_steps=n_steps, path_samples=samples,
                                 path_stride=stride)
    rng = np.random.default_rng(5)
    lam = rng.normal(size=nlp.m)
    sigma = 0.8
    if proximal:
        reference = nlp.unpack(w + 1e-2 * rng.normal(size=w.size) / nlp.x_scaling)
        nlp.set_proximal(reference, states=0.5, controls=0.2, parameters=1.0, durations=10.0)
    hb = BlockHessian(nlp)
    H = np.zeros((nlp.n, nlp.n))
    r, c = hb.structure()
    H[r, c] = hb.values(w, lam, sigma)
    H = H + np.tril(H, -1).T
    rows, cols = nlp.jacobian_structure()
    free = nlp.lower < nlp.upper

    def lagrangian_gradient(z):
        ev = nlp._evaluate(z, True)
        return sigma * ev.grad + np.bincount(cols, weights=ev.jac * lam[rows], minlength=nlp.n)

    fd = central_fd(lagrangian_gradient, w, rel=1e-5)
    fd = 0.5 * (fd + fd.T)
    sub = np.ix_(free, free)     # Ipopt never reads the rows of fixed variables
    assert np.abs(H[sub] - fd[sub]).max() <= 1e-5 * np.abs(fd[sub]).max()
    if proximal:                 # large enough that a Hessian without it fails above
        assert sigma * nlp._proximal[1][free].max() > 1e-3 * np.abs(fd[sub]).max()


@pytest.mark.parametrize(("hip", "leg"), [("PEA", "PEA"), ("SEA", "SEA")])
def test_built_in_guess_is_a_periodic_rolling_hop(hip, leg):
    """The built-in guess is periodic up to v T and rolls without slip (model.md 3, 4)."""
    model = Monoped(hip, leg)
    v = 1.025
    g = hop_guess(model, v, (6, 8, 6))
    nq = model.nq
    start, end = g.states[0][0], g.states[2][-1]
    assert end[kn.Q_X] == pytest.approx(v * g.durations.sum())
    np.testing.assert_allclose(np.delete(end, kn.Q_X), np.delete(start, kn.Q_X), atol=1e-12)
    r = model.fixed.r_foot
    assert model.foot_position(g.states[0][-1][:nq])[1] == pytest.approx(r, abs=1e-12)
    assert model.foot_position(g.states[2][0][:nq])[1] == pytest.approx(r, abs=1e-12)
    c = model.contact_constraints(g.states[1][0][:nq], 0.0)[0]
    for x in g.states[1]:
        np.testing.assert_allclose(model.contact_constraints(x[:nq], c), 0.0, atol=1e-12)
        np.testing.assert_allclose(model.contact_jacobian(x[:nq]) @ x[nq:], 0.0, atol=1e-12)
    assert start[nq + kn.Q_Y] == 0.0 and start[kn.Q_X] == 0.0


def test_a_certificate_failure_refines_only_what_can_help():
    """Nodes missed: twice the steps there; a constraint or bound failing between the
    samples: twice the samples everywhere; anything else (the energy balance): no
    re-solve."""
    from monoped.discretization import finer_discretization
    from shooting.result import Result

    _, nlp, _ = stride_point("PEA", "SEA", n_steps=(4, 4, (4, 9, 4)), path_samples=3,
                             path_stride=4)

    def cert(**failed):
        checks = {"energy_balance": {"passed": "energy" not in failed}}
        checks.update({k: {"passed": False, "phase": ph} for k, ph in failed.items()
                       if k != "energy"})
        return Result(success=False, checks=checks, reasons=[])

    finer = finer_discretization(nlp, cert(node_states="descent"))
    assert finer.n_steps == (8, 4, (4, 9, 4)) and finer.path_samples == (3, 3, 3)
    finer = finer_discretization(nlp, cert(state_bounds="ascent"))
    assert finer.n_steps == (7, 7, (7, 9, 7)) and finer.path_samples == (6, 6, 6)
    finer = finer_discretization(nlp, cert(path_constraints="stance", node_states="ascent"))
    assert finer.n_steps == (7, 7, (8, 18, 8)) and finer.path_samples == (6, 6, 6)
    assert finer_discretization(nlp, cert(energy=True, node_states="descent")) is None
    # stance ended early in the re-simulation: everything finer, stance's samples too
    early = cert(switching_times=None)
    early.checks["switching_times"].update(simulated=[0.3, 0.5], nlp=[0.3, 0.9],
                                           tolerance=1e-6)
    finer = finer_discretization(nlp, early)
    assert finer.n_steps == (8, 8, (8, 18, 8)) and finer.path_samples == (3, 6, 3)


def test_touchdown_row_holds_the_foot_descending_by_the_margin():
    """The NLP's `touchdown_descending` row is the foot's vertical velocity at the last
    descent node (the guard's rate: its gradient times the node's velocities), bounded
    above by -touchdown_speed (section 4: the foot descending at touchdown)."""
    model, nlp, w = stride_point("SEA", "PEA")
    row = nlp.row_names.index("touchdown_descending[0]")
    assert nlp.cl[row] == -np.inf
    assert nlp.cu[row] == pytest.approx(-StrideSpec().touchdown_speed)
    x = nlp.unpack(w).states[0][-1]
    nq = model.nq
    foot = lambda q: model.foot_position(q)[1]           # noqa: E731
    rate = central_fd(lambda q: np.array([foot(q)]), x[:nq].copy())[0] @ x[nq:]
    assert nlp.evaluate(w, derivatives=False).g[row] == pytest.approx(rate, rel=1e-7)


@pytest.mark.parametrize(("hip", "leg"), [("PEA", "SEA"), ("SEA", "PEA")])
def test_every_stride_kernel_passes_the_librarys_check(hip, leg):
    """shooting.check_ocp on the stride OCP: every hand-written kernel Jacobian (dynamics,
    costs, guards, impact, path and point constraints of the three phases) agrees with
    central differences at the guess's nodes and off them, and none reads past the end
    of its phase's data."""
    from shooting.check import check_ocp

    model, nlp, _ = stride_point(hip, leg)
    guess = hop_guess(model, 0.8, SMALL, HopGuess(flight_time=0.5, k_alpha=3.0))
    results = check_ocp(nlp.ocp, guess)
    assert len(results) >= 3 * 4
    assert all(r.points > 0 for r in results)
    failed = [r.table for r in results if not r.success]
    assert not failed, "\n".join(failed)

"""The condensed transcription (shooting.condensing) on the monoped stride.

* Its Jacobian, objective gradient and Hessian of the Lagrangian (condensed through the
  lifted block-wise exact Hessian and the matching conditions' adjoint) equal central
  finite differences of its own values, with steps per interval and sampled step
  constraints.
* At the point it stands for, the lifted NLP's matching conditions hold to round-off and
  its other constraints and objective are the condensed ones.
* Both transcriptions implement shooting.nlp.Nlp; the condensed one delegates nothing
  through __getattr__, and one evaluation integrates each shooting interval once.
"""

import numpy as np
from finite_differences import central_fd
from stride_points import SMALL, stride_point

from monoped import Monoped
from monoped.ocp import StrideSpec, stride_ocp
from shooting.condensing import CondensedShooting, transcribe
from shooting.guess import Multipliers
from shooting.layout import ShootingOptions
from shooting.nlp import Nlp

STEPS = (3, (3, 5, 4, 7), 4)


def condensed_point():
    _, lifted, w = stride_point("SEA", "SEA", seed=2, n_steps=STEPS, path_samples=2)
    spec = StrideSpec(velocity=0.8, intervals=SMALL, smoothing=0.05,
                      objective="positive_electrical_work")
    nlp = transcribe(stride_ocp(Monoped("SEA", "SEA"), spec),
                     ShootingOptions("rk4", STEPS, path_samples=2, transcription="condensed"))
    assert isinstance(nlp, CondensedShooting)
    return lifted, nlp, w[nlp.keep]


def dense_jacobian(nlp, ev):
    J = np.zeros((nlp.m, nlp.n))
    r, c = nlp.jacobian_structure()
    J[r, c] = ev.jac
    return J


def test_condensed_derivatives_match_finite_differences():
    """The condensed NLP's Jacobian, gradient and exact Hessian match central differences."""
    _, nlp, wc = condensed_point()
    # node states 1..N of every phase eliminated
    assert nlp.n == nlp.lifted.n - sum(lay.N * lay.nx for lay in nlp.lifted.layouts)
    ev = nlp.evaluate(wc)
    J = dense_jacobian(nlp, ev)
    fd = central_fd(lambda z: nlp.evaluate(z, derivatives=False).g, wc)
    assert np.abs(J - fd).max() <= 1e-7 * max(1.0, np.abs(fd).max())
    fd_f = central_fd(lambda z: np.array([nlp.evaluate(z, derivatives=False).f]), wc)[0]
    np.testing.assert_allclose(ev.grad, fd_f, rtol=1e-6, atol=1e-8)

    rng = np.random.default_rng(1)
    lam, sigma = rng.normal(size=nlp.m), 0.8
    hess = nlp.exact_hessian()
    H = np.zeros((nlp.n, nlp.n))
    r, c = hess.structure()
    H[r, c] = hess.values(wc, lam, sigma)
    H = H + np.tril(H, -1).T

    def lagrangian_gradient(z):
        e = nlp.evaluate(z, True)
        return sigma * e.grad + dense_jacobian(nlp, e).T @ lam

    fd_h = central_fd(lagrangian_gradient, wc, rel=1e-5)
    fd_h = 0.5 * (fd_h + fd_h.T)
    free = np.ix_(nlp.lower < nlp.upper, nlp.lower < nlp.upper)
    assert np.abs(H[free] - fd_h[free]).max() <= 1e-5 * np.abs(fd_h[free]).max()


def test_condensed_point_is_a_consistent_lifted_point():
    """A condensed point lifts to a lifted point that closes the matching rows, same f and g."""
    lifted, nlp, wc = condensed_point()
    w = nlp.lifted_point(wc)
    ev_l = lifted.evaluate(w, derivatives=False)
    ev_c = nlp.evaluate(wc, derivatives=False)
    assert np.abs(ev_l.g[nlp.match]).max() <= 1e-13
    np.testing.assert_allclose(ev_c.g[:nlp.other.size], ev_l.g[nlp.other], rtol=0, atol=0)
    np.testing.assert_allclose(ev_c.g[nlp.other.size:], w[nlp.elim[nlp.bounded]])
    assert ev_c.f == ev_l.f
    assert nlp.row_names[:nlp.other.size] == [lifted.row_names[i] for i in nlp.other]


def test_condensed_multipliers_carry_over_as_the_lifted_ones():
    """A re-solve on more steps and samples carries the condensed NLP's multipliers over
    as the lifted NLP carries its own (the step samples by position, the rest by name):
    the condensed rows are the lifted NLP's non-matching rows, then the state bounds."""
    lifted, nlp, wc = condensed_point()
    finer_steps = (6, (6, 10, 8, 14), 8)
    spec = StrideSpec(velocity=0.8, intervals=SMALL, smoothing=0.05,
                      objective="positive_electrical_work")
    ocp = stride_ocp(Monoped("SEA", "SEA"), spec)
    finer = transcribe(ocp, ShootingOptions("rk4", finer_steps, path_samples=4,
                                            transcription="condensed"))
    finer_lifted = transcribe(ocp, ShootingOptions("rk4", finer_steps, path_samples=4))
    assert finer.m != nlp.m
    rng = np.random.default_rng(5)
    lam = rng.normal(size=lifted.m)
    sol_l = lifted.unpack(nlp.lifted_point(wc))
    sol_l.multipliers = Multipliers(lam, np.zeros(lifted.n), np.zeros(lifted.n), 1e-7)
    sol_l.layout = lifted.layout_key
    lam_c = np.concatenate([lam[nlp.other], rng.normal(size=nlp.bounded.size)])
    sol_c = nlp.unpack(wc)
    sol_c.multipliers = Multipliers(lam_c, np.zeros(nlp.n), np.zeros(nlp.n), 1e-7)
    sol_c.layout = nlp.layout_key
    moved_l = finer_lifted.transfer(lifted, sol_l).multipliers.constraints
    moved_c = finer.transfer(nlp, sol_c).multipliers.constraints
    assert finer.transfer(nlp, sol_c).layout == finer.layout_key
    np.testing.assert_array_equal(moved_c[:finer.other.size], moved_l[finer.other])
    np.testing.assert_array_equal(moved_c[finer.other.size:], lam_c[nlp.other.size:])


def test_condensed_shooting_delegates_nothing_silently():
    """CondensedShooting has no __getattr__: a lifted-only member (pcols) is reached only
    through its explicit ``lifted``."""
    assert all("__getattr__" not in vars(k) for k in CondensedShooting.__mro__)
    lifted, nlp, _ = condensed_point()
    assert not hasattr(nlp, "pcols")
    np.testing.assert_array_equal(nlp.lifted.pcols, lifted.pcols)
    assert lifted.lifted is lifted


def test_both_transcriptions_implement_the_nlp_protocol():
    """MultipleShooting and CondensedShooting are Nlp's, each defining every member the
    protocol only declares (the written-once methods are inherited from it)."""
    written_once = {"clip_to_bounds", "violations", "binding", "transfer"}
    declared = {name for name, value in vars(Nlp).items()
                if not name.startswith("_") and (callable(value) or isinstance(value, property))
                } - written_once
    lifted, nlp, _ = condensed_point()
    for obj in (lifted, nlp):
        assert isinstance(obj, Nlp)
        for name in declared:
            assert getattr(type(obj), name) is not vars(Nlp)[name], (type(obj), name)
        for name in Nlp.__annotations__:
            assert hasattr(obj, name), (type(obj), name)
    assert declared >= {"evaluate", "jacobian_structure", "exact_hessian", "pack", "unpack",
                        "layout_key", "lifted", "set_proximal", "variable_name"}


def test_a_condensed_evaluation_integrates_each_interval_once():
    """A condensed evaluation with derivatives integrates every shooting interval once (one
    chained integration per phase), and its lifted evaluation is bit for bit the lifted
    NLP's at the simulated point; its Hessian integrates no interval again."""
    _, nlp, wc = condensed_point()
    lifted = nlp.lifted
    before = dict(lifted.stats)
    ev = nlp.evaluate(wc)
    assert lifted.stats["intervals"] - before["intervals"] == sum(lay.N for lay in nlp.layouts)
    assert lifted.stats["integrations"] - before["integrations"] == len(nlp.layouts)
    assert lifted.stats["evaluations"] - before["evaluations"] == 1
    hess = nlp.exact_hessian()
    hess.values(wc, np.ones(nlp.m), 1.0)
    assert lifted.stats["intervals"] - before["intervals"] == sum(lay.N for lay in nlp.layouts)
    # a fresh lifted NLP at that point: its matching rows are exactly 0, all else the same
    w = ev.condensed["lifted_w"]
    fresh = transcribe(lifted.ocp, lifted.options).evaluate(w)
    lev = ev.condensed["lifted"]
    assert not np.any(fresh.g[nlp.match])
    for a, b in ((fresh.g, lev.g), (fresh.jac, lev.jac), (fresh.grad, lev.grad)):
        assert np.array_equal(a, b)
    assert fresh.f == lev.f

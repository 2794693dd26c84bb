"""The discrete adjoint (shooting/_adjoint.py) is the transpose of the forward sensitivity
of the same fixed-step integration: for random weights on the end state, the
quadratures and the states after every step, its gradient equals the weighted forward
sensitivities to round-off, on every phase of the monoped stride (flight with a
quadrature, constrained stance) and for every scheme, with per-interval step counts.
"""

import numpy as np
import pytest
from stride_points import stride_point

from shooting.integrate import integrate_intervals, interval_gradients


@pytest.mark.parametrize("method", ["rk4", "rk8"])
@pytest.mark.parametrize(("hip", "leg"), [("PEA", "SEA"), ("SEA", "PEA")])
def test_adjoint_gradient_is_the_transposed_forward_sensitivity(method, hip, leg):
    """The discrete adjoint's interval gradients equal the forward sensitivities, transposed."""
    _, nlp, w = stride_point(hip, leg, seed=3)
    rng = np.random.default_rng(11)
    for lay in nlp.layouts:
        sysm = lay.system
        nx, nu, npar = sysm.nx, sysm.nu, nlp.np
        M = 5
        steps = np.array([3, 7, 1, 4, 6])
        X0 = w[lay.xcols[np.arange(M) % lay.N]] + 1e-3 * rng.normal(size=(M, nx))
        U0, U1 = rng.normal(size=(M, nu)), rng.normal(size=(M, nu))
        P = np.tile(w[nlp.pcols], (M, 1)) * (1 + 0.01 * rng.normal(size=(M, npar)))
        H = 0.05 + 0.05 * rng.random(M)
        T0 = rng.random(M)
        r = integrate_intervals(sysm, X0, U0, U1, P, H, T0, method=method, n_steps=steps,
                                sensitivities=True, step_sensitivities=True)
        assert r.success
        lam = rng.normal(size=(M, nx))
        wq = rng.normal(size=sysm.nquad)
        inj = rng.normal(size=r.x_steps.shape)
        for i, n in enumerate(steps):
            inj[i, n + 1:] = 0.0        # beyond the interval's last step: padding
        G = interval_gradients(sysm, r.x_steps, U0, U1, P, H, T0, lam, method=method,
                               n_steps=steps, w_q=wq, inj=inj)
        ref = np.einsum("mx,mxz->mz", lam, r.jac)
        if sysm.nquad:
            ref += np.einsum("q,mqz->mz", wq, r.jac_q)
        for i, n in enumerate(steps):
            ref[i] += np.einsum("kx,kxz->z", inj[i, :n + 1], r.jac_steps[i, :n + 1])
        scale = np.abs(ref).max()
        np.testing.assert_allclose(G, ref, atol=1e-11 * scale, rtol=0)
        assert scale > 1e-3          # the weights do reach every phase's gradient


def test_adjoint_refuses_an_adaptive_scheme():
    """The adjoint needs fixed step counts: an error-controlled scheme is refused."""
    _, nlp, w = stride_point("PEA", "SEA")
    lay = nlp.layouts[0]
    with pytest.raises(ValueError, match="fixed step counts"):
        interval_gradients(lay.system, np.zeros((1, 2, lay.nx)), np.zeros((1, 2)),
                           np.zeros((1, 2)), np.zeros((1, nlp.np)), [0.1], [0.0],
                           np.zeros(lay.nx), method="dopri5", n_steps=None)


@pytest.mark.parametrize(("n_steps", "samples", "stride"),
                         [(3, None, None), ((3, (3, 5, 4, 9), 4), 2, 3)])
def test_compiled_hessian_blocks_equal_those_from_forward_sensitivities(n_steps, samples,
                                                                        stride):
    """The interval blocks of the compiled core (one adjoint sweep per perturbed copy, the
    step constraints linearized at the copy's steps) equal the finite differences of the
    gradients from the forward sensitivities (matching rows, Lagrange term, step
    constraints), with one thread and with two sharing a phase."""
    from dataclasses import replace

    from shooting.hessian import BlockHessian
    from shooting.transcription import MultipleShooting

    _, nlp, w = stride_point("SEA", "SEA", seed=2, n_steps=n_steps, path_samples=samples,
                             path_stride=stride)
    lam = np.random.default_rng(7).normal(size=nlp.m)
    hb = BlockHessian(nlp)
    threaded = BlockHessian(MultipleShooting(nlp.ocp, replace(nlp.options, threads=2)))
    for lay in nlp.layouts:
        fwd = hb._interval_blocks(lay, w, lam, 0.3, route="forward")
        cmp = hb._interval_blocks(lay, w, lam, 0.3)
        # the same differences of gradients that agree to round-off (1e-13 of |G|),
        # divided by steps of 1e-7 of the variables' scales
        np.testing.assert_allclose(cmp, fwd, atol=1e-5 * np.abs(fwd).max(), rtol=0)
        np.testing.assert_array_equal(threaded._interval_blocks(threaded.nlp.layouts[
            lay.index], w, lam, 0.3), cmp)

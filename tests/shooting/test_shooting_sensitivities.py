"""Every sensitivity block (x0, u0, u1, p, h, t0; end state and quadratures) equals central
finite differences of the same integrator to 1e-6 relative, for each scheme.

Nonlinear, non-autonomous damped driven pendulum with parameters. Adaptive schemes are
differenced with their accepted step sequence frozen (``grid=`` replay), which is what the
internal numerical differentiation computes. Also: the batch entry equals interval calls.
"""

import numpy as np
import pytest
from finite_differences import central_fd

from shooting import OdeSystem, integrate_interval, integrate_phase
from shooting.examples import pendulum_quad, pendulum_rhs

SYS = OdeSystem(pendulum_rhs, 2, 1, data=np.array([0.3]), quad=pendulum_quad, nquad=2)
X0 = np.array([0.9, -0.4])
U0, U1 = np.array([0.5]), np.array([-0.7])
P = np.array([1.3, 0.15, 0.8])
H, T0 = 2.1, 0.35


def _z():
    return np.concatenate([X0, U0, U1, P, [H, T0]])


def _run(z, sens=False, **kw):
    return integrate_interval(SYS, z[:2], z[2:3], z[3:4], z[4:7], z[7], z[8],
                              sensitivities=sens, **kw)



def assert_blocks_close(jac, fd, columns, rtol=1e-6, what="x"):
    scale = max(1.0, np.abs(fd).max())
    for name, cols in columns.items():
        err = np.abs(jac[..., cols] - fd[..., cols]).max()
        assert err <= rtol * scale, f"d {what} / d {name}: error {err:.2e} (scale {scale:.2e})"


SCHEMES = [
    ("rk4", {"n_steps": 30}),
    ("rkf45", {"n_steps": 12}),
    ("dopri5", {"n_steps": 12}),
    ("rkf45", {"rtol": 1e-7, "atol": 1e-9}),
    ("dopri5", {"rtol": 1e-7, "atol": 1e-9}),
]


@pytest.mark.parametrize("method,kw", SCHEMES)
def test_every_block_matches_central_fd(method, kw):
    """Every sensitivity block (x0, u0, u1, p, h, t0) matches central FD of the integrator."""
    r = _run(_z(), sens=True, method=method, **kw)
    assert r.success
    frozen = {"grid": r.s_steps} if "rtol" in kw else kw
    if "rtol" in kw:
        assert r.n_steps > 3
    fd = central_fd(lambda z: np.concatenate([(rr := _run(z, method=method, **frozen)).x,
                                              rr.q]), _z())
    assert_blocks_close(r.jac, fd[:2], r.columns, what="x")
    assert_blocks_close(r.jac_q, fd[2:], r.columns, what="q")


def test_adaptive_run_equals_its_replay():
    """Replaying the accepted grid reproduces the adaptive result (frozen step control)."""
    r = _run(_z(), sens=True, method="dopri5", rtol=1e-6, atol=1e-8)
    rr = _run(_z(), sens=True, method="dopri5", grid=r.s_steps)
    np.testing.assert_allclose(rr.x, r.x, rtol=0, atol=1e-14)
    np.testing.assert_allclose(rr.jac, r.jac, rtol=0, atol=1e-13)


def test_plain_and_sensitivity_runs_agree():
    """Turning sensitivities on changes neither the steps nor the end state."""
    a = _run(_z(), sens=True, method="dopri5", rtol=1e-8)
    b = _run(_z(), sens=False, method="dopri5", rtol=1e-8)
    assert a.n_steps == b.n_steps
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_allclose(a.q, b.q, rtol=1e-14, atol=0)


def test_batch_entry_equals_interval_calls():
    """integrate_phase (all intervals, one jitted call) gives the interval results."""
    rng = np.random.default_rng(1)
    N = 4
    X0s = X0 + 0.1 * rng.normal(size=(N, 2))
    U = rng.normal(size=(N + 1, 1))
    Hs = np.array([0.3, 0.5, 0.2, 0.4])
    T0s = np.concatenate([[0.0], np.cumsum(Hs)[:-1]])
    for kw in ({"method": "rk4", "n_steps": 8}, {"method": "dopri5", "rtol": 1e-9}):
        b = integrate_phase(SYS, X0s, U, P, Hs, T0s, **kw)
        assert b.success
        for i in range(N):
            r = integrate_interval(SYS, X0s[i], U[i], U[i + 1], P, Hs[i], T0s[i], **kw)
            np.testing.assert_allclose(b.x[i], r.x, rtol=0, atol=1e-15)
            np.testing.assert_allclose(b.jac[i], r.jac, rtol=0, atol=1e-15)
            np.testing.assert_allclose(b.jac_q[i], r.jac_q, rtol=0, atol=1e-15)
            assert b.n_steps[i] == r.n_steps


@pytest.mark.parametrize("method,kw", [("rk4", {"n_steps": 10}), ("dopri5", {"rtol": 1e-7})])
def test_step_sensitivities_match_fd_at_every_step(method, kw):
    """States on the integrator's own steps (for path constraints between nodes) and their
    stored derivatives: jac_steps[k] = d x_steps[k] / dz, by FD on the frozen grid."""
    r = _run(_z(), sens=True, method=method, step_sensitivities=True, **kw)
    frozen = {"grid": r.s_steps}
    fd = central_fd(lambda z: _run(z, method=method, **frozen).x_steps, _z())
    assert r.jac_steps.shape == (r.n_steps + 1, 2, 9)
    np.testing.assert_allclose(r.jac_steps[-1], r.jac, rtol=0, atol=1e-15)
    for k in range(r.n_steps + 1):
        assert_blocks_close(r.jac_steps[k], fd[k], r.columns, what=f"x_steps[{k}]")


@pytest.mark.parametrize("method,kw", [("rk4", {"n_steps": 3}), ("dopri5", {})])
def test_zero_duration_interval(method, kw):
    """h = 0: x = x0, dx/dx0 = I, and dx/dh = int_0^1 f(t0, x0, u(s), p) ds (u linear)."""
    r = integrate_interval(SYS, X0, U0, U1, P, 0.0, T0, method=method, **kw)
    assert r.success
    np.testing.assert_array_equal(r.x, X0)
    np.testing.assert_array_equal(r.x_dx0, np.eye(2))
    f = np.zeros(2)
    pendulum_rhs(T0, X0, 0.5 * (U0 + U1), P, SYS.data, f, np.zeros((2, 7)), False)
    np.testing.assert_allclose(r.x_dh, f, rtol=1e-14)   # f is affine in u


def test_step_limit_is_reported():
    """Running out of max_steps is a reported failure with the step count."""
    r = integrate_interval(SYS, X0, U0, U1, P, 50.0, method="dopri5", max_steps=10)
    assert r.status == -1 and not r.success and r.n_steps == 10 and r.s < 1.0
    assert "steps" in r.message

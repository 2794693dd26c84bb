"""The Python layer of integrate_interval / integrate_phase: memoized preparation must never
serve one configuration's data to another, inputs of any array flavour give the same result,
and the results a caller gets back are their own (no shared, cached buffers)."""

import numpy as np
import pytest

from shooting import (
    RK4,
    Guard,
    OdeSystem,
    Tableau,
    integrate_interval,
    integrate_phase,
    kernel_ref,
)
from shooting.contract import kernel_address
from shooting.examples import (
    ball_ground_guard,
    ball_rhs,
    linear_data,
    linear_rhs,
    pendulum_quad,
    pendulum_rhs,
)

NX, NU, NP = 3, 2, 2


def _linear(seed: int = 4) -> tuple:
    rng = np.random.default_rng(seed)
    data = linear_data(rng.normal(size=(NX, NX)) * 0.6, rng.normal(size=(NX, NU)),
                       rng.normal(size=(NX, NP)), rng.normal(size=NX))
    sys_ = OdeSystem(linear_rhs, NX, NU, data=data)
    return sys_, rng.normal(size=NX), rng.normal(size=NU), rng.normal(size=NU), \
        rng.normal(size=NP)


def test_repeated_calls_identical():
    """Second and later calls (memoized scheme, grid, kernels, layout) repeat the first."""
    sys_, x0, u0, u1, p = _linear()
    for kw in ({}, {"method": "rk4", "n_steps": 7}, {"method": "rkf45"},
               {"method": "dopri5", "n_steps": 3, "step_sensitivities": True}):
        a = integrate_interval(sys_, x0, u0, u1, p, 0.8, 0.1, **kw)
        b = integrate_interval(sys_, x0, u0, u1, p, 0.8, 0.1, **kw)
        assert list(a.keys()) == list(b.keys())
        for k, v in a.items():
            if isinstance(v, np.ndarray):
                np.testing.assert_array_equal(v, b[k], err_msg=k)
            else:
                assert v == b[k], k


def test_n_steps_grids_are_not_confused():
    """Memoized uniform grids of different step counts never mix: same result as a given grid."""
    sys_, x0, u0, u1, p = _linear()
    for n in (3, 5, 3, 1, 5):
        r = integrate_interval(sys_, x0, u0, u1, p, 0.8, method="rk4", n_steps=n)
        assert r.n_steps == n
        np.testing.assert_array_equal(r.s_steps, np.linspace(0.0, 1.0, n + 1))
        ref = integrate_interval(sys_, x0, u0, u1, p, 0.8, method="rk4",
                                 grid=np.linspace(0.0, 1.0, n + 1))
        np.testing.assert_array_equal(r.x, ref.x)
        np.testing.assert_array_equal(r.jac, ref.jac)


def test_results_are_owned_by_the_caller():
    """Writing into a result (its step grid, columns, arrays) changes no later call."""
    sys_, x0, u0, u1, p = _linear()
    a = integrate_interval(sys_, x0, u0, u1, p, 0.8, method="rk4", n_steps=4)
    a.s_steps[:] = -1.0
    a.x[:] = np.nan
    a.columns["x0"] = slice(0, 0)
    b = integrate_interval(sys_, x0, u0, u1, p, 0.8, method="rk4", n_steps=4)
    np.testing.assert_array_equal(b.s_steps, np.linspace(0.0, 1.0, 5))
    assert np.isfinite(b.x).all()
    assert b.columns["x0"] == slice(0, NX)


def test_custom_tableau_objects_are_told_apart():
    """Two Tableau objects (even with the same name) are two schemes."""
    sys_, x0, u0, u1, p = _linear()
    # Heun's method under RK4's name: same size arrays, different scheme.
    heun = Tableau("RK4", np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([0.5, 0.5]),
                   np.array([0.0, 1.0]), np.zeros(3),
                   np.array([[1.0, -0.5], [0.0, 0.5], [0.0, 0.0]]), 2, 0)
    r4 = integrate_interval(sys_, x0, u0, u1, p, 0.8, method=RK4, n_steps=4)
    r2 = integrate_interval(sys_, x0, u0, u1, p, 0.8, method=heun, n_steps=4)
    r4b = integrate_interval(sys_, x0, u0, u1, p, 0.8, method="rk4", n_steps=4)
    assert r2.nfev == 1 + 4 * 2 and r4.nfev == 1 + 4 * 4
    assert np.abs(r2.x - r4.x).max() > 1e-8
    np.testing.assert_array_equal(r4.x, r4b.x)
    with pytest.raises(ValueError, match="no error estimate"):
        integrate_interval(sys_, x0, u0, u1, p, 0.8, method=heun)


def test_kernels_and_guards_are_told_apart():
    """Systems with other kernels, quadratures or guards get their own kernel addresses."""
    lin, x0, u0, u1, p = _linear()
    lin2, *_ = _linear(seed=5)
    a = integrate_interval(lin, x0, u0, u1, p, 0.8, method="rk4", n_steps=4)
    b = integrate_interval(lin2, x0, u0, u1, p, 0.8, method="rk4", n_steps=4)
    assert np.abs(a.x - b.x).max() > 1e-6          # same kernel, other data
    pend = OdeSystem(pendulum_rhs, 2, 1, data=np.array([0.5]))
    pq = OdeSystem(pendulum_rhs, 2, 1, data=np.array([0.5]), quad=pendulum_quad, nquad=2)
    xp, up, pp = np.array([0.3, 0.0]), np.ones(1), np.array([9.81, 0.1, 1.0])
    r1 = integrate_interval(pend, xp, up, up, pp, 0.5, method="rk4", n_steps=5)
    r2 = integrate_interval(pq, xp, up, up, pp, 0.5, method="rk4", n_steps=5)
    np.testing.assert_array_equal(r1.x, r2.x)
    np.testing.assert_array_equal(r1.jac, r2.jac)
    assert r1.q.shape == (0,) and r2.q.shape == (2,) and r2.q[0] != 0.0
    ball = OdeSystem(ball_rhs, 4, 2)
    xb, ub, pb = np.array([0.0, 1.0, 0.5, 0.0]), np.zeros(2), np.array([9.81, 0.0, 0.8])
    free = integrate_interval(ball, xb, ub, ub, pb, 1.0)
    hit = integrate_interval(ball, xb, ub, ub, pb, 1.0,
                             event=Guard(ball_ground_guard, direction=-1))
    free2 = integrate_interval(ball, xb, ub, ub, pb, 1.0)
    assert free.status == 0 and hit.status == 1 and free2.status == 0
    np.testing.assert_array_equal(free.x, free2.x)
    assert hit.t == pytest.approx(np.sqrt(2.0 / 9.81), abs=1e-10)


def test_input_flavours():
    """Lists, ints, strided views and 2-D vectors give the same result as float vectors."""
    sys_, x0, u0, u1, p = _linear()
    ref = integrate_interval(sys_, x0, u0, u1, p, 0.8, 0.2, method="rk4", n_steps=3)
    big = np.zeros((NX, 2))
    big[:, 0] = x0
    variants = [
        (list(x0), list(u0), list(u1), list(p)),
        (big[:, 0], u0.reshape(1, -1), u1.reshape(-1, 1), p[::-1][::-1]),
        (x0[None, :], tuple(u0), np.asfortranarray(u1[:, None]), np.ascontiguousarray(p)),
    ]
    for v in variants:
        r = integrate_interval(sys_, *v, 0.8, 0.2, method="rk4", n_steps=3)
        np.testing.assert_array_equal(r.x, ref.x)
        np.testing.assert_array_equal(r.jac, ref.jac)
    xi = np.array([1, 2, 3])
    a = integrate_interval(sys_, xi, u0, u1, p, 1, 0, method="rk4", n_steps=3)
    b = integrate_interval(sys_, xi.astype(float), u0, u1, p, 1.0, 0.0, method="rk4",
                           n_steps=3)
    np.testing.assert_array_equal(a.x, b.x)
    with pytest.raises(ValueError, match="x0 has length"):
        integrate_interval(sys_, x0[:2], u0, u1, p, 0.8)


def test_kernel_handles():
    """kernel_ref keeps working; kernel_address is its (stable) address."""
    ref = kernel_ref(linear_rhs)
    assert kernel_ref(linear_rhs) is ref
    assert kernel_address(linear_rhs) == ref.address == kernel_address(ref) > 0


def test_phase_repeats_intervals_after_interval_calls():
    """integrate_phase shares the memoized grids/kernels and still matches interval calls."""
    sys_, x0, u0, u1, p = _linear()
    X0 = np.vstack([x0, x0 + 0.1])
    U = np.vstack([u0, u1, u0])
    H, T0 = np.array([0.5, 0.7]), np.array([0.0, 0.5])
    for _ in range(2):
        ph = integrate_phase(sys_, X0, U, p, H, T0, method="rk4", n_steps=4)
        for i in range(2):
            r = integrate_interval(sys_, X0[i], U[i], U[i + 1], p, H[i], T0[i], method="rk4",
                                   n_steps=4)
            np.testing.assert_array_equal(ph.x[i], r.x)
            np.testing.assert_array_equal(ph.jac[i], r.jac)


def test_memo_caches_stay_bounded():
    """Tableau objects made per call do not pile up in the memoized schemes."""
    from shooting import integrate as integ

    sys_, x0, u0, u1, p = _linear()
    for _ in range(300):
        tab = Tableau("RK4", RK4.A.copy(), RK4.B.copy(), RK4.C.copy(), RK4.E.copy(),
                      RK4.P.copy(), 4, 0)
        r = integrate_interval(sys_, x0, u0, u1, p, 0.8, method=tab, n_steps=2,
                               sensitivities=False)
    ref = integrate_interval(sys_, x0, u0, u1, p, 0.8, method="rk4", n_steps=2,
                             sensitivities=False)
    np.testing.assert_array_equal(r.x, ref.x)
    assert len(integ._SCHEMES) <= 256

"""The jitted integration core, compiled eagerly against first-class kernel types.

See :mod:`shooting.integrate` for the problem, the Python API and why it is built this way.
"""

# ruff: noqa: ANN001, ANN201
# (numba kernels: argument types come from the eager signatures below, not annotations)

from __future__ import annotations

import warnings

import numpy as np
from numba import njit, types

from shooting._locate import crossed, event_correction, locate_event
from shooting._numba_compat import NumbaExperimentalFeatureWarning, allocation_free
from shooting._rk import control, error_norm, rk_quadrature, rk_sensitivity, rk_step
from shooting._types import BOOL, F64, I64, IMAT, IVEC, KERNEL, MAT, TEN3, TEN4, VEC
from shooting.contract import as_kernel

_EPS = float(np.finfo(float).eps)

# First-class function types are flagged experimental; they are what makes the cache work.
warnings.filterwarnings("ignore", category=NumbaExperimentalFeatureWarning)

def _core_jit(sig, allocates=True):
    """``@njit(sig, cache=True)``, compiled (or loaded) eagerly for that one signature;
    ``allocates=False``: :func:`~shooting._numba_compat.allocation_free`.

    The cache is keyed on all of ``shooting``'s sources (:mod:`shooting.jitcache`): the core
    compiles in the code of ``_rk.py``, ``_locate.py`` and ``contract.py``.
    """
    def wrap(fn):
        disp = (njit(cache=True) if allocates else allocation_free())(fn)
        disp.compile(sig.args)
        disp.disable_compile()
        return disp
    return wrap



@_core_jit(F64(KERNEL, F64, F64, VEC, VEC, VEC, VEC, VEC, VEC, VEC, VEC, VEC, MAT, F64, F64,
               F64), allocates=False)
def _initial_step(rhs, t0, h, x, f0, u0, u1, p, data, xs, f1, u, jac, rtol, atol, err_exp):
    """First step in s by Hairer's rule (as scipy's ``select_initial_step``), at most 1."""
    nx = x.shape[0]
    d0 = 0.0
    d1 = 0.0
    for k in range(nx):
        sc = atol + rtol * abs(x[k])
        d0 += (x[k] / sc) ** 2
        d1 += (h * f0[k] / sc) ** 2
    d0 = np.sqrt(d0 / nx)
    d1 = np.sqrt(d1 / nx)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, 1.0)
    for k in range(nx):
        xs[k] = x[k] + h0 * h * f0[k]
    control(u0, u1, h0, u)
    rhs(t0 + h * h0, xs, u, p, data, f1, jac, False)
    d2 = 0.0
    for k in range(nx):
        sc = atol + rtol * abs(x[k])
        d2 += (h * (f1[k] - f0[k]) / sc) ** 2
    d2 = np.sqrt(d2 / nx) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (-err_exp)
    return min(100.0 * h0, h1, 1.0)


_CORE_SIG = types.void(
    IVEC,                                 # kernel addresses [rhs, quad, guard]
    MAT, VEC, VEC, VEC, MAT,                  # A, B, C, E, P
    BOOL, VEC, F64, F64, F64, I64, F64,  # adaptive, grid, rtol, atol, ds0, max_steps, err_exp
    I64, BOOL,                              # guard direction, terminal
    F64, F64, VEC, VEC, VEC, VEC, VEC,          # t0, h, x0, u0, u1, p, data
    BOOL,                                  # want_sens
    VEC, VEC, MAT, MAT,                      # x_out, q_out, S_out, SQ_out
    VEC, MAT, TEN3,                         # s_steps, x_steps, S_steps
    MAT, VEC, IVEC,                         # ev (me, 2 + nx), dte (nz,), stats
)


@allocation_free()
def march(rhs, quad, guard, tableau, adaptive, grid, rtol, atol, first_step, err_exp,
          direction, terminal, t0, h, x0, u0, u1, p, data, want_sens, outputs, work):
    """The stepping loop of :func:`integrate_core`: ``tableau`` (A, B, C, E, P),
    ``outputs`` the interval's (x_out, q_out, S_out, SQ_out, s_steps, x_steps, S_steps,
    ev, dte, stats: :func:`integrate_core`'s), ``work`` the work arrays of
    :func:`workspace`.

    Sets S, SQ, Q and dte_w itself; everything else is written before it is read, so one
    workspace serves all intervals of a batch.
    """
    A, B, C, E, P = tableau
    x_out, q_out, S_out, SQ_out, s_steps, x_steps, S_steps, ev, dte, stats = outputs
    F, J, F2, J2, x, xn, xs, u, f, S, SQ, Q, dK, dX, fq, Jq, dKq, gout, gjac, dte_w = work
    ns = B.shape[0]
    nx = x0.shape[0]
    nu = u0.shape[0]
    npar = p.shape[0]
    nq = q_out.shape[0]
    nz = nx + 2 * nu + npar + 2
    use_guard = ev.shape[0] > 0
    store_sens = S_steps.shape[0] > 0
    n_cap = s_steps.shape[0] - 1

    for k in range(nx):
        x[k] = x0[k]
        for c in range(S.shape[1]):
            S[k, c] = 0.0
        S[k, k] = 1.0
    for r in range(nq):
        Q[r] = 0.0
        for c in range(SQ.shape[1]):
            SQ[r, c] = 0.0
    for c in range(dte_w.shape[0]):
        dte_w[c] = 0.0

    nfev = 1
    njev = 1 if want_sens else 0
    nrej = 0
    nev = 0
    status = 0
    control(u0, u1, 0.0, u)
    rhs(t0, x, u, p, data, f, J[0], want_sens)
    for k in range(nx):
        F[0, k] = f[k]
    g_prev = 0.0
    if use_guard:
        guard(t0, x, u, p, data, gout, gjac, False)
        g_prev = gout[0]

    s = 0.0
    n = 0
    s_steps[0] = 0.0
    for k in range(nx):
        x_steps[0, k] = x[k]
    if store_sens:
        for k in range(nx):
            for c in range(nz):
                S_steps[0, k, c] = S[k, c]
    ds = 0.0
    if adaptive:
        if first_step > 0.0:
            ds = min(first_step, 1.0)
        else:
            ds = _initial_step(rhs, t0, h, x, f, u0, u1, p, data, xs, xn, u, J2[0], rtol, atol,
                               err_exp)
            nfev += 1
    while True:
        if adaptive:
            if s >= 1.0:
                break
            if n >= n_cap:
                status = -1
                break
            # Snap onto s = 1 rather than leave a sliver step of round-off size.
            if s + ds >= 1.0 - 1e-12:
                ds = 1.0 - s
        else:
            if n >= grid.shape[0] - 1:
                break
            s = grid[n]
            ds = grid[n + 1] - grid[n]
        rejected = False
        fac = 1.0
        while True:
            rk_step(rhs, A, B, C, t0, h, s, ds, x, u0, u1, p, data, F, J, xn, u, f, want_sens)
            nfev += ns
            if want_sens:
                njev += ns
            if not adaptive:
                break
            err = error_norm(E, F, h, ds, x, xn, rtol, atol, xs)
            if err < 1.0:
                fac = 10.0 if err == 0.0 else min(10.0, 0.9 * err ** err_exp)
                if rejected:
                    fac = min(fac, 1.0)
                break
            if not np.isfinite(err):
                err = 1e10
            ds *= max(0.2, 0.9 * err ** err_exp)
            rejected = True
            nrej += 1
            if ds < 10.0 * _EPS * max(1.0, s):
                status = -2
                break
        if status != 0:
            break

        hit = False
        if use_guard:
            control(u0, u1, s + ds, u)
            guard(t0 + h * (s + ds), xn, u, p, data, gout, gjac, False)
            g_new = gout[0]
            if crossed(g_prev, g_new, direction):
                tau = locate_event(rhs, guard, A, B, C, P, t0, h, s, ds, x, g_prev, g_new, u0,
                                   u1, p, data, F, F2, J2, xs, u, f, gout, gjac)
                if terminal:
                    hit = True
                    ds = tau
                    rk_step(rhs, A, B, C, t0, h, s, ds, x, u0, u1, p, data, F, J, xn, u, f,
                            want_sens)
                    nfev += ns
                elif nev < ev.shape[0]:
                    # _g_at left the state of the truncated step in xs.
                    ev[nev, 0] = s + tau
                    ev[nev, 1] = t0 + h * (s + tau)
                    for k in range(nx):
                        ev[nev, 2 + k] = xs[k]
                    nev += 1
            g_prev = g_new

        if want_sens:
            for k in range(nx):
                S[k, nz] = 0.0
            for r in range(nq):
                SQ[r, nz] = 0.0
            rk_sensitivity(quad, A, B, C, t0, h, s, ds, x, u0, u1, p, data, F, J, S, SQ, dK,
                           dX, xs, u, fq, Jq, dKq, Q, hit)
        elif nq > 0:
            rk_quadrature(quad, A, B, C, t0, h, s, ds, x, u0, u1, p, data, F, xs, u, fq, Jq, Q)
        s = s + ds
        finite = True
        for k in range(nx):
            x[k] = xn[k]
            finite = finite and np.isfinite(xn[k])
        n += 1
        if not finite:
            status = -2
            break
        if hit:
            status = 1
            ev[0, 0] = s
            ev[0, 1] = t0 + h * s
            for k in range(nx):
                ev[0, 2 + k] = x[k]
            nev = 1
            if want_sens:
                denom = event_correction(guard, t0, h, s, x, u0, u1, p, data, S, SQ, dte_w, u,
                                         gout, gjac)
                if denom == 0.0:
                    status = -3
        for k in range(nx):
            F[0, k] = F[ns, k]
        if want_sens:
            for k in range(nx):
                for c in range(J.shape[2]):
                    J[0, k, c] = J[ns, k, c]
        s_steps[n] = s
        for k in range(nx):
            x_steps[n, k] = x[k]
        if store_sens:
            for k in range(nx):
                for c in range(nz):
                    S_steps[n, k, c] = S[k, c]
        if hit:
            break
        if adaptive:
            ds *= fac
    for k in range(nx):
        x_out[k] = x[k]
        for c in range(nz):
            S_out[k, c] = S[k, c]
    for r in range(nq):
        q_out[r] = Q[r]
        for c in range(nz):
            SQ_out[r, c] = SQ[r, c]
    for c in range(nz):
        dte[c] = dte_w[c]
    stats[0] = status
    stats[1] = n
    stats[2] = nfev
    stats[3] = njev
    stats[4] = nrej
    stats[5] = nev


@njit(cache=True)
def workspace(ns, nx, nu, npar, nq, want_sens):
    """Work arrays of :func:`march`: F, J, F2, J2, x, xn, xs, u, f, S, SQ, Q, dK, dX, fq,
    Jq, dKq, gout, gjac, dte_w."""
    nz = nx + 2 * nu + npar + 2
    ncols = nz + 1
    ncolk = nx + nu + npar + 1
    # Stage Jacobians are written whole by the kernel before they are read (contract);
    # without sensitivities they are never read.
    J = np.zeros((ns + 1, nx, ncolk)) if want_sens else np.empty((ns + 1, nx, ncolk))
    return (np.zeros((ns + 1, nx)), J, np.zeros((ns + 1, nx)), np.empty((ns + 1, nx, ncolk)),
            np.empty(nx), np.empty(nx), np.empty(nx), np.empty(nu), np.empty(nx),
            np.zeros((nx, ncols)), np.zeros((nq, ncols)), np.zeros(nq),
            np.zeros((ns, nx, ncols)), np.zeros((nx, ncols)), np.zeros(nq),
            np.zeros((nq, ncolk)), np.zeros((nq, ncols)), np.zeros(1), np.zeros((1, ncolk)),
            np.zeros(nz))


@_core_jit(_CORE_SIG)
def integrate_core(kernels, A, B, C, E, P, adaptive, grid, rtol, atol, first_step,
                   max_steps, err_exp, direction, terminal, t0, h, x0, u0, u1, p, data,
                   want_sens, x_out, q_out, S_out, SQ_out, s_steps, x_steps, S_steps, ev, dte,
                   stats):
    """One interval; outputs are preallocated by the caller (shapes in :func:`_alloc`).

    ``ev.shape[0] == 0`` switches the guard off; ``S_steps.shape[0] == 0`` skips storing
    per-step sensitivities. stats = [status, n_steps, nfev, njev, n_rejected, n_events].
    ``kernels`` holds the addresses (:func:`shooting.contract.kernel_address`) of the rhs,
    quadrature and guard kernels.

    This part only allocates the work arrays; the stepping loop (:func:`march`) runs
    without reference counting.
    """
    ns = B.shape[0]
    nx = x0.shape[0]
    nu = u0.shape[0]
    npar = p.shape[0]
    nq = q_out.shape[0]
    march(as_kernel(kernels[0]), as_kernel(kernels[1]), as_kernel(kernels[2]),
          (A, B, C, E, P), adaptive, grid, rtol, atol, first_step, err_exp, direction,
          terminal, t0, h, x0, u0, u1, p, data, want_sens,
          (x_out, q_out, S_out, SQ_out, s_steps, x_steps, S_steps, ev, dte, stats),
          workspace(ns, nx, nu, npar, nq, want_sens))


_BATCH_SIG = types.void(
    IVEC, MAT, VEC, VEC, VEC, MAT,
    BOOL, VEC, IVEC, F64, F64, F64, I64, F64,
    I64, BOOL,
    VEC, VEC, MAT, MAT, VEC, VEC,  # t0s (N,), hs (N,), X0 (N, nx), U (N + 1, nu), p, data
    BOOL,
    MAT, MAT, TEN3, TEN3,                    # X_out, Q_out, S_out, SQ_out
    MAT, TEN3, TEN4,                        # s_steps (N, cap+1), x_steps, S_steps
    TEN3, MAT, IMAT,                        # ev (N, me, 2 + nx), dte (N, nz), stats (N, 6)
    BOOL,                                  # chained
)


@_core_jit(_BATCH_SIG)
def integrate_batch_core(kernels, A, B, C, E, P, adaptive, grid_flat, grid_ptr, rtol,
                         atol, first_step, max_steps, err_exp, direction, terminal, t0s, hs, X0,
                         U, p, data, want_sens, X_out, Q_out, S_out, SQ_out, s_steps, x_steps,
                         S_steps, ev, dte, stats, chained):
    """All intervals of a phase in one call: interval i runs from X0[i] with U[i] -> U[i+1]
    (``chained``: interval i > 0 from where interval i - 1 ended, X0[0] the phase's start).

    One workspace for all intervals (allocating it per interval cost ~1 us each).
    """
    rhs = as_kernel(kernels[0])
    quad = as_kernel(kernels[1])
    guard = as_kernel(kernels[2])
    w = workspace(B.shape[0], X0.shape[1], U.shape[1], p.shape[0], Q_out.shape[1], want_sens)
    for i in range(X0.shape[0]):
        grid = grid_flat[grid_ptr[i]:grid_ptr[i + 1]]
        x0 = X_out[i - 1] if chained and i > 0 else X0[i]
        march(rhs, quad, guard, (A, B, C, E, P), adaptive, grid, rtol, atol, first_step,
              err_exp, direction, terminal, t0s[i], hs[i], x0, U[i], U[i + 1], p, data,
              want_sens, (X_out[i], Q_out[i], S_out[i], SQ_out[i], s_steps[i], x_steps[i],
                          S_steps[i], ev[i], dte[i], stats[i]), w)

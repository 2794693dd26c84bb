"""The Hessian blocks of a phase's shooting intervals in one compiled call.

For interval i with inputs z = [x0 | u0 | u1 | p | h | t0] (as :mod:`shooting._rk`), the
part of the NLP's Lagrangian it carries is

    L_i(z) = lam_x[i] . x_end(z) + w_q . q(z) + sum over its sampled steps k of
             w_k . c_k(t_k, x_k(z), u_k, p)

(matching multipliers, the Lagrange integrand's weight, and the multiplier-weighted step
constraints). Its Hessian is the forward difference of its exact gradient along every
active column of z: per copy (the base point and one per active column) a plain fixed-step
integration, the step constraints' linearization at the copy's own step states, and one
backward sweep of the integrator's discrete adjoint (:func:`shooting._adjoint.sweep`).
Everything a copy needs stays in registers and work arrays of this call: no Python between
the copies, and an interval range per call, so that two threads can share a phase.

The step constraints arrive as *items*: one per (interval, step, kernel) where some
constraint on that kernel is sampled, with the weights ``samp_w`` on the kernel's outputs
(every constraint on the kernel, its multipliers scattered onto its rows), so a kernel
shared by several constraints is evaluated once per step and copy.
"""

# ruff: noqa: ANN001, ANN201
# (numba kernels: argument types come from the eager signature, not annotations)

from __future__ import annotations

import numpy as np
from numba import njit, types

from shooting._adjoint import sweep
from shooting._numba_compat import allocation_free
from shooting._rk import control, rk_step
from shooting._types import I64, IVEC, MAT, TEN3, VEC
from shooting.contract import as_kernel

_SIG = types.void(
    IVEC, IVEC, IVEC,             # [rhs, quad] addresses, step-kernel addresses, their n_out
    MAT, VEC, VEC,                # A, B, C
    VEC, IVEC,                   # grid_flat, grid_ptr (per interval)
    MAT, VEC,                    # Z (N, nz), data
    MAT, VEC,                    # lam_x (N, nx), w_q (nq,)
    IVEC, IVEC, IVEC, MAT,         # samp_ptr (N + 1,), samp_step, samp_kern (S,), samp_w (S, mo)
    IVEC, VEC,                   # active columns, delta (nz,)
    I64, I64, I64,                # nu, first, last interval of this call
    TEN3,                       # Hz (N, nz, nz) out
)


@allocation_free()
def _interval_copy(rhs, quad, ckern, cnout, A, B, C, grid, z, data, lam_x, w_q, samp_lo,
                   samp_hi, samp_step, samp_kern, samp_w, nx, nu, npar, g, xs, inj, F, J, Y,
                   Fb, xb, yb, u, fq, Jq, xn, f, kout, kjac):
    """The gradient (nz,) of L_i at one copy ``z`` into ``g`` (module docstring)."""
    ns = B.shape[0]
    n = grid.shape[0] - 1
    iu0, iu1, ip = nx, nx + nu, nx + 2 * nu
    ih = ip + npar
    it0 = ih + 1
    u0 = z[iu0:iu1]
    u1 = z[iu1:ip]
    p = z[ip:ih]
    h = z[ih]
    t0 = z[it0]
    for k in range(nx):
        xs[0, k] = z[k]
    control(u0, u1, 0.0, u)
    # every stage with its Jacobian, kept for the backward sweep (it calls the dynamics
    # no more: one kernel call per stage and copy instead of two)
    rhs(t0, xs[0], u, p, data, F[0, 0], J[0, 0], True)
    for j in range(n):
        if j > 0:
            for k in range(nx):
                F[j, 0, k] = F[j - 1, ns, k]
                for c in range(J.shape[3]):
                    J[j, 0, k, c] = J[j - 1, ns, k, c]
        s = grid[j]
        ds = grid[j + 1] - s
        rk_step(rhs, A, B, C, t0, h, s, ds, xs[j], u0, u1, p, data, F[j], J[j], xn, u, f,
                True)
        for k in range(nx):
            xs[j + 1, k] = xn[k]
    for j in range(n + 1):
        for k in range(nx):
            inj[j, k] = 0.0
    # direct (non-state) part of the step constraints' gradient, [u0 | u1 | p | h | t0]
    nd = 2 * nu + npar + 2
    direct = Fb[ns]
    for c in range(nd):
        direct[c] = 0.0
    for q in range(samp_lo, samp_hi):
        kk = samp_step[q]
        kid = samp_kern[q]
        kern = as_kernel(ckern[kid])
        m = cnout[kid]
        sk = grid[kk]
        control(u0, u1, sk, u)
        ko = kout[:m]
        kj = kjac[:m]
        kern(t0 + h * sk, xs[kk], u, p, data, ko, kj, True)
        for c in range(nx + nu + npar + 1):
            acc = 0.0
            for r in range(m):
                acc += samp_w[q, r] * kj[r, c]
            if c < nx:
                inj[kk, c] += acc
            elif c < nx + nu:
                a = c - nx
                direct[a] += (1.0 - sk) * acc
                direct[nu + a] += sk * acc
            elif c < nx + nu + npar:
                direct[2 * nu + c - nx - nu] += acc
            else:
                direct[2 * nu + npar] += sk * acc
                direct[2 * nu + npar + 1] += acc
    sweep(rhs, quad, A, B, C, grid, t0, h, xs, u0, u1, p, data, lam_x, w_q, inj, g, Y, F, J,
           True, Fb, xb, yb, u, fq, Jq)
    for c in range(nd):
        g[nx + c] += direct[c]


@njit(_SIG, cache=True, nogil=True)
def interval_hessians_core(kernels, ckern, cnout, A, B, C, grid_flat, grid_ptr, Z, data,
                           lam_x, w_q, samp_ptr, samp_step, samp_kern, samp_w, active, delta,
                           nu, first, last, Hz):
    """Hz[i] (nz, nz), the Hessian of L_i, for the intervals first <= i < last."""
    rhs = as_kernel(kernels[0])
    quad = as_kernel(kernels[1])
    ns = B.shape[0]
    N, nz = Z.shape
    nx = lam_x.shape[1]
    nq = w_q.shape[0]
    npar = nz - nx - 2 * nu - 2
    ncolk = nx + nu + npar + 1
    cap = 0
    for i in range(N):
        cap = max(cap, grid_ptr[i + 1] - grid_ptr[i])
    mo = 1
    for c in range(cnout.shape[0]):
        mo = max(mo, cnout[c])
    na = active.shape[0]
    xs = np.zeros((cap, nx))
    inj = np.zeros((cap, nx))
    F = np.zeros((cap, ns + 1, nx))
    J = np.zeros((cap, ns + 1, nx, ncolk))
    Y = np.zeros((ns, nx))
    Fb = np.zeros((ns + 1, max(nx, 2 * nu + npar + 2)))
    xb = np.zeros(nx)
    yb = np.zeros(nx)
    u = np.zeros(nu)
    fq = np.zeros(max(nq, 1))
    Jq = np.zeros((max(nq, 1), ncolk))
    is_active = np.zeros(nz, dtype=np.bool_)
    for ca in range(na):
        is_active[active[ca]] = True
    xn = np.zeros(nx)
    f = np.zeros(nx)
    kout = np.zeros(mo)
    kjac = np.zeros((mo, ncolk))
    G = np.zeros((na + 1, nz))
    z = np.zeros(nz)
    for i in range(first, last):
        grid = grid_flat[grid_ptr[i]:grid_ptr[i + 1]]
        for c in range(na + 1):
            for k in range(nz):
                z[k] = Z[i, k]
            if c > 0:
                z[active[c - 1]] += delta[active[c - 1]]
            _interval_copy(rhs, quad, ckern, cnout, A, B, C, grid, z, data, lam_x[i], w_q,
                           samp_ptr[i], samp_ptr[i + 1], samp_step, samp_kern, samp_w, nx,
                           nu, npar, G[c], xs, inj, F, J, Y, Fb, xb, yb, u, fq, Jq, xn, f,
                           kout, kjac)
        for a in range(nz):
            for b in range(nz):
                Hz[i, a, b] = 0.0
        for ca in range(na):
            a = active[ca]
            for b in range(nz):
                Hz[i, a, b] = (G[ca + 1, b] - G[0, b]) / delta[a]
        # symmetric: a skipped (fixed or inert) direction keeps the row its partner wrote
        for a in range(nz):
            for b in range(a + 1, nz):
                s = Hz[i, a, b] + Hz[i, b, a]
                if is_active[a] and is_active[b]:
                    s *= 0.5
                Hz[i, a, b] = s
                Hz[i, b, a] = s


_NODE_SIG = types.void(types.int64, MAT, VEC, MAT, VEC, I64, I64, TEN3)


@njit(_NODE_SIG, cache=True, nogil=True)
def node_hessians_core(address, Y, data, W, delta, nx, nu, Hy):
    """Hy[k] (ncol, ncol): the Hessian of ``W[k] . kernel(t, x, u, p)`` at the point
    ``Y[k] = [x | u | p | t]``, by central differences of the kernel's exact Jacobian
    (steps ``delta``), symmetrized."""
    kernel = as_kernel(address)
    n, ncol = Y.shape
    m = W.shape[1]
    npar = ncol - nx - nu - 1
    y = np.zeros(ncol)
    out = np.zeros(m)
    jp = np.zeros((m, ncol))
    jm = np.zeros((m, ncol))
    for k in range(n):
        for c in range(ncol):
            for side in range(2):
                for a in range(ncol):
                    y[a] = Y[k, a]
                y[c] += delta[c] if side == 0 else -delta[c]
                kernel(y[ncol - 1], y[:nx], y[nx:nx + nu], y[nx + nu:nx + nu + npar], data,
                       out, jp if side == 0 else jm, True)
            for b in range(ncol):
                acc = 0.0
                for r in range(m):
                    acc += W[k, r] * (jp[r, b] - jm[r, b])
                Hy[k, c, b] = acc / (2.0 * delta[c])
        for a in range(ncol):
            for b in range(a + 1, ncol):
                s = 0.5 * (Hy[k, a, b] + Hy[k, b, a])
                Hy[k, a, b] = s
                Hy[k, b, a] = s

"""Gradients of weighted interval outputs by the discrete adjoint of fixed-step Runge-Kutta.

For interval i (start state, control u0 -> u1, parameters, h, t0: its z, as in
:mod:`shooting._rk`) this returns the exact gradient with respect to z of

    lam_x[i] . x_end  +  w_q . q  +  sum_k inj[i, k] . x_k

(x_k the state after step k, held fixed as the weight of a linear term) for the *same*
discrete map the forward integrator takes: one backward sweep per interval instead of
the nz-column forward sensitivity. The block-wise exact Hessian (:mod:`shooting.hessian`)
needs exactly this, the Lagrangian's gradient, at N (1 + nz') perturbed copies of a
phase's intervals; there a forward sweep cost ~1.2 us per stage and copy, nz' + 1 times
the work of the gradient it contracts (step constraints enter through ``inj``, their
linearization at the copy's own steps, computed by the caller).

Only for fixed grids: an adaptive step's length depends on z, which the forward
sensitivity does not differentiate either, but the two would then differ.
"""

# ruff: noqa: ANN001, ANN201
# (numba kernels: argument types come from the eager signature, not annotations)

from __future__ import annotations

import numpy as np
from numba import njit, types

from shooting._numba_compat import allocation_free
from shooting._rk import control, stage_state, z_columns
from shooting._types import IVEC, MAT, TEN3, VEC
from shooting.contract import as_kernel

_SIG = types.void(
    IVEC,                       # kernel addresses [rhs, quad]
    MAT, VEC, VEC,                # A, B, C
    VEC, IVEC,                   # grid_flat, grid_ptr
    VEC, VEC, TEN3,               # t0s (M,), hs (M,), x_steps (M, cap + 1, nx)
    MAT, MAT, MAT, VEC,            # U0, U1 (M, nu), P (M, np), data
    MAT, VEC, TEN3,               # lam_x (M, nx), w_q (nq,), inj (M, cap + 1, nx)
    MAT,                        # G (M, nz) out
)


@allocation_free(inline="always")
def _pull(Jrow, w, si, nx, nu, npar, yb, g):
    """Adjoint of one kernel output at a stage, weighted by w: its x-derivative into the
    stage state's adjoint yb, its u-derivative through u(s_i) = (1 - s_i) u0 + s_i u1 and
    its p-derivative into g; returns its t-derivative (for t0 and, with s_i, for h)."""
    iu0, iu1, ip, _, _, _, ju, jp, jt = z_columns(nx, nu, npar)
    for m in range(nx):
        yb[m] += Jrow[m] * w
    for a in range(nu):
        ua = Jrow[ju + a] * w
        g[iu0 + a] += (1.0 - si) * ua
        g[iu1 + a] += si * ua
    for b in range(npar):
        g[ip + b] += Jrow[jp + b] * w
    return Jrow[jt] * w


@allocation_free()
def sweep(rhs, quad, A, B, C, grid, t0, h, xs, u0, u1, p, data, lam_x, w_q, inj, g,
           Y, Fs, Js, stored, Fb, xb, yb, u, fq, Jq):
    """One interval's backward sweep; the work arrays are written before they are read.

    ``stored``: the forward pass kept every step's stages and their Jacobians
    (``Fs[j]``, ``Js[j]`` for step j, as :func:`shooting._rk.rk_step` writes them), so
    the sweep calls the dynamics no more; else ``Fs[0]``, ``Js[0]`` are scratch and the
    stages are recomputed from the step states ``xs``."""
    ns = B.shape[0]
    nx = xs.shape[1]
    nu = u0.shape[0]
    npar = p.shape[0]
    nq = w_q.shape[0]
    _, _, _, ih, it0, _, _, _, _ = z_columns(nx, nu, npar)
    use_q = False
    for r in range(nq):
        use_q = use_q or w_q[r] != 0.0
    for c in range(g.shape[0]):
        g[c] = 0.0
    n = grid.shape[0] - 1
    for k in range(nx):
        xb[k] = lam_x[k] + inj[n, k]
    for j in range(n - 1, -1, -1):
        s = grid[j]
        ds = grid[j + 1] - s
        dsh = ds * h
        x = xs[j]
        F = Fs[j] if stored else Fs[0]
        J = Js[j] if stored else Js[0]
        if stored:
            if use_q:
                for i in range(ns):
                    stage_state(A, h, ds, x, F, i, Y[i])
        else:
            # the step's stages, recomputed from its start state with their Jacobians
            for i in range(ns):
                stage_state(A, h, ds, x, F, i, Y[i])
                control(u0, u1, s + C[i] * ds, u)
                rhs(t0 + h * (s + C[i] * ds), Y[i], u, p, data, F[i], J[i], True)
        # x_new = x + dsh sum_i B_i F_i
        for i in range(ns):
            acc = 0.0
            for k in range(nx):
                Fb[i, k] = dsh * B[i] * xb[k]
                acc += F[i, k] * xb[k]
            g[ih] += ds * B[i] * acc
        for i in range(ns - 1, -1, -1):
            si = s + C[i] * ds
            # F_i = f(t0 + h s_i, Y_i, u(s_i), p), and the quadrature's stage term
            for m in range(nx):
                yb[m] = 0.0
            gt = 0.0
            for r in range(nx):
                if Fb[i, r] != 0.0:
                    gt += _pull(J[i, r], Fb[i, r], si, nx, nu, npar, yb, g)
            if use_q:
                control(u0, u1, si, u)
                quad(t0 + h * si, Y[i], u, p, data, fq, Jq, True)
                for r in range(nq):
                    wr = w_q[r]
                    if wr != 0.0:
                        g[ih] += ds * B[i] * wr * fq[r]
                        gt += _pull(Jq[r], dsh * B[i] * wr, si, nx, nu, npar, yb, g)
            g[it0] += gt
            g[ih] += si * gt
            # Y_i = x + dsh sum_{l < i} A_il F_l
            for k in range(nx):
                xb[k] += yb[k]
            for la in range(i):
                a = A[i, la]
                if a != 0.0:
                    acc = 0.0
                    for k in range(nx):
                        Fb[la, k] += dsh * a * yb[k]
                        acc += F[la, k] * yb[k]
                    g[ih] += ds * a * acc
        for k in range(nx):
            xb[k] += inj[j, k]
    for k in range(nx):
        g[k] = xb[k]


@njit(_SIG, cache=True)
def interval_gradients_core(kernels, A, B, C, grid_flat, grid_ptr, t0s, hs, x_steps, U0, U1,
                            Pm, data, lam_x, w_q, inj, G):
    """The gradient (module docstring) of every interval i into G[i]."""
    rhs = as_kernel(kernels[0])
    quad = as_kernel(kernels[1])
    ns = B.shape[0]
    nx = x_steps.shape[2]
    nu = U0.shape[1]
    npar = Pm.shape[1]
    nq = w_q.shape[0]
    ncolk = nx + nu + npar + 1
    Y = np.zeros((ns, nx))
    F = np.zeros((1, ns, nx))
    J = np.zeros((1, ns, nx, ncolk))
    Fb = np.zeros((ns, nx))
    xb = np.zeros(nx)
    yb = np.zeros(nx)
    u = np.zeros(nu)
    fq = np.zeros(max(nq, 1))
    Jq = np.zeros((max(nq, 1), ncolk))
    for i in range(x_steps.shape[0]):
        grid = grid_flat[grid_ptr[i]:grid_ptr[i + 1]]
        sweep(rhs, quad, A, B, C, grid, t0s[i], hs[i], x_steps[i], U0[i], U1[i], Pm[i], data,
               lam_x[i], w_q, inj[i], G[i], Y, F, J, False, Fb, xb, yb, u, fq, Jq)


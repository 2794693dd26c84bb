"""Jitted building blocks of the one generic Runge-Kutta stepper and its sensitivity twin.

Time is scaled to s in [0, 1] over an interval of duration h: t = t0 + h s,
dx/ds = h f(t, x, u(s), p), u(s) = (1 - s) u0 + s u1. A step goes from s to s + ds.

Stage values are kept unscaled (``F[i] = f`` at stage i, ``J[i]`` its Jacobian
``[d/dx | d/du | d/dp | d/dt]``), so h = 0 needs no special case.

Sensitivity columns (``ncols = nz + 1``):
``[x0 (nx) | u0 (nu) | u1 (nu) | p (np) | h | t0 | tau]``; the last column is the derivative
with respect to the length of the current step, used only for the step that ends on an event.
"""

# ruff: noqa: ANN001, ANN201
# (numba kernels: argument types come from the callers' eager signatures, not annotations)
#
# Everything here is compiled without numba's reference-counting runtime
# (:func:`shooting._numba_compat.allocation_free`): nothing allocates.

from __future__ import annotations

import numpy as np

from shooting._numba_compat import allocation_free


@allocation_free(inline="always")
def control(u0, u1, s, out):
    """u(s) = (1 - s) u0 + s u1, the interval's piece of the continuous piecewise-linear control."""
    for k in range(u0.shape[0]):
        out[k] = (1.0 - s) * u0[k] + s * u1[k]


@allocation_free()
def weighted_sum(w, F, n, out):
    """``out[k] = 0.0 + w[0] F[0, k] + ... + w[n - 1] F[n - 1, k]``, summed left to right.

    Exactly the rounding of the scalar loop ``acc += w[j] * F[j, k]``, but up to four rows
    per pass over k: independent lanes the compiler vectorizes, instead of one short serial
    chain per k (the stage combinations were a third of a plain DOPRI5 step, measured).
    """
    nx = out.shape[0]
    j = 0
    while j < n:
        m = min(n - j, 4)
        a0 = w[j]
        f0 = F[j]
        if m == 4:
            a1 = w[j + 1]
            a2 = w[j + 2]
            a3 = w[j + 3]
            f1 = F[j + 1]
            f2 = F[j + 2]
            f3 = F[j + 3]
            if j == 0:
                for k in range(nx):
                    out[k] = 0.0 + a0 * f0[k] + a1 * f1[k] + a2 * f2[k] + a3 * f3[k]
            else:
                for k in range(nx):
                    out[k] = out[k] + a0 * f0[k] + a1 * f1[k] + a2 * f2[k] + a3 * f3[k]
        elif m == 3:
            a1 = w[j + 1]
            a2 = w[j + 2]
            f1 = F[j + 1]
            f2 = F[j + 2]
            if j == 0:
                for k in range(nx):
                    out[k] = 0.0 + a0 * f0[k] + a1 * f1[k] + a2 * f2[k]
            else:
                for k in range(nx):
                    out[k] = out[k] + a0 * f0[k] + a1 * f1[k] + a2 * f2[k]
        elif m == 2:
            a1 = w[j + 1]
            f1 = F[j + 1]
            if j == 0:
                for k in range(nx):
                    out[k] = 0.0 + a0 * f0[k] + a1 * f1[k]
            else:
                for k in range(nx):
                    out[k] = out[k] + a0 * f0[k] + a1 * f1[k]
        elif j == 0:
            for k in range(nx):
                out[k] = 0.0 + a0 * f0[k]
        else:
            for k in range(nx):
                out[k] = out[k] + a0 * f0[k]
        j += m
    if n <= 0:
        for k in range(nx):
            out[k] = 0.0


@allocation_free()
def rk_step(rhs, A, B, C, t0, h, s, ds, x, u0, u1, p, data, F, J, x_new, u, f,
            want_jac):
    """One step from (s, x) of length ds; ``F[0]``/``J[0]`` must already hold f at (s, x).

    Writes the stages into F/J, the new state into x_new and f(s + ds, x_new) into the extra
    row ``F[ns]``/``J[ns]`` (error estimate, dense output, first stage of the next step).
    ``x_new`` doubles as scratch for the stage states, which are not kept: the quadrature
    pass recomputes them with :func:`stage_state` (cheaper than storing ns * nx per trial).
    The kernel writes its value straight into ``F[i]``; ``f`` is not used.
    """
    ns = B.shape[0]
    nx = x.shape[0]
    dsh = ds * h
    for i in range(1, ns):
        weighted_sum(A[i], F, i, x_new)
        for k in range(nx):
            x_new[k] = x[k] + dsh * x_new[k]
        si = s + C[i] * ds
        control(u0, u1, si, u)
        rhs(t0 + h * si, x_new, u, p, data, F[i], J[i], want_jac)
    weighted_sum(B, F, ns, x_new)
    for k in range(nx):
        x_new[k] = x[k] + dsh * x_new[k]
    s1 = s + ds
    control(u0, u1, s1, u)
    rhs(t0 + h * s1, x_new, u, p, data, F[ns], J[ns], want_jac)


@allocation_free()
def stage_state(A, h, ds, x, F, i, out):
    """State at stage i of the step just taken (for quadratures and the sensitivity twin)."""
    weighted_sum(A[i], F, i, out)
    dsh = ds * h
    for k in range(x.shape[0]):
        out[k] = x[k] + dsh * out[k]


@allocation_free()
def error_norm(E, F, h, ds, x, x_new, rtol, atol, w):
    """RMS of the embedded local error estimate, scaled as in scipy's solve_ivp (w: scratch)."""
    nx = x.shape[0]
    weighted_sum(E, F, E.shape[0], w)
    dsh = ds * h
    acc = 0.0
    for k in range(nx):
        e = w[k] * dsh
        sc = atol + rtol * max(abs(x[k]), abs(x_new[k]))
        acc += (e / sc) ** 2
    return np.sqrt(acc / max(nx, 1))


@allocation_free()
def dense_eval(P, F, h, ds, x, theta, out):
    """Dense output of the step just taken at s + theta ds."""
    for k in range(x.shape[0]):
        acc = 0.0
        th = theta
        for m in range(P.shape[1]):
            q = 0.0
            for i in range(P.shape[0]):
                q += P[i, m] * F[i, k]
            acc += q * th
            th *= theta
        out[k] = x[k] + ds * h * acc


@allocation_free(inline="always")
def z_columns(nx, nu, npar):
    """Column offsets of z = [x0 | u0 | u1 | p | h | t0 | tau] (iu0, iu1, ip, ih, it0,
    itau) and of a kernel Jacobian [d/dx | d/du | d/dp | d/dt] (ju, jp, jt)."""
    ip = nx + 2 * nu
    ih = ip + npar
    return nx, nx + nu, ip, ih, ih + 1, ih + 2, nx, nx + nu, nx + nu + npar


@allocation_free()
def linearized_stage(Jm, fm, dX, out, h, si, ci, u0, u1, nx, nu, npar, with_tau):
    """Derivative of the scaled stage value h*g(t_i, X_i, u(s_i), p) in every column.

    ``Jm`` (nout, nx + nu + np + 1) is the kernel Jacobian at the stage, ``fm`` its value,
    ``dX`` (nx, ncols) the stage-state derivative. Chain rule through t_i = t0 + h s_i,
    u(s_i) = (1 - s_i) u0 + s_i u1 and the factor h; the tau column sees s_i = s + c_i tau.
    """
    nout = out.shape[0]
    ncols = out.shape[1]
    iu0, iu1, ip, ih, it0, itau, ju, jp, jt = z_columns(nx, nu, npar)
    for r in range(nout):
        for c in range(ncols):
            out[r, c] = 0.0
        # Row-wise with zero skipping: mechanical Jacobians are half structural zeros, and
        # the inner loop runs along contiguous memory.
        for m in range(nx):
            a = h * Jm[r, m]
            if a != 0.0:
                for c in range(ncols):
                    out[r, c] += a * dX[m, c]
        for a in range(nu):
            jua = Jm[r, ju + a]
            out[r, iu0 + a] += h * (1.0 - si) * jua
            out[r, iu1 + a] += h * si * jua
        for b in range(npar):
            out[r, ip + b] += h * Jm[r, jp + b]
        gt = Jm[r, jt]
        out[r, ih] += h * si * gt + fm[r]
        out[r, it0] += h * gt
        if with_tau:
            acc = 0.0
            for a in range(nu):
                acc += Jm[r, ju + a] * (u1[a] - u0[a])
            out[r, itau] += h * ci * (acc + h * gt)


@allocation_free()
def accumulate_rows(scale, w, K, n, out):
    """``out += (scale w[j]) K[j]`` (K[j] flattened) for j < n, skipping zero coefficients.

    In order of j, so the rounding is that of one update per j, but up to four of them per
    pass over the nx * ncols entries (one long contiguous loop instead of nx short ones).
    """
    ntot = out.shape[0]
    j = 0
    while j < n:
        cnt = 0
        a0 = a1 = a2 = a3 = 0.0
        j0 = j1 = j2 = j3 = 0
        while j < n and cnt < 4:
            a = scale * w[j]
            if a != 0.0:
                if cnt == 0:
                    a0 = a
                    j0 = j
                elif cnt == 1:
                    a1 = a
                    j1 = j
                elif cnt == 2:
                    a2 = a
                    j2 = j
                else:
                    a3 = a
                    j3 = j
                cnt += 1
            j += 1
        k0 = K[j0].reshape(ntot)
        if cnt == 4:
            k1 = K[j1].reshape(ntot)
            k2 = K[j2].reshape(ntot)
            k3 = K[j3].reshape(ntot)
            for e in range(ntot):
                out[e] = out[e] + a0 * k0[e] + a1 * k1[e] + a2 * k2[e] + a3 * k3[e]
        elif cnt == 3:
            k1 = K[j1].reshape(ntot)
            k2 = K[j2].reshape(ntot)
            for e in range(ntot):
                out[e] = out[e] + a0 * k0[e] + a1 * k1[e] + a2 * k2[e]
        elif cnt == 2:
            k1 = K[j1].reshape(ntot)
            for e in range(ntot):
                out[e] = out[e] + a0 * k0[e] + a1 * k1[e]
        elif cnt == 1:
            for e in range(ntot):
                out[e] = out[e] + a0 * k0[e]


@allocation_free()
def rk_sensitivity(quad, A, B, C, t0, h, s, ds, x, u0, u1, p, data, F, J, S, SQ, dK, dX,
                   xs, u, fq, Jq, dKq, Q, with_tau):
    """Sensitivity twin of :func:`rk_step`: the exact derivative of the step just taken.

    Propagates S (nx, ncols) and, when there are quadratures, integrates them and their
    derivative SQ on the same stages (quadratures do not feed back into the state).
    With ``with_tau`` the last column becomes d(x_new)/d(ds) of this step.
    """
    ns = B.shape[0]
    nx = x.shape[0]
    nu = u0.shape[0]
    npar = p.shape[0]
    nq = Q.shape[0]
    ncols = S.shape[1]
    itau = ncols - 1
    ntot = nx * ncols
    Sf = S.reshape(ntot)
    dXf = dX.reshape(ntot)
    for i in range(ns):
        si = s + C[i] * ds
        for e in range(ntot):
            dXf[e] = Sf[e]
        accumulate_rows(ds, A[i], dK, i, dXf)
        if with_tau:
            for k in range(nx):
                acc = 0.0
                for j in range(i):
                    acc += A[i, j] * F[j, k]
                dX[k, itau] += h * acc
        linearized_stage(J[i], F[i], dX, dK[i], h, si, C[i], u0, u1, nx, nu, npar, with_tau)
        if nq > 0:
            stage_state(A, h, ds, x, F, i, xs)
            control(u0, u1, si, u)
            quad(t0 + h * si, xs, u, p, data, fq, Jq, True)
            linearized_stage(Jq, fq, dX, dKq, h, si, C[i], u0, u1, nx, nu, npar, with_tau)
            for r in range(nq):
                Q[r] += ds * B[i] * h * fq[r]
                for c in range(ncols):
                    SQ[r, c] += ds * B[i] * dKq[r, c]
                if with_tau:
                    SQ[r, itau] += B[i] * h * fq[r]
    accumulate_rows(ds, B, dK, ns, Sf)
    for k in range(nx):
        if with_tau:
            acc = 0.0
            for i in range(ns):
                acc += B[i] * F[i, k]
            S[k, itau] += h * acc


@allocation_free()
def rk_quadrature(quad, A, B, C, t0, h, s, ds, x, u0, u1, p, data, F, xs, u, fq, Jq, Q):
    """Quadratures alone on the stages of the step just taken (no sensitivities wanted)."""
    ns = B.shape[0]
    for i in range(ns):
        si = s + C[i] * ds
        stage_state(A, h, ds, x, F, i, xs)
        control(u0, u1, si, u)
        quad(t0 + h * si, xs, u, p, data, fq, Jq, False)
        for r in range(Q.shape[0]):
            Q[r] += ds * B[i] * h * fq[r]

"""Jitted event location and the derivative of the event time (see :mod:`shooting.events`).

Two stages: Illinois (regula falsi) on the step's dense output, then Illinois again on the
*real* truncated step g(x_rk(tau)), bracketed tightly around the first estimate, down to a
few ulps. The event state is then an ordinary Runge-Kutta step of length tau, whose
derivative the sensitivity twin provides exactly.
"""

# ruff: noqa: ANN001, ANN201
# (numba kernels: argument types come from the callers' eager signatures, not annotations)

from __future__ import annotations

import numpy as np

from shooting._numba_compat import allocation_free
from shooting._rk import control, dense_eval, rk_step

_EPS = np.finfo(float).eps


@allocation_free()
def crossed(g_a, g_b, direction):
    """True when g went from g_a to g_b through zero in the declared direction."""
    if direction <= 0 and g_a > 0.0 and g_b <= 0.0:
        return True
    if direction >= 0 and g_a < 0.0 and g_b >= 0.0:
        return True
    return False


@allocation_free()
def _g_at(mode, rhs, guard, A, B, C, P, t0, h, s, ds, x, u0, u1, p, data, F, F2, J2,
          xs, u, f, gout, gjac, arg):
    """g on the dense output at theta = arg (mode 0) or after a real step of length arg (1)."""
    if mode == 0:
        dense_eval(P, F, h, ds, x, arg, xs)
        sa = s + arg * ds
    else:
        for k in range(x.shape[0]):
            F2[0, k] = F[0, k]
        rk_step(rhs, A, B, C, t0, h, s, arg, x, u0, u1, p, data, F2, J2, xs, u, f, False)
        sa = s + arg
    control(u0, u1, sa, u)
    guard(t0 + h * sa, xs, u, p, data, gout, gjac, False)
    return gout[0]


@allocation_free()
def _illinois(mode, a, b, fa, fb, tol, rhs, guard, A, B, C, P, t0, h, s, ds, x, u0, u1, p,
              data, F, F2, J2, xs, u, f, gout, gjac):
    """Root of g in [a, b] (fa, fb of opposite sign or zero) by the Illinois method."""
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    c = b
    for _ in range(200):
        c = (a * fb - b * fa) / (fb - fa)
        if not (min(a, b) <= c <= max(a, b)):
            c = 0.5 * (a + b)
        fc = _g_at(mode, rhs, guard, A, B, C, P, t0, h, s, ds, x, u0, u1, p, data, F, F2, J2,
                   xs, u, f, gout, gjac, c)
        if fc == 0.0:
            return c
        if fc * fb < 0.0:
            a, fa = b, fb
        else:
            fa *= 0.5
        b, fb = c, fc
        if abs(b - a) <= tol:
            break
    return c


@allocation_free()
def locate_event(rhs, guard, A, B, C, P, t0, h, s, ds, x, g_a, g_b, u0, u1, p, data, F, F2,
                 J2, xs, u, f, gout, gjac):
    """Length tau in (0, ds] of the truncated real step from (s, x) that ends on g = 0."""
    # Coarse root on the interpolant, to the interpolant's accuracy only.
    theta = _illinois(0, 0.0, 1.0, g_a, g_b, 1e-10, rhs, guard, A, B, C, P, t0, h, s, ds, x,
                      u0, u1, p, data, F, F2, J2, xs, u, f, gout, gjac)
    tau0 = theta * ds
    # Fine root on the real step; a bracket of +-1e-6 ds around the coarse root holds
    # unless the step is badly resolved, then fall back to the whole step.
    tol = 2.0 * _EPS * max(1.0, s + ds)
    eps = 1e-6 * ds
    lo = max(tau0 - eps, 0.0)
    hi = min(tau0 + eps, ds)
    g_lo = g_a if lo == 0.0 else _g_at(1, rhs, guard, A, B, C, P, t0, h, s, ds, x, u0, u1, p,
                                       data, F, F2, J2, xs, u, f, gout, gjac, lo)
    g_hi = g_b if hi == ds else _g_at(1, rhs, guard, A, B, C, P, t0, h, s, ds, x, u0, u1, p,
                                      data, F, F2, J2, xs, u, f, gout, gjac, hi)
    if g_lo * g_hi > 0.0:
        lo, hi, g_lo, g_hi = 0.0, ds, g_a, g_b
    return _illinois(1, lo, hi, g_lo, g_hi, tol, rhs, guard, A, B, C, P, t0, h, s, ds, x, u0,
                     u1, p, data, F, F2, J2, xs, u, f, gout, gjac)


@allocation_free()
def event_correction(guard, t0, h, s_e, x_e, u0, u1, p, data, S, SQ, dte, u, gout, gjac):
    """Turn derivatives at a fixed step length into total derivatives along g = 0.

    On entry S (nx, nz + 1), SQ (nq, nz + 1) hold d/dz at fixed tau and d/dtau in the last
    column. g(t0 + h s_e, x_e, u(s_e), p) = 0 with s_e = s_n + tau gives
    dtau/dz = -(g_x S + g_z) / (g_x x_tau + g_s); the columns are corrected in place and
    dte (nz,) receives dt_e/dz. Returns the denominator (0 means a grazing event).
    """
    nx = x_e.shape[0]
    nu = u0.shape[0]
    npar = p.shape[0]
    nz = S.shape[1] - 1
    ip = nx + 2 * nu
    ih = ip + npar
    it0 = ih + 1
    control(u0, u1, s_e, u)
    guard(t0 + h * s_e, x_e, u, p, data, gout, gjac, True)
    gt = gjac[0, nx + nu + npar]
    denom = h * gt
    for a in range(nu):
        denom += gjac[0, nx + a] * (u1[a] - u0[a])
    for k in range(nx):
        denom += gjac[0, k] * S[k, nz]
    if denom == 0.0:
        return denom
    for c in range(nz):
        num = 0.0
        for k in range(nx):
            num += gjac[0, k] * S[k, c]
        if nx <= c < nx + nu:
            num += gjac[0, c] * (1.0 - s_e)
        elif nx + nu <= c < ip:
            num += gjac[0, c - nu] * s_e
        elif ip <= c < ih:
            num += gjac[0, nx + nu + (c - ip)]
        elif c == ih:
            num += gt * s_e
        elif c == it0:
            num += gt
        dtau = -num / denom
        for k in range(nx):
            S[k, c] += S[k, nz] * dtau
        for r in range(SQ.shape[0]):
            SQ[r, c] += SQ[r, nz] * dtau
        dte[c] = h * dtau
    dte[ih] += s_e
    dte[it0] += 1.0
    return denom

"""Numba kernels of the monoped (MODEL.md sections 1-4): dynamics, contact, impact, costs.

How the derivatives are obtained: by hand. The model is small enough for that to be the
simplest option that stays exact: every body sits on the leg axis, so the mass matrix
depends only on gamma = phi + alpha and l, and in the *reduced* velocities
`vr = [xd, yd, gamma_d, ld]` (`vr = B qd`, `B` sums the phi and alpha columns) the kinetic
energy has only five distinct non-constant entries. Each partial derivative below is one line of
trigonometry; the linear solves (flight `M qdd = tau - h`, stance and impact KKT systems)
are differentiated by re-solving with the factorization already at hand, so a Jacobian
costs a handful of triangular solves and no code generator or dual-number type is needed
(sympy is not a dependency, and forward-mode duals in numba would need a second compiled
copy of every kernel). Every block is checked against central finite differences and M, h
against a second, independent Lagrangian derivation in `tests/test_model_*.py`.

All kernels are `@njit(cache=True)` (with numpy's error model: a division by zero gives
inf or nan and never raises), take flat contiguous float64 arrays and fully overwrite
outputs the caller preallocates (`jac` only when want_jac). One code path serves the four
actuator configurations: the configuration is read from `data` (flags `D_SEA`), and
nq = 5 + number of SEA joints.

Kernel signature of the contract (docs/kernel-contract.md):
    kernel(t, x, u, p, data, out, jac, want_jac) -> None
    x = [q, qd] (nx = 2 nq), u = [F_alpha, F_l], p = FREE_PARAMETER_NAMES order,
    jac columns [d/dx | d/du | d/dp | d/dt] (nx + 2 + 6 + 1 columns).

Contract kernels:      flight_rhs, stance_rhs, touchdown_guard, liftoff_guard, impact_jump.
Further kernels (same signature), out sizes:
    impact_loss      (1,)  collision loss qd-^T M qd- / 2 - qd+^T M qd+ / 2 (touchdown)
    contact_force    (2,)  stance [lambda_x, lambda_y]
    motor_quad       (4,)  [P_alpha, P_l, e_alpha, e_l]: motor power F w, electrical loss
                           rate ubar^2 / P_max F^2
    cost_quad        (3,)  integrands of the three costs of MODEL.md section 4, max(z, 0)
                           smoothed as (sqrt(z^2 + eps^2) + z) / 2, eps = data[D_SMOOTH]
                           (eps = 0: exact)
    cost_exact_quad  (3,)  the same, always exact max(., 0) (what results report)
    objective_quad   (1,)  row data[D_COST] of cost_quad (the optimizer's objective)
    loss_quad        (4,)  loss breakdown: damping power hip, leg (b w_rel^2), negative
                           motor work rate hip, leg (max(-P, 0))
    energy_quad      (3,)  [kinetic, gravitational, spring] energy
    flight_path      (m,)  path constraints, all as g >= 0 (see `path_constraint_count`)
    stance_path      (m,)  idem in stance
Helpers for the Python API (no Jacobian): mass_matrix_kernel, bias_kernel,
generalized_forces_kernel, contact_kernel.

Internally a derivative block is stored like `jac`: D[i, col] = d(output i)/d(column col),
so a Jacobian right-hand side is solved in place in its rows of `jac`, all columns at once.

The `data` layout (float64, length ND) is defined here and only here: the D_* constants.
Per-joint entries come in pairs, hip (alpha) first, then leg (l): entry `D_X + j`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# ---------------------------------------------------------------------------------------
# data layout (MODEL.md names in brackets)
D_SEA = 0  # 2: 1.0 if the joint is series elastic (own motor coordinate), 0.0 if parallel
D_REST = 2  # 2: spring rest position [alpha_o, l_o]
D_ZETA = 4  # 2: damping ratios [zeta_alpha, zeta_l]
D_DAMP_INERTIA = 6  # 2: inertia the damping ratio refers to [j_leg, m3] (section 2)
D_JUNSC = 8  # 2: unscaled motor inertia [j_unsc_alpha, j_unsc_l]
D_PMAX = 10  # 2: motor maximal power [P_max_alpha, P_max_l]
D_CLIM = 12  # 2: thermal limit factor [c_lim_alpha, c_lim_l]
D_UMAX = 14  # 2: SEA motor position bound [u_max_alpha, u_max_l]
D_M1, D_M2, D_M3 = 16, 17, 18  # body masses
D_J1, D_J2, D_J3 = 19, 20, 21  # body inertias
D_L2, D_L3 = 22, 23  # hip to upper-leg COM, lower-leg COM to foot centre
D_RFOOT = 24  # foot radius r_foot
D_GRAVITY = 25  # g (1 in normalized units)
D_LMIN, D_LMAX = 26, 27  # leg length bounds
D_CONTACT = 28  # stance: touchdown value c of x_f + r_foot gamma (section 3)
D_SMOOTH = 29  # smoothing width of max(., 0) in cost_quad / objective_quad (0: exact)
D_COST = 30  # objective_quad: 0 positive motor work, 1 electrical losses, 2 positive el. work
D_MU = 31  # friction coefficient of the optional stance constraint |lambda_x| <= mu lambda_y
#            (0: constraint off, its two rows are absent)
ND = 32

# free parameter vector p (monoped.parameters.FREE_PARAMETER_NAMES order), per joint pairs
P_K = 0  # spring stiffness k
P_UBAR = 2  # motor no-load speed ubar
P_UOFF = 4  # PEA spring offset u_off (no effect on a SEA joint)
NP = 6
NU = 2

# base coordinates; the SEA motor coordinates follow from index 5
Q_X, Q_Y, Q_PHI, Q_ALPHA, Q_L = 0, 1, 2, 3, 4


# ---------------------------------------------------------------------------------------
# configuration


@njit(cache=True, error_model="numpy")
def n_coordinates(data: np.ndarray) -> int:
    """nq = 5 + number of SEA joints."""
    return 5 + int(data[D_SEA]) + int(data[D_SEA + 1])


@njit(cache=True, error_model="numpy")
def n_columns(data: np.ndarray) -> int:
    """Jacobian columns nx + nu + np + 1."""
    return 2 * n_coordinates(data) + NU + NP + 1


@njit(cache=True, error_model="numpy")
def _motor_index(data: np.ndarray, j: int) -> int:
    """Coordinate index of joint j's SEA motor, -1 for a PEA joint."""
    if data[D_SEA + j] == 0.0:
        return -1
    if j == 0:
        return 5
    return 5 + int(data[D_SEA])


@njit(cache=True, error_model="numpy")
def _force_index(data: np.ndarray, j: int) -> int:
    """Coordinate the motor force F_j acts on (and whose velocity is the motor velocity w_j)."""
    m = _motor_index(data, j)
    return 3 + j if m < 0 else m


@njit(cache=True, error_model="numpy")
def _motor_inertia(p: np.ndarray, data: np.ndarray, j: int) -> tuple[float, float]:
    """Reflected motor inertia j_unsc / ubar^2 and its derivative w.r.t. ubar (section 1)."""
    ub = p[P_UBAR + j]
    jm = data[D_JUNSC + j] / (ub * ub)
    return jm, -2.0 * jm / ub


@njit(cache=True, error_model="numpy")
def _damping(p: np.ndarray, data: np.ndarray, j: int) -> tuple[float, float]:
    """b = 2 zeta sqrt(k I) and db/dk (section 2); k > 0 by the parameter bounds."""
    k = p[P_K + j]
    if k <= 0.0:
        return 0.0, 0.0
    b = 2.0 * data[D_ZETA + j] * math.sqrt(k * data[D_DAMP_INERTIA + j])
    return b, 0.5 * b / k


@njit(cache=True, error_model="numpy")
def _spring(x: np.ndarray, p: np.ndarray, data: np.ndarray, nq: int, j: int) -> tuple:
    """Spring deflection and damper relative velocity of joint j (section 2).

    A SEA spring runs from the joint to its motor coordinate; a PEA spring to the fixed
    offset u_off. Returns (deflection, w_rel, k, b, db/dk, joint index, motor index)."""
    jq = 3 + j
    m = _motor_index(data, j)
    k = p[P_K + j]
    b, dbdk = _damping(p, data, j)
    if m >= 0:
        disp = data[D_REST + j] + x[m] - x[jq]
        wrel = x[nq + m] - x[nq + jq]
    else:
        disp = data[D_REST + j] + p[P_UOFF + j] - x[jq]
        wrel = -x[nq + jq]
    return disp, wrel, k, b, dbdk, jq, m


# ---------------------------------------------------------------------------------------
# kinematics and mass matrix in reduced coordinates


@njit(cache=True, error_model="numpy")
def _leg(x: np.ndarray, data: np.ndarray, nq: int) -> tuple:
    """(cos gamma, sin gamma, l, gamma_d, l_d, s, l - l3) with s = m2 l2 + m3 (l - l3),
    the leg's first mass moment about the hip."""
    gam = x[Q_PHI] + x[Q_ALPHA]
    l = x[Q_L]
    l3r = l - data[D_L3]
    s = data[D_M2] * data[D_L2] + data[D_M3] * l3r
    return (math.cos(gam), math.sin(gam), l, x[nq + Q_PHI] + x[nq + Q_ALPHA], x[nq + Q_L],
            s, l3r)


@njit(cache=True, error_model="numpy")
def _mass_matrix(x: np.ndarray, p: np.ndarray, data: np.ndarray, nq: int,
                 M: np.ndarray) -> None:
    """M(q) of T = sum(m_i |v_i|^2 + j_i w_i^2) / 2 + motor terms (section 1)."""
    c, sg, l, gd, ld, s, l3r = _leg(x, data, nq)
    m2, m3 = data[D_M2], data[D_M3]
    jg = data[D_J2] + data[D_J3] + m2 * data[D_L2] ** 2 + m3 * l3r * l3r
    for i in range(nq):
        for k in range(nq):
            M[i, k] = 0.0
    mt = data[D_M1] + m2 + m3
    M[0, 0] = mt
    M[1, 1] = mt
    for col in (Q_PHI, Q_ALPHA):
        M[0, col] = M[col, 0] = s * c
        M[1, col] = M[col, 1] = s * sg
    M[0, Q_L] = M[Q_L, 0] = m3 * sg
    M[1, Q_L] = M[Q_L, 1] = -m3 * c
    M[Q_PHI, Q_PHI] = data[D_J1] + jg
    M[Q_PHI, Q_ALPHA] = M[Q_ALPHA, Q_PHI] = jg
    M[Q_ALPHA, Q_ALPHA] = jg
    M[Q_L, Q_L] = m3
    # the rotor inertia sits on the coordinate the motor drives: PEA joint, SEA motor
    for j in range(2):
        fi = _force_index(data, j)
        M[fi, fi] += _motor_inertia(p, data, j)[0]


@njit(cache=True, error_model="numpy")
def _dmass_times(x: np.ndarray, data: np.ndarray, nq: int, v: np.ndarray, wg: np.ndarray,
                 wl: np.ndarray) -> None:
    """wg = (dM/dgamma) v, wl = (dM/dl) v in full coordinates (motor part excluded:
    it depends on p only)."""
    c, sg, l, gd, ld, s, l3r = _leg(x, data, nq)
    m3 = data[D_M3]
    v0, v1, v2, v3 = v[0], v[1], v[Q_PHI] + v[Q_ALPHA], v[Q_L]
    g2 = -s * sg * v0 + s * c * v1
    wg[0] = -s * sg * v2 + m3 * c * v3
    wg[1] = s * c * v2 + m3 * sg * v3
    wg[Q_PHI] = g2
    wg[Q_ALPHA] = g2
    wg[Q_L] = m3 * c * v0 + m3 * sg * v1
    wl_gamma = m3 * c * v0 + m3 * sg * v1 + 2.0 * m3 * l3r * v2
    wl[0] = m3 * c * v2
    wl[1] = m3 * sg * v2
    wl[Q_PHI] = wl_gamma
    wl[Q_ALPHA] = wl_gamma
    wl[Q_L] = 0.0
    for i in range(5, nq):
        wg[i] = 0.0
        wl[i] = 0.0


@njit(cache=True, error_model="numpy")
def _bias(x: np.ndarray, data: np.ndarray, nq: int, h: np.ndarray) -> None:
    """h(q, qd): Coriolis, centrifugal and gravity terms, M qdd + h = tau (section 1)."""
    c, sg, l, gd, ld, s, l3r = _leg(x, data, nq)
    m3, g = data[D_M3], data[D_GRAVITY]
    mt = data[D_M1] + data[D_M2] + m3
    hg = 2.0 * m3 * l3r * ld * gd + g * s * sg
    h[0] = -s * gd * gd * sg + 2.0 * m3 * ld * gd * c
    h[1] = s * gd * gd * c + 2.0 * m3 * ld * gd * sg + g * mt
    h[Q_PHI] = hg
    h[Q_ALPHA] = hg
    h[Q_L] = -m3 * l3r * gd * gd - g * m3 * c
    for i in range(5, nq):
        h[i] = 0.0


@njit(cache=True, error_model="numpy")
def _add_reduced(D: np.ndarray, col: int, sign: float, r0: float, r1: float, r2: float,
                 r3: float) -> None:
    """D[:, col] += sign * B^T [r0, r1, r2, r3]: a reduced generalized force spread to
    (x, y, phi, alpha, l); gamma's entry acts on phi and alpha alike."""
    D[0, col] += sign * r0
    D[1, col] += sign * r1
    D[Q_PHI, col] += sign * r2
    D[Q_ALPHA, col] += sign * r2
    D[Q_L, col] += sign * r3


@njit(cache=True, error_model="numpy")
def _sub_bias_derivatives(x: np.ndarray, data: np.ndarray, nq: int, D: np.ndarray) -> None:
    """D[:, col] -= dh/d(column) for the columns h depends on (gamma, l, gamma_d, l_d)."""
    c, sg, l, gd, ld, s, l3r = _leg(x, data, nq)
    m3, g = data[D_M3], data[D_GRAVITY]
    for col in (Q_PHI, Q_ALPHA):  # d/dgamma
        _add_reduced(D, col, -1.0, -s * gd * gd * c - 2.0 * m3 * ld * gd * sg,
                     -s * gd * gd * sg + 2.0 * m3 * ld * gd * c, g * s * c, g * m3 * sg)
    _add_reduced(D, Q_L, -1.0, -m3 * gd * gd * sg, m3 * gd * gd * c,
                 2.0 * m3 * ld * gd + g * m3 * sg, -m3 * gd * gd)
    for col in (nq + Q_PHI, nq + Q_ALPHA):  # d/dgamma_d
        _add_reduced(D, col, -1.0, -2.0 * s * gd * sg + 2.0 * m3 * ld * c,
                     2.0 * s * gd * c + 2.0 * m3 * ld * sg, 2.0 * m3 * l3r * ld,
                     -2.0 * m3 * l3r * gd)
    _add_reduced(D, nq + Q_L, -1.0, 2.0 * m3 * gd * c, 2.0 * m3 * gd * sg,
                 2.0 * m3 * l3r * gd, 0.0)


@njit(cache=True, error_model="numpy")
def _forces(x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray, nq: int,
            tau: np.ndarray, D: np.ndarray, want: bool) -> None:
    """Generalized forces tau of springs, dampers and motors (section 2, eqs. 1-4);
    with `want`, D[:, col] += dtau/d(column)."""
    for i in range(nq):
        tau[i] = 0.0
    cu = 2 * nq
    cp = cu + NU
    for j in range(2):
        disp, wrel, k, b, dbdk, jq, m = _spring(x, p, data, nq, j)
        ts = k * disp + b * wrel
        fi = _force_index(data, j)
        tau[jq] += ts
        if m >= 0:
            tau[m] -= ts  # SEA: the spring reacts on the motor
        tau[fi] += u[j]
        if want:
            # the spring force ts acts +1 on the joint and -1 on a SEA motor
            for col, val in ((jq, -k), (nq + jq, -b), (cp + P_K + j, disp + dbdk * wrel)):
                D[jq, col] += val
                if m >= 0:
                    D[m, col] -= val
            if m >= 0:
                D[jq, m] += k
                D[m, m] -= k
                D[jq, nq + m] += b
                D[m, nq + m] -= b
            else:
                D[jq, cp + P_UOFF + j] += k
            D[fi, cu + j] += 1.0


# ---------------------------------------------------------------------------------------
# contact (section 3)


@njit(cache=True, error_model="numpy")
def _contact(x: np.ndarray, data: np.ndarray, nq: int, g: np.ndarray, J: np.ndarray,
             a: np.ndarray) -> None:
    """Rolling-foot constraints g = [x_f + r gamma - c, y_f - r], J = dg/dq, a = Jdot qd."""
    c, sg, l, gd, ld, s, l3r = _leg(x, data, nq)
    r = data[D_RFOOT]
    gam = x[Q_PHI] + x[Q_ALPHA]
    g[0] = x[Q_X] + l * sg + r * gam - data[D_CONTACT]
    g[1] = x[Q_Y] - l * c - r
    for i in range(2):
        for k in range(nq):
            J[i, k] = 0.0
    J[0, 0] = 1.0
    J[1, 1] = 1.0
    J[0, Q_PHI] = J[0, Q_ALPHA] = l * c + r
    J[1, Q_PHI] = J[1, Q_ALPHA] = l * sg
    J[0, Q_L] = sg
    J[1, Q_L] = -c
    a[0] = 2.0 * ld * gd * c - l * gd * gd * sg
    a[1] = 2.0 * ld * gd * sg + l * gd * gd * c


@njit(cache=True, error_model="numpy")
def _add_contact_derivatives(x: np.ndarray, data: np.ndarray, nq: int, v: np.ndarray,
                             lam: np.ndarray, D1: np.ndarray, D2: np.ndarray,
                             with_bias: bool) -> None:
    """D1[:, col] += (dJ/d col)^T lam, D2[:, col] -= (dJ/d col) v (+ d(Jdot qd)/d col if
    `with_bias`): the constraint part of a differentiated KKT right-hand side."""
    c, sg, l, gd, ld, s, l3r = _leg(x, data, nq)
    v2, v3 = v[Q_PHI] + v[Q_ALPHA], v[Q_L]
    for col in (Q_PHI, Q_ALPHA):  # d/dgamma
        _add_reduced(D1, col, 1.0, 0.0, 0.0, -l * sg * lam[0] + l * c * lam[1],
                     c * lam[0] + sg * lam[1])
        D2[0, col] -= -l * sg * v2 + c * v3
        D2[1, col] -= l * c * v2 + sg * v3
    _add_reduced(D1, Q_L, 1.0, 0.0, 0.0, c * lam[0] + sg * lam[1], 0.0)
    D2[0, Q_L] -= c * v2
    D2[1, Q_L] -= sg * v2
    if with_bias:
        for col in (Q_PHI, Q_ALPHA):
            D2[0, col] -= -2.0 * ld * gd * sg - l * gd * gd * c
            D2[1, col] -= 2.0 * ld * gd * c - l * gd * gd * sg
        D2[0, Q_L] -= -gd * gd * sg
        D2[1, Q_L] -= gd * gd * c
        for col in (nq + Q_PHI, nq + Q_ALPHA):
            D2[0, col] -= 2.0 * ld * c - 2.0 * l * gd * sg
            D2[1, col] -= 2.0 * ld * sg + 2.0 * l * gd * c
        D2[0, nq + Q_L] -= 2.0 * gd * c
        D2[1, nq + Q_L] -= 2.0 * gd * sg


# ---------------------------------------------------------------------------------------
# linear algebra: M = L L^T (M is SPD), KKT systems by the Schur complement


@njit(cache=True, error_model="numpy")
def _cholesky(A: np.ndarray, n: int, L: np.ndarray) -> None:
    """Lower Cholesky factor; the diagonal holds the reciprocal pivots (saves divisions)."""
    for j in range(n):
        sjj = A[j, j]
        for k in range(j):
            sjj -= L[j, k] * L[j, k]
        dinv = 1.0 / math.sqrt(sjj)
        L[j, j] = dinv
        for i in range(j + 1, n):
            sij = A[i, j]
            for k in range(j):
                sij -= L[i, k] * L[j, k]
            L[i, j] = sij * dinv


@njit(cache=True, error_model="numpy")
def _chol_solve(L: np.ndarray, n: int, b: np.ndarray) -> None:
    """b <- M^{-1} b in place."""
    for i in range(n):
        si = b[i]
        for k in range(i):
            si -= L[i, k] * b[k]
        b[i] = si * L[i, i]
    for i in range(n - 1, -1, -1):
        si = b[i]
        for k in range(i + 1, n):
            si -= L[k, i] * b[k]
        b[i] = si * L[i, i]


@njit(cache=True, error_model="numpy")
def _kkt_factor(M: np.ndarray, J: np.ndarray, n: int, nc: int, L: np.ndarray,
                Y: np.ndarray, S: np.ndarray) -> None:
    """Factor [[M, -J^T], [J, 0]]: L = chol(M), Y = (M^{-1} J^T)^T, S = (J M^{-1} J^T)^{-1}."""
    _cholesky(M, n, L)
    if nc == 0:
        return
    for r in range(2):
        for i in range(n):
            Y[r, i] = J[r, i]
        _chol_solve(L, n, Y[r])
    s00 = 0.0
    s01 = 0.0
    s11 = 0.0
    for i in range(n):
        s00 += J[0, i] * Y[0, i]
        s01 += J[0, i] * Y[1, i]
        s11 += J[1, i] * Y[1, i]
    det = s00 * s11 - s01 * s01
    S[0, 0] = s11 / det
    S[1, 1] = s00 / det
    S[0, 1] = S[1, 0] = -s01 / det


@njit(cache=True, error_model="numpy")
def _kkt_solve(L: np.ndarray, J: np.ndarray, Y: np.ndarray, S: np.ndarray, n: int, nc: int,
               z: np.ndarray, lam: np.ndarray) -> None:
    """In place: (z, lam) = (r1, r2) on entry, the solution of
    [[M, -J^T], [J, 0]] [z; lam] = [r1; r2] on exit (nc = 0: M z = r1)."""
    _chol_solve(L, n, z)
    if nc == 0:
        return
    e0 = lam[0]
    e1 = lam[1]
    for i in range(n):
        e0 -= J[0, i] * z[i]
        e1 -= J[1, i] * z[i]
    l0 = S[0, 0] * e0 + S[0, 1] * e1
    l1 = S[1, 0] * e0 + S[1, 1] * e1
    for i in range(n):
        z[i] += Y[0, i] * l0 + Y[1, i] * l1
    lam[0] = l0
    lam[1] = l1


# ---------------------------------------------------------------------------------------
# phase dynamics: flight M qdd + h = tau, stance KKT (section 3)


@njit(cache=True, error_model="numpy")
def _kkt_solve_columns(L: np.ndarray, J: np.ndarray, Y: np.ndarray, S: np.ndarray, n: int,
                       nc: int, D: np.ndarray, Dl: np.ndarray, ncol: int) -> None:
    """`_kkt_solve` of the ncol right-hand sides (D[:, c], Dl[:, c]) at once. The column
    loop runs innermost over contiguous memory, so it vectorizes; one right-hand side at
    a time is latency-bound and was 4x slower."""
    for i in range(n):
        for k in range(i):
            lik = L[i, k]
            for c in range(ncol):
                D[i, c] -= lik * D[k, c]
        d = L[i, i]
        for c in range(ncol):
            D[i, c] *= d
    for i in range(n - 1, -1, -1):
        for k in range(i + 1, n):
            lki = L[k, i]
            for c in range(ncol):
                D[i, c] -= lki * D[k, c]
        d = L[i, i]
        for c in range(ncol):
            D[i, c] *= d
    if nc == 0:
        return
    for i in range(n):
        j0 = J[0, i]
        j1 = J[1, i]
        for c in range(ncol):
            Dl[0, c] -= j0 * D[i, c]
            Dl[1, c] -= j1 * D[i, c]
    s00, s01, s10, s11 = S[0, 0], S[0, 1], S[1, 0], S[1, 1]
    for c in range(ncol):
        e0 = Dl[0, c]
        e1 = Dl[1, c]
        Dl[0, c] = s00 * e0 + s01 * e1
        Dl[1, c] = s10 * e0 + s11 * e1
    for i in range(n):
        y0 = Y[0, i]
        y1 = Y[1, i]
        for c in range(ncol):
            D[i, c] += y0 * Dl[0, c] + y1 * Dl[1, c]


@njit(cache=True, error_model="numpy")
def _dynamics(x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray, nc: int,
              want: bool, qdd: np.ndarray, lam: np.ndarray, D: np.ndarray,
              Dl: np.ndarray) -> None:
    """Accelerations qdd and (stance, nc = 2) contact force lam; with `want`, their
    derivatives D[i, col] = d qdd_i / d col, Dl[r, col] = d lam_r / d col for the columns
    [x | u | p | t]. Differentiating K z = r gives K dz = dr - dK z, solved with the same
    factorization."""
    nq = n_coordinates(data)
    ncol = 2 * nq + NU + NP + 1
    # one allocation, carved by rows (row slices are free; reshape views cost ~60 ns each)
    w = np.empty((2 * nq + 10, nq))
    M = w[:nq]
    L = w[nq : 2 * nq]
    J = w[2 * nq : 2 * nq + 2]
    Y = w[2 * nq + 2 : 2 * nq + 4]
    S = w[2 * nq + 4 : 2 * nq + 6]  # 2 x 2 in its first two columns
    h = w[2 * nq + 6]
    wg = w[2 * nq + 7]
    wl = w[2 * nq + 8]
    tmp2 = w[2 * nq + 9]
    _mass_matrix(x, p, data, nq, M)
    _bias(x, data, nq, h)
    if want:
        for col in range(ncol):
            for i in range(nq):
                D[i, col] = 0.0
            Dl[0, col] = 0.0
            Dl[1, col] = 0.0
    _forces(x, u, p, data, nq, qdd, D, want)
    for i in range(nq):
        qdd[i] -= h[i]
    lam[0] = 0.0
    lam[1] = 0.0
    if nc > 0:
        _contact(x, data, nq, tmp2, J, lam)
        lam[0] = -lam[0]
        lam[1] = -lam[1]
    _kkt_factor(M, J, nq, nc, L, Y, S)
    _kkt_solve(L, J, Y, S, nq, nc, qdd, lam)
    if not want:
        return
    _sub_bias_derivatives(x, data, nq, D)
    _dmass_times(x, data, nq, qdd, wg, wl)
    for i in range(nq):
        D[i, Q_PHI] -= wg[i]
        D[i, Q_ALPHA] -= wg[i]
        D[i, Q_L] -= wl[i]
    for j in range(2):
        fi = _force_index(data, j)
        D[fi, 2 * nq + NU + P_UBAR + j] -= _motor_inertia(p, data, j)[1] * qdd[fi]
    if nc > 0:
        _add_contact_derivatives(x, data, nq, qdd, lam, D, Dl, True)
    # the d/dt column is zero (autonomous) and stays zero through the solve
    _kkt_solve_columns(L, J, Y, S, nq, nc, D, Dl, ncol)


@njit(cache=True, error_model="numpy")
def _phase_rhs(x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray, nc: int,
               out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    nq = n_coordinates(data)
    ncol = 2 * nq + NU + NP + 1
    w = np.empty((4, ncol))
    Dl = w[:2]
    qdd = w[2]
    lam = w[3]
    # d qdd is solved for in place in its rows of jac
    _dynamics(x, u, p, data, nc, want_jac, qdd, lam, jac[nq : 2 * nq], Dl)
    for i in range(nq):
        out[i] = x[nq + i]
        out[nq + i] = qdd[i]
    if not want_jac:
        return
    for i in range(nq):
        for col in range(ncol):
            jac[i, col] = 0.0
        jac[i, nq + i] = 1.0


@njit(cache=True, error_model="numpy")
def flight_rhs(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
               out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """Flight: xdot = [qd, M^{-1}(tau - h)] (section 3)."""
    _phase_rhs(x, u, p, data, 0, out, jac, want_jac)


@njit(cache=True, error_model="numpy")
def stance_rhs(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
               out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """Stance: xdot = [qd, qdd] of [[M, -J^T], [J, 0]] [qdd; lam] = [tau - h; -Jdot qd]."""
    _phase_rhs(x, u, p, data, 2, out, jac, want_jac)


@njit(cache=True, error_model="numpy")
def _stance_force(x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                  lam: np.ndarray, Dl: np.ndarray, want: bool) -> None:
    nq = n_coordinates(data)
    ncol = 2 * nq + NU + NP + 1
    w = np.empty((nq + 1, ncol))
    _dynamics(x, u, p, data, 2, want, w[nq], lam, w[:nq], Dl)


@njit(cache=True, error_model="numpy")
def contact_force(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                  out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """Stance contact force lam = [lambda_x, lambda_y] of the stance KKT system."""
    _stance_force(x, u, p, data, out, jac, want_jac)


@njit(cache=True, error_model="numpy")
def liftoff_guard(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                  out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """Liftoff: normal force lambda_y (direction -1)."""
    nq = n_coordinates(data)
    ncol = 2 * nq + NU + NP + 1
    w = np.empty((3, ncol))
    _stance_force(x, u, p, data, w[2], w[:2], want_jac)
    out[0] = w[2, 1]
    if want_jac:
        for col in range(ncol):
            jac[0, col] = w[1, col]


@njit(cache=True, error_model="numpy")
def touchdown_guard(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                    out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """Touchdown: foot height y_f - r_foot (direction -1)."""
    nq = n_coordinates(data)
    ncol = 2 * nq + NU + NP + 1
    c = math.cos(x[Q_PHI] + x[Q_ALPHA])
    out[0] = x[Q_Y] - x[Q_L] * c - data[D_RFOOT]
    if want_jac:
        sg = math.sin(x[Q_PHI] + x[Q_ALPHA])
        for col in range(ncol):
            jac[0, col] = 0.0
        jac[0, Q_Y] = 1.0
        jac[0, Q_PHI] = jac[0, Q_ALPHA] = x[Q_L] * sg
        jac[0, Q_L] = -c


# ---------------------------------------------------------------------------------------
# impact (section 3): [[M, -J^T], [J, 0]] [qd+; Lambda] = [M qd-; 0]


@njit(cache=True, error_model="numpy")
def _impact(x: np.ndarray, p: np.ndarray, data: np.ndarray, want: bool, qdp: np.ndarray,
            D: np.ndarray, M: np.ndarray, Mqm: np.ndarray) -> float:
    """qd+ (and D[i, col] = d qd+_i / d col with `want`); returns the collision loss and
    leaves M in M, M qd- in Mqm."""
    nq = n_coordinates(data)
    ncol = 2 * nq + NU + NP + 1
    w = np.empty((nq + 10, nq))
    L = w[:nq]
    J = w[nq : nq + 2]
    Y = w[nq + 2 : nq + 4]
    S = w[nq + 4 : nq + 6]
    g = w[nq + 6]
    a = w[nq + 7]
    wg = w[nq + 8]
    wl = w[nq + 9]
    _mass_matrix(x, p, data, nq, M)
    _contact(x, data, nq, g, J, a)
    lam = np.zeros(2)
    for i in range(nq):
        si = 0.0
        for k in range(nq):
            si += M[i, k] * x[nq + k]
        Mqm[i] = si
        qdp[i] = si
    _kkt_factor(M, J, nq, 2, L, Y, S)
    _kkt_solve(L, J, Y, S, nq, 2, qdp, lam)
    loss = 0.0
    for i in range(nq):
        dMv = Mqm[i]
        for k in range(nq):
            dMv -= M[i, k] * qdp[k]
        loss += 0.5 * (x[nq + i] - qdp[i]) * dMv
    if not want:
        return loss
    Dl = np.zeros((2, ncol))
    for i in range(nq):
        for col in range(ncol):
            D[i, col] = 0.0
    dv = np.empty(nq)
    for i in range(nq):
        dv[i] = x[nq + i] - qdp[i]
    _dmass_times(x, data, nq, dv, wg, wl)
    for i in range(nq):
        D[i, Q_PHI] += wg[i]
        D[i, Q_ALPHA] += wg[i]
        D[i, Q_L] += wl[i]
        for k in range(nq):
            D[i, nq + k] = M[i, k]
    for j in range(2):
        fi = _force_index(data, j)
        D[fi, 2 * nq + NU + P_UBAR + j] += _motor_inertia(p, data, j)[1] * dv[fi]
    _add_contact_derivatives(x, data, nq, qdp, lam, D, Dl, False)
    _kkt_solve_columns(L, J, Y, S, nq, 2, D, Dl, ncol)
    return loss


@njit(cache=True, error_model="numpy")
def impact_jump(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """Touchdown impact map x- -> x+ = [q, qd+] (fully plastic, positions unchanged)."""
    nq = n_coordinates(data)
    ncol = 2 * nq + NU + NP + 1
    w = np.empty((nq + 2, nq))
    _impact(x, p, data, want_jac, w[nq], jac[nq : 2 * nq], w[:nq], w[nq + 1])
    for i in range(nq):
        out[i] = x[i]
        out[nq + i] = w[nq, i]
    if want_jac:
        for i in range(nq):
            for col in range(ncol):
                jac[i, col] = 0.0
            jac[i, i] = 1.0


@njit(cache=True, error_model="numpy")
def impact_loss(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """Collision loss qd-^T M qd- / 2 - qd+^T M qd+ / 2 = (qd- - qd+)^T M (qd- - qd+) / 2."""
    nq = n_coordinates(data)
    ncol = 2 * nq + NU + NP + 1
    D = np.empty((nq, ncol))
    w = np.empty((nq + 7, nq))
    M = w[:nq]
    qdp = w[nq]
    Mqm = w[nq + 1]
    out[0] = _impact(x, p, data, want_jac, qdp, D, M, Mqm)
    if not want_jac:
        return
    # T- - T+ with T = qd^T M qd / 2: differentiate both terms, qd+ through D
    Mqp, wgm, wlm, wgp, wlp = w[nq + 2], w[nq + 3], w[nq + 4], w[nq + 5], w[nq + 6]
    for i in range(nq):
        si = 0.0
        for k in range(nq):
            si += M[i, k] * qdp[k]
        Mqp[i] = si
    _dmass_times(x, data, nq, x[nq:], wgm, wlm)
    _dmass_times(x, data, nq, qdp, wgp, wlp)
    for col in range(ncol):
        jac[0, col] = 0.0
    for i in range(nq):
        mi = Mqp[i]
        for col in range(ncol):
            jac[0, col] -= mi * D[i, col]
    dg = 0.5 * (x[nq:] @ wgm - qdp @ wgp)
    jac[0, Q_PHI] += dg
    jac[0, Q_ALPHA] += dg
    jac[0, Q_L] += 0.5 * (x[nq:] @ wlm - qdp @ wlp)
    for i in range(nq):
        jac[0, nq + i] += Mqm[i]
    for j in range(2):
        fi = _force_index(data, j)
        djm = _motor_inertia(p, data, j)[1]
        jac[0, 2 * nq + NU + P_UBAR + j] += 0.5 * djm * (x[nq + fi] ** 2 - qdp[fi] ** 2)


# ---------------------------------------------------------------------------------------
# motor power, electrical losses, costs (sections 2, 4)


@njit(cache=True, error_model="numpy")
def motor_quad(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
               out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """[P_alpha, P_l, e_alpha, e_l]: motor power P = F w (w: SEA motor velocity, PEA joint
    velocity) and electrical loss rate e = ubar^2 / P_max F^2 (section 2)."""
    nq = n_coordinates(data)
    ncol = 2 * nq + NU + NP + 1
    if want_jac:
        for r in range(4):
            for col in range(ncol):
                jac[r, col] = 0.0
    for j in range(2):
        fi = _force_index(data, j)
        w = x[nq + fi]
        F = u[j]
        ub = p[P_UBAR + j]
        cl = ub * ub / data[D_PMAX + j]
        out[j] = F * w
        out[2 + j] = cl * F * F
        if want_jac:
            jac[j, nq + fi] = F
            jac[j, 2 * nq + j] = w
            jac[2 + j, 2 * nq + j] = 2.0 * cl * F
            jac[2 + j, 2 * nq + NU + P_UBAR + j] = 2.0 * ub / data[D_PMAX + j] * F * F


@njit(cache=True, error_model="numpy")
def _positive_part(z: float, eps: float) -> tuple[float, float]:
    """max(z, 0) (eps = 0) or its smoothing (sqrt(z^2 + eps^2) + z) / 2, and d/dz."""
    if eps == 0.0:
        if z > 0.0:
            return z, 1.0
        return 0.0, 0.0
    r = math.sqrt(z * z + eps * eps)
    return 0.5 * (r + z), 0.5 * (z / r + 1.0)


@njit(cache=True, error_model="numpy")
def _costs(x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray, eps: float,
           out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """The three cost integrands of section 4 from the motor powers and losses."""
    nq = n_coordinates(data)
    ncol = 2 * nq + NU + NP + 1
    mv = np.empty(4)
    mj = np.empty((4, ncol))
    motor_quad(0.0, x, u, p, data, mv, mj, want_jac)
    pa, da = _positive_part(mv[0], eps)
    pl, dl = _positive_part(mv[1], eps)
    pe, de = _positive_part(mv[0] + mv[1] + mv[2] + mv[3], eps)
    out[0] = pa + pl
    out[1] = mv[2] + mv[3]
    out[2] = pe
    if want_jac:
        for col in range(ncol):
            jac[0, col] = da * mj[0, col] + dl * mj[1, col]
            jac[1, col] = mj[2, col] + mj[3, col]
            jac[2, col] = de * (mj[0, col] + mj[1, col] + mj[2, col] + mj[3, col])


@njit(cache=True, error_model="numpy")
def cost_quad(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
              out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """[positive motor work, electrical losses, positive electrical work] rates, max(., 0)
    smoothed with width data[D_SMOOTH] (section 4)."""
    _costs(x, u, p, data, data[D_SMOOTH], out, jac, want_jac)


@njit(cache=True, error_model="numpy")
def cost_exact_quad(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                    out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """The three cost rates with the exact max(., 0): what a reported COT integrates."""
    _costs(x, u, p, data, 0.0, out, jac, want_jac)


@njit(cache=True, error_model="numpy")
def objective_quad(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                   out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """The selected cost rate data[D_COST] (0, 1, 2) of cost_quad."""
    nq = n_coordinates(data)
    ncol = 2 * nq + NU + NP + 1
    cv = np.empty(3)
    cj = np.empty((3, ncol))
    _costs(x, u, p, data, data[D_SMOOTH], cv, cj, want_jac)
    k = int(data[D_COST])
    out[0] = cv[k]
    if want_jac:
        for col in range(ncol):
            jac[0, col] = cj[k, col]


@njit(cache=True, error_model="numpy")
def loss_quad(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
              out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """Loss breakdown rates (section 4): damping power b w_rel^2 of hip and leg, negative
    motor work max(-P, 0) of hip and leg."""
    nq = n_coordinates(data)
    ncol = 2 * nq + NU + NP + 1
    if want_jac:
        for r in range(4):
            for col in range(ncol):
                jac[r, col] = 0.0
    for j in range(2):
        disp, wrel, k, b, dbdk, jq, m = _spring(x, p, data, nq, j)
        out[j] = b * wrel * wrel
        fi = _force_index(data, j)
        w = x[nq + fi]
        neg, dneg = _positive_part(-u[j] * w, 0.0)
        out[2 + j] = neg
        if want_jac:
            jac[j, nq + jq] = -2.0 * b * wrel
            if m >= 0:
                jac[j, nq + m] = 2.0 * b * wrel
            jac[j, 2 * nq + NU + P_K + j] = dbdk * wrel * wrel
            jac[2 + j, nq + fi] = -dneg * u[j]
            jac[2 + j, 2 * nq + j] = -dneg * w


@njit(cache=True, error_model="numpy")
def energy_quad(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """[kinetic qd^T M qd / 2, gravitational g sum m_i y_i, spring sum k d^2 / 2] energy."""
    nq = n_coordinates(data)
    ncol = 2 * nq + NU + NP + 1
    M = np.empty((nq, nq))
    _mass_matrix(x, p, data, nq, M)
    qd = x[nq:]
    Mqd = M @ qd
    out[0] = 0.5 * (qd @ Mqd)
    c, sg, l, gd, ld, s, l3r = _leg(x, data, nq)
    g = data[D_GRAVITY]
    mt = data[D_M1] + data[D_M2] + data[D_M3]
    out[1] = g * (mt * x[Q_Y] - s * c)
    out[2] = 0.0
    for j in range(2):
        disp = _spring(x, p, data, nq, j)[0]
        out[2] += 0.5 * p[P_K + j] * disp * disp
    if not want_jac:
        return
    for r in range(3):
        for col in range(ncol):
            jac[r, col] = 0.0
    wg = np.empty(nq)
    wl = np.empty(nq)
    _dmass_times(x, data, nq, qd, wg, wl)
    jac[0, Q_PHI] = jac[0, Q_ALPHA] = 0.5 * (qd @ wg)
    jac[0, Q_L] = 0.5 * (qd @ wl)
    for i in range(nq):
        jac[0, nq + i] = Mqd[i]
    for j in range(2):
        fi = _force_index(data, j)
        jac[0, 2 * nq + NU + P_UBAR + j] = 0.5 * _motor_inertia(p, data, j)[1] * qd[fi] ** 2
    jac[1, Q_Y] = g * mt
    jac[1, Q_PHI] = jac[1, Q_ALPHA] = g * s * sg
    jac[1, Q_L] = -g * data[D_M3] * c
    for j in range(2):
        disp, wrel, k, b, dbdk, jq, m = _spring(x, p, data, nq, j)
        jac[2, jq] -= k * disp
        if m >= 0:
            jac[2, m] += k * disp
        else:
            jac[2, 2 * nq + NU + P_UOFF + j] += k * disp
        jac[2, 2 * nq + NU + P_K + j] += 0.5 * disp * disp


# ---------------------------------------------------------------------------------------
# path constraints (section 4), all written g >= 0


@njit(cache=True, error_model="numpy")
def path_constraint_count(data: np.ndarray, stance: bool) -> int:
    """Rows of flight_path / stance_path: 2 leg length, 2 per SEA motor position, 8 motor
    force and velocity limits, 1 phase row, and in stance 2 friction rows if mu > 0."""
    n = 2 + 2 * (int(data[D_SEA]) + int(data[D_SEA + 1])) + 8 + 1
    if stance and data[D_MU] > 0.0:
        n += 2
    return n


@njit(cache=True, error_model="numpy")
def _common_path(x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                 out: np.ndarray, jac: np.ndarray, want_jac: bool) -> int:
    """Rows shared by both phases; returns the next free row. Order: l - l_min, l_max - l;
    per SEA joint (hip first) u_max - u, u_max + u; per joint (hip first)
    F_lim - F, F_lim + F, w_lim - w, w_lim + w with F_lim = c_lim P_max / ubar,
    w_lim = ubar (1 - c_lim)."""
    nq = n_coordinates(data)
    ncol = 2 * nq + NU + NP + 1
    nrow = path_constraint_count(data, False) - 1
    if want_jac:
        for r in range(nrow):
            for col in range(ncol):
                jac[r, col] = 0.0
    out[0] = x[Q_L] - data[D_LMIN]
    out[1] = data[D_LMAX] - x[Q_L]
    if want_jac:
        jac[0, Q_L] = 1.0
        jac[1, Q_L] = -1.0
    r = 2
    for j in range(2):
        m = _motor_index(data, j)
        if m >= 0:
            out[r] = data[D_UMAX + j] - x[m]
            out[r + 1] = data[D_UMAX + j] + x[m]
            if want_jac:
                jac[r, m] = -1.0
                jac[r + 1, m] = 1.0
            r += 2
    for j in range(2):
        fi = _force_index(data, j)
        ub = p[P_UBAR + j]
        cl = data[D_CLIM + j]
        flim = cl * data[D_PMAX + j] / ub
        wlim = ub * (1.0 - cl)
        w = x[nq + fi]
        out[r] = flim - u[j]
        out[r + 1] = flim + u[j]
        out[r + 2] = wlim - w
        out[r + 3] = wlim + w
        if want_jac:
            cub = 2 * nq + NU + P_UBAR + j
            jac[r, 2 * nq + j] = -1.0
            jac[r + 1, 2 * nq + j] = 1.0
            jac[r, cub] = jac[r + 1, cub] = -flim / ub
            jac[r + 2, nq + fi] = -1.0
            jac[r + 3, nq + fi] = 1.0
            jac[r + 2, cub] = jac[r + 3, cub] = 1.0 - cl
        r += 4
    return r


@njit(cache=True, error_model="numpy")
def flight_path(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """Flight path constraints >= 0: the common rows, then foot height y_f - r_foot (the
    swing-clearance margin c s(t) of section 4 is the transcription's, it knows t)."""
    r = _common_path(x, u, p, data, out, jac, want_jac)
    o1 = out[r:r + 1]
    j1 = jac[r:r + 1]
    touchdown_guard(t, x, u, p, data, o1, j1, want_jac)


@njit(cache=True, error_model="numpy")
def stance_path(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """Stance path constraints >= 0: the common rows, lambda_y, and if mu > 0 the friction
    cone mu lambda_y - lambda_x, mu lambda_y + lambda_x."""
    nq = n_coordinates(data)
    ncol = 2 * nq + NU + NP + 1
    r = _common_path(x, u, p, data, out, jac, want_jac)
    lam = np.empty(2)
    lj = np.empty((2, ncol))
    contact_force(t, x, u, p, data, lam, lj, want_jac)
    out[r] = lam[1]
    mu = data[D_MU]
    if mu > 0.0:
        out[r + 1] = mu * lam[1] - lam[0]
        out[r + 2] = mu * lam[1] + lam[0]
    if want_jac:
        for col in range(ncol):
            jac[r, col] = lj[1, col]
            if mu > 0.0:
                jac[r + 1, col] = mu * lj[1, col] - lj[0, col]
                jac[r + 2, col] = mu * lj[1, col] + lj[0, col]


# ---------------------------------------------------------------------------------------
# helpers of the Python API (monoped.model); the same functions the kernels use


@njit(cache=True, error_model="numpy")
def mass_matrix_kernel(x: np.ndarray, p: np.ndarray, data: np.ndarray, M: np.ndarray) -> None:
    """M (nq, nq) at q = x[:nq]."""
    _mass_matrix(x, p, data, n_coordinates(data), M)


@njit(cache=True, error_model="numpy")
def bias_kernel(x: np.ndarray, data: np.ndarray, h: np.ndarray) -> None:
    """h (nq,) with M qdd + h = tau."""
    _bias(x, data, n_coordinates(data), h)


@njit(cache=True, error_model="numpy")
def generalized_forces_kernel(x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                              tau: np.ndarray) -> None:
    """tau (nq,) of springs, dampers and motor forces u."""
    nq = n_coordinates(data)
    dummy = np.empty((1, 1))
    _forces(x, u, p, data, nq, tau, dummy, False)


@njit(cache=True, error_model="numpy")
def contact_kernel(x: np.ndarray, data: np.ndarray, foot: np.ndarray, g: np.ndarray,
                   J: np.ndarray, a: np.ndarray) -> None:
    """Foot centre (x_f, y_f), contact constraints g, J = dg/dq (2, nq), a = Jdot qd."""
    nq = n_coordinates(data)
    gam = x[Q_PHI] + x[Q_ALPHA]
    foot[0] = x[Q_X] + x[Q_L] * math.sin(gam)
    foot[1] = x[Q_Y] - x[Q_L] * math.cos(gam)
    _contact(x, data, nq, g, J, a)

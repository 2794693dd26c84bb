"""Numba kernels of the monoped (MODEL.md sections 1-4): dynamics, contact, impact, costs.

How the derivatives are obtained: by hand. The model is small enough for that to be the
simplest option that stays exact: every body sits on the leg axis, so the mass matrix
depends only on gamma = phi + alpha and l, and in the *reduced* velocities
`vr = [xd, yd, gamma_d, ld]` (`vr = B qd`, `B` sums the phi and alpha columns) the kinetic
energy has only five distinct non-constant entries. Each partial derivative below is one line of
trigonometry; the linear solves (flight `M qdd = tau - h`, stance and impact KKT systems)
use that structure too (one elimination of (x, y) and a 2 x 2 system, in scalars: section
"linear algebra") and are differentiated by re-solving with the same factorization, all
Jacobian columns in one loop, so no code generator or dual-number type is needed
(sympy is not a dependency, and forward-mode duals in numba would need a second compiled
copy of every kernel). Every block is checked against central finite differences and M, h
against a second, independent Lagrangian derivation in `tests/monoped/test_model_*.py`.

All kernels are `@njit(cache=True)` (with numpy's error model: a division by zero gives
inf or nan and never raises; the dynamics kernels also without numba's refcounting
runtime, `allocation_free`: see `flight_rhs`), take flat contiguous float64 arrays and
fully overwrite outputs the caller preallocates (`jac` only when want_jac). One code
path serves the four actuator configurations: the configuration is read from `data`
(flags `D_SEA`), and nq = 5 + number of SEA joints.

Kernel signature of the contract (docs/kernel-contract.md):
    kernel(t, x, u, p, data, out, jac, want_jac) -> None
    x = [q, qd] (nx = 2 nq), u = [F_alpha, F_l], p = FREE_PARAMETER_NAMES order,
    jac columns [d/dx | d/du | d/dp | d/dt] (nx + 2 + 6 + 1 columns).

Contract kernels:      flight_rhs, stance_rhs, touchdown_guard, liftoff_guard, impact_jump.
Further kernels (same signature), out sizes:
    touchdown_rate   (1,)  d/dt of touchdown_guard: the foot's vertical velocity
    impact_impulse   (2,)  touchdown impulse [Lambda_x, Lambda_y] of the impact map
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
    effort_quad      (1,)  F_alpha^2 + F_l^2 (homotopy stages)
    accounting_quad  (12,) the rates a result reports (ACCOUNTING_NAMES)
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

from monoped import track_cache
from shooting.contract import allocation_free

track_cache()      # before the first cached function below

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
D_LIMIT_SCALE = 32  # factor r >= 1 on the motor force and speed limits (1: MODEL.md's;
#                    larger: the loosened limits of a homotopy stage)
D_DAMP_ROTOR = 33  # 2: weight of the reflected motor inertia j_unsc / ubar^2 in the inertia
#                   the damping ratio refers to (0: MODEL.md's, the inertia is D_DAMP_INERTIA)
D_DAMP_FIXED = 35  # 2: damping coefficient added to 2 zeta sqrt(k I) (0: MODEL.md's; a
#                   fixed coefficient: zero inertia and weight, this entry the coefficient)
ND = 37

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


@njit(cache=True, error_model="numpy", inline="always")
def _jac_columns(nq: int) -> int:
    """Jacobian columns nx + nu + np + 1 of the contract, for nq coordinates."""
    return 2 * nq + NU + NP + 1


@njit(cache=True, error_model="numpy")
def n_columns(data: np.ndarray) -> int:
    """Jacobian columns nx + nu + np + 1."""
    return _jac_columns(n_coordinates(data))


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
    """b = 2 zeta sqrt(k I) + b_fixed and db/dk (section 2); k > 0 by the parameter
    bounds. I = D_DAMP_INERTIA + D_DAMP_ROTOR j_unsc / ubar^2 (the damping reference of
    monoped.parameters.DampingReference; MODEL.md's: I = j_leg, m3 and b_fixed = 0)."""
    k = p[P_K + j]
    if k <= 0.0:
        return data[D_DAMP_FIXED + j], 0.0
    inertia = data[D_DAMP_INERTIA + j]
    if data[D_DAMP_ROTOR + j] != 0.0:
        inertia += data[D_DAMP_ROTOR + j] * _motor_inertia(p, data, j)[0]
    b = 2.0 * data[D_ZETA + j] * math.sqrt(k * inertia)
    return b + data[D_DAMP_FIXED + j], 0.5 * b / k


@njit(cache=True, error_model="numpy")
def _damping_ubar(p: np.ndarray, data: np.ndarray, j: int) -> float:
    """db/dubar: nonzero only where the damping refers to the reflected motor inertia."""
    w = data[D_DAMP_ROTOR + j]
    k = p[P_K + j]
    if w == 0.0 or k <= 0.0:
        return 0.0
    jm, djm = _motor_inertia(p, data, j)
    inertia = data[D_DAMP_INERTIA + j] + w * jm
    if inertia <= 0.0:
        return 0.0
    b = 2.0 * data[D_ZETA + j] * math.sqrt(k * inertia)
    return 0.5 * b * w * djm / inertia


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
def _dmass_times(lg: tuple, data: np.ndarray, v0: float, v1: float, vg: float,
                 vl: float) -> tuple:
    """(dM/dgamma) v and (dM/dl) v for the reduced velocity v = [v0, v1, vg, vl] (motor part
    excluded: it depends on p only), as the reduced generalized forces
    (wg0, wg1, wg_gamma, wg_l, wl0, wl1, wl_gamma); the l entry of (dM/dl) v is zero."""
    c, sg, l, gd, ld, s, l3r = lg
    m3 = data[D_M3]
    return (-s * sg * vg + m3 * c * vl, s * c * vg + m3 * sg * vl, -s * sg * v0 + s * c * v1,
            m3 * c * v0 + m3 * sg * v1, m3 * c * vg, m3 * sg * vg,
            m3 * c * v0 + m3 * sg * v1 + 2.0 * m3 * l3r * vg)


@njit(cache=True, error_model="numpy")
def _bias_terms(lg: tuple, data: np.ndarray) -> tuple:
    """h(q, qd) in reduced form (h_x, h_y, h_gamma, h_l): Coriolis, centrifugal and gravity
    terms, M qdd + h = tau (section 1); h_phi = h_alpha = h_gamma, zero on the motors."""
    c, sg, l, gd, ld, s, l3r = lg
    m3, g = data[D_M3], data[D_GRAVITY]
    mt = data[D_M1] + data[D_M2] + m3
    return (-s * gd * gd * sg + 2.0 * m3 * ld * gd * c,
            s * gd * gd * c + 2.0 * m3 * ld * gd * sg + g * mt,
            2.0 * m3 * l3r * ld * gd + g * s * sg, -m3 * l3r * gd * gd - g * m3 * c)


@njit(cache=True, error_model="numpy")
def _bias(x: np.ndarray, data: np.ndarray, nq: int, h: np.ndarray) -> None:
    """h(q, qd) in full coordinates."""
    h[0], h[1], h[Q_PHI], h[Q_L] = _bias_terms(_leg(x, data, nq), data)
    h[Q_ALPHA] = h[Q_PHI]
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


@njit(cache=True, error_model="numpy", inline="always")
def _sub_bias_derivatives(lg: tuple, data: np.ndarray, nq: int, D: np.ndarray) -> None:
    """D[:, col] -= dh/d(column) for the columns h depends on (gamma, l, gamma_d, l_d)."""
    c, sg, l, gd, ld, s, l3r = lg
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


@njit(cache=True, error_model="numpy", inline="always")
def _forces(x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray, nq: int,
            D: np.ndarray, want: bool) -> tuple[float, float]:
    """Spring + damper forces (ts_alpha, ts_l) of section 2, eqs. 1-4: ts acts +1 on the
    joint and -1 on a SEA motor, the motor force F_j on `_force_index(j)`; with `want`,
    D[:, col] += dtau/d(column) of the generalized forces tau."""
    cu = 2 * nq
    cp = cu + NU
    ts0 = 0.0
    ts1 = 0.0
    for j in range(2):
        disp, wrel, k, b, dbdk, jq, m = _spring(x, p, data, nq, j)
        ts = k * disp + b * wrel
        if j == 0:
            ts0 = ts
        else:
            ts1 = ts
        if want:
            for col, val in ((jq, -k), (nq + jq, -b), (cp + P_K + j, disp + dbdk * wrel),
                             (cp + P_UBAR + j, _damping_ubar(p, data, j) * wrel)):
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
            D[_force_index(data, j), cu + j] += 1.0
    return ts0, ts1


# ---------------------------------------------------------------------------------------
# contact (section 3)


@njit(cache=True, error_model="numpy")
def _contact_terms(x: np.ndarray, lg: tuple, data: np.ndarray) -> tuple:
    """Rolling-foot constraints g = [x_f + r gamma - c, y_f - r], the distinct entries of
    J = dg/dq (J = [[1, 0, J02, J02, J04], [0, 1, J12, J12, J14]], zero on the motors) and
    a = Jdot qd: (g0, g1, J02, J04, J12, J14, a0, a1)."""
    c, sg, l, gd, ld, s, l3r = lg
    r = data[D_RFOOT]
    gam = x[Q_PHI] + x[Q_ALPHA]
    return (x[Q_X] + l * sg + r * gam - data[D_CONTACT], x[Q_Y] - l * c - r, l * c + r, sg,
            l * sg, -c, 2.0 * ld * gd * c - l * gd * gd * sg,
            2.0 * ld * gd * sg + l * gd * gd * c)


@njit(cache=True, error_model="numpy")
def _contact(x: np.ndarray, data: np.ndarray, nq: int, g: np.ndarray, J: np.ndarray,
             a: np.ndarray) -> None:
    """g, J (2, nq), a of `_contact_terms` as arrays."""
    g[0], g[1], j02, j04, j12, j14, a[0], a[1] = _contact_terms(x, _leg(x, data, nq), data)
    for i in range(2):
        for k in range(nq):
            J[i, k] = 0.0
    J[0, 0] = 1.0
    J[1, 1] = 1.0
    J[0, Q_PHI] = J[0, Q_ALPHA] = j02
    J[1, Q_PHI] = J[1, Q_ALPHA] = j12
    J[0, Q_L] = j04
    J[1, Q_L] = j14


@njit(cache=True, error_model="numpy", inline="always")
def _add_contact_derivatives(lg: tuple, nq: int, vg: float, vl: float,
                             lam0: float, lam1: float, D1: np.ndarray, D2: np.ndarray,
                             with_bias: bool) -> None:
    """D1[:, col] += (dJ/d col)^T lam, D2[:, col] -= (dJ/d col) v (+ d(Jdot qd)/d col if
    `with_bias`): the constraint part of a differentiated KKT right-hand side; v enters
    through its reduced entries vg = v_phi + v_alpha, vl = v_l."""
    c, sg, l, gd, ld, s, l3r = lg
    for col in (Q_PHI, Q_ALPHA):  # d/dgamma
        _add_reduced(D1, col, 1.0, 0.0, 0.0, -l * sg * lam0 + l * c * lam1,
                     c * lam0 + sg * lam1)
        D2[0, col] -= -l * sg * vg + c * vl
        D2[1, col] -= l * c * vg + sg * vl
    _add_reduced(D1, Q_L, 1.0, 0.0, 0.0, c * lam0 + sg * lam1, 0.0)
    D2[0, Q_L] -= c * vg
    D2[1, Q_L] -= sg * vg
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
# linear algebra: the structure of M and of the KKT systems, in scalars
#
# M = [[mt I, B, 0], [B^T, A, 0], [0, 0, diag(j_mot)]] on (x, y | phi, alpha, l | motors)
# with B = [bg, bg, bl], bg = s (c, sg), bl = m3 (sg, -c), A = [[j1 + jg, jg, 0],
# [jg, jg + jA, 0], [0, 0, m3 + jL]] (jA, jL: PEA rotor inertias); the SEA motor rows are
# decoupled. Both phases eliminate (x, y): qdd_xy = -a - E z with z = (phi, alpha, l)dd and
# E = [eg, eg, el]. Stance: E = the (x, y)-free part of J = [I, E] and a = Jdot qd (the
# contact rows); flight: E = B / mt, a = -f_xy / mt (the (x, y) rows of M qdd = f). The
# remaining rows, projected with T = [-E; I] (T^T J^T = 0 removes lam in stance), are
# Mr z = T^T (f - M [-a; 0]) with Mr = T^T M T = A + P, P spanned by the gamma direction
# (1, 1, 0) and l: P = [[pgg, pgg, pgl], [pgg, pgg, pgl], [pgl, pgl, pll]]. Mr's
# phi - alpha row difference is [j1, -jA, 0], which leaves a 2 x 2 SPD system in
# (gamma, l) accelerations: one reciprocal determinant per state, no pivoting, ~60 flops.
# Then lam = (M qdd - f)_xy (zero in flight).


@njit(cache=True, error_model="numpy")
def _factor(lg: tuple, p: np.ndarray, data: np.ndarray, nc: int) -> tuple:
    """(R, mot): R the reduced factorization of the phase's system (above), mot = (motor
    index hip, leg (-1: PEA), 1 / j_mot hip, leg)."""
    c, sg, l, gd, ld, s, l3r = lg
    m3 = data[D_M3]
    mt = data[D_M1] + data[D_M2] + m3
    imt = 1.0 / mt
    jg = data[D_J2] + data[D_J3] + data[D_M2] * data[D_L2] ** 2 + m3 * l3r * l3r
    ma = _motor_index(data, 0)
    ml = _motor_index(data, 1)
    jma = _motor_inertia(p, data, 0)[0]
    jml = _motor_inertia(p, data, 1)[0]
    ja = jma if ma < 0 else 0.0
    jl = jml if ml < 0 else 0.0
    j1 = data[D_J1]
    bg0, bg1, bl0, bl1 = s * c, s * sg, m3 * sg, -m3 * c
    if nc == 0:
        eg0, eg1, el0, el1 = bg0 * imt, bg1 * imt, bl0 * imt, bl1 * imt
    else:
        eg0, eg1, el0, el1 = l * c + data[D_RFOOT], l * sg, sg, -c
    pgg = mt * (eg0 * eg0 + eg1 * eg1) - 2.0 * (eg0 * bg0 + eg1 * bg1)
    pgl = mt * (eg0 * el0 + eg1 * el1) - (eg0 * bl0 + eg1 * bl1) - (el0 * bg0 + el1 * bg1)
    pll = mt * (el0 * el0 + el1 * el1) - 2.0 * (el0 * bl0 + el1 * bl1)
    ij = 1.0 / (j1 + ja)
    gp = jg + pgg + j1 * ja * ij
    lm = m3 + jl + pll
    idet = 1.0 / (gp * lm - pgl * pgl)
    return ((mt, imt, j1, ja, ij, gp, pgl, lm, idet, eg0, eg1, el0, el1, bg0, bg1, bl0, bl1),
            (ma, ml, 1.0 / jma, 1.0 / jml))


@njit(cache=True, error_model="numpy")
def _kkt_core(R: tuple, nc: int, f0: float, f1: float, f2: float, f3: float, f4: float,
              e0: float, e1: float) -> tuple:
    """[[M, -J^T], [J, 0]] [z; lam] = [f; e] on the base coordinates (nc = 0: M z = f,
    lam = 0) with the factorization R of `_factor`: returns (z0, ..., z4, lam0, lam1)."""
    mt, imt, j1, ja, ij, gp, pgl, lm, idet, eg0, eg1, el0, el1, bg0, bg1, bl0, bl1 = R
    if nc == 0:
        a0 = -f0 * imt
        a1 = -f1 * imt
        gf0 = 0.0  # f_xy + mt a
        gf1 = 0.0
    else:
        a0 = -e0
        a1 = -e1
        gf0 = f0 + mt * a0
        gf1 = f1 + mt * a1
    bag = bg0 * a0 + bg1 * a1 - eg0 * gf0 - eg1 * gf1
    rp = f2 + bag
    ra = f3 + bag
    rl = f4 + bl0 * a0 + bl1 * a1 - el0 * gf0 - el1 * gf1
    rg = (ja * rp + j1 * ra) * ij
    zg = (lm * rg - pgl * rl) * idet
    zl = (gp * rl - pgl * rg) * idet
    zp = (rp - ra + ja * zg) * ij
    q0 = -a0 - eg0 * zg - el0 * zl
    q1 = -a1 - eg1 * zg - el1 * zl
    if nc == 0:
        return q0, q1, zp, zg - zp, zl, 0.0, 0.0
    return (q0, q1, zp, zg - zp, zl, mt * q0 + bg0 * zg + bl0 * zl - f0,
            mt * q1 + bg1 * zg + bl1 * zl - f1)


@njit(cache=True, error_model="numpy", inline="always")
def _kkt_solve_columns(R: tuple, mot: tuple, nc: int, D: np.ndarray, Dl: np.ndarray,
                       ncol: int) -> None:
    """`_kkt_core` in place on the ncol right-hand sides (D[:, c], Dl[:, c]) (Dl gets
    zeros for nc = 0); the SEA motor rows are divided by their inertia. LLVM vectorizes
    this loop 16 columns at a time (4 x 4 wide); skipping the zero columns (x, y, t) by
    shortening or splitting the range made it scalar and slower (measured)."""
    for c in range(ncol):
        z0, z1, z2, z3, z4, l0, l1 = _kkt_core(R, nc, D[0, c], D[1, c], D[2, c], D[3, c],
                                               D[4, c], Dl[0, c], Dl[1, c])
        D[0, c] = z0
        D[1, c] = z1
        D[2, c] = z2
        D[3, c] = z3
        D[4, c] = z4
        Dl[0, c] = l0
        Dl[1, c] = l1
    for m, im in ((mot[0], mot[2]), (mot[1], mot[3])):
        if m >= 0:
            for c in range(ncol):
                D[m, c] *= im


# ---------------------------------------------------------------------------------------
# phase dynamics: flight M qdd + h = tau, stance KKT (section 3)


@njit(cache=True, error_model="numpy", inline="always")
def _dynamics(x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray, nc: int,
              want: bool, qdd: np.ndarray, o: int, D: np.ndarray,
              Dl: np.ndarray) -> tuple[float, float]:
    """Accelerations qdd[o : o + nq] (o < 0 and not `want`: not stored); returns the
    (stance, nc = 2) contact force lam (zero in flight); with `want`, their derivatives
    D[i, col] = d qdd_i / d col, Dl[r, col] = d lam_r / d col for the columns
    [x | u | p | t]. Differentiating K z = r gives K dz = dr - dK z, solved with the same
    factorization. The value path is scalar code (no array is allocated)."""
    nq = n_coordinates(data)
    ncol = _jac_columns(nq)
    lg = _leg(x, data, nq)
    R, mot = _factor(lg, p, data, nc)
    ma, ml, ima, iml = mot
    h0, h1, hg, hl = _bias_terms(lg, data)
    if want:
        for i in range(nq):
            for col in range(ncol):
                D[i, col] = 0.0
        for col in range(ncol):
            Dl[0, col] = 0.0
            Dl[1, col] = 0.0
    ts0, ts1 = _forces(x, u, p, data, nq, D, want)
    # tau - h: a SEA motor takes F - ts (decoupled), a PEA joint F + ts
    fa = ts0 - hg
    fl = ts1 - hl
    if ma >= 0:
        if o >= 0:
            qdd[o + ma] = (u[0] - ts0) * ima
    else:
        fa += u[0]
    if ml >= 0:
        if o >= 0:
            qdd[o + ml] = (u[1] - ts1) * iml
    else:
        fl += u[1]
    e0 = 0.0
    e1 = 0.0
    if nc > 0:
        a = _contact_terms(x, lg, data)
        e0 = -a[6]
        e1 = -a[7]
    z0, z1, z2, z3, z4, l0, l1 = _kkt_core(R, nc, -h0, -h1, -hg, fa, fl, e0, e1)
    if o >= 0:
        qdd[o] = z0
        qdd[o + 1] = z1
        qdd[o + 2] = z2
        qdd[o + 3] = z3
        qdd[o + 4] = z4
    if not want:
        return l0, l1
    _sub_bias_derivatives(lg, data, nq, D)
    wg0, wg1, wgg, wgl, wl0, wl1, wlg = _dmass_times(lg, data, z0, z1, z2 + z3, z4)
    _add_reduced(D, Q_PHI, -1.0, wg0, wg1, wgg, wgl)
    _add_reduced(D, Q_ALPHA, -1.0, wg0, wg1, wgg, wgl)
    _add_reduced(D, Q_L, -1.0, wl0, wl1, wlg, 0.0)
    for j in range(2):
        fi = _force_index(data, j)
        D[fi, 2 * nq + NU + P_UBAR + j] -= _motor_inertia(p, data, j)[1] * qdd[o + fi]
    if nc > 0:
        _add_contact_derivatives(lg, nq, z2 + z3, z4, l0, l1, D, Dl, True)
    # the d/dt column is zero (autonomous) and stays zero through the solve
    _kkt_solve_columns(R, mot, nc, D, Dl, ncol)
    return l0, l1


@njit(cache=True, error_model="numpy", inline="always")
def _phase_rhs(x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray, nc: int,
               out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    nq = n_coordinates(data)
    ncol = _jac_columns(nq)
    # qdd straight into out; with want_jac, d qdd in place in its rows of jac and d lam
    # (not needed) in rows 0, 1 of jac, overwritten below
    _dynamics(x, u, p, data, nc, want_jac, out, nq, jac[nq : 2 * nq], jac)
    for i in range(nq):
        out[i] = x[nq + i]
    if not want_jac:
        return
    for i in range(nq):
        for col in range(ncol):
            jac[i, col] = 0.0
        jac[i, nq + i] = 1.0


# The two dynamics kernels are compiled without numba's reference-counting runtime
# (`shooting.contract.allocation_free`; everything they call is compiled under it too):
# they allocate nothing, and the atomic incref/decref pairs numba otherwise puts around every
# array argument and view (its pruning pass left ~10 pairs in these functions) cost
# ~100 ns per call, as much as the model itself. An allocation added to this call tree
# fails to compile ("NRT required but not enabled"). `_phase_rhs`, `_dynamics` and the
# Jacobian helpers are inlined at numba IR level (inline="always"): no call boundaries.
@allocation_free(error_model="numpy")
def flight_rhs(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
               out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """Flight: xdot = [qd, M^{-1}(tau - h)] (section 3)."""
    _phase_rhs(x, u, p, data, 0, out, jac, want_jac)


@allocation_free(error_model="numpy")
def stance_rhs(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
               out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """Stance: xdot = [qd, qdd] of [[M, -J^T], [J, 0]] [qdd; lam] = [tau - h; -Jdot qd]."""
    _phase_rhs(x, u, p, data, 2, out, jac, want_jac)


@allocation_free(error_model="numpy")
def _stance_force(x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                  dummy: np.ndarray) -> tuple[float, float]:
    """Stance contact force lam, value only: no buffer, no refcounts (see flight_rhs)."""
    return _dynamics(x, u, p, data, 2, False, x, -1, dummy, dummy)


@njit(cache=True, error_model="numpy")
def _stance_force_jac(x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                      jac: np.ndarray, first: int) -> tuple[float, float]:
    """lam, and rows first..1 of d lam into jac[0 : 2 - first]; qdd, d qdd and d lam in a
    scratch buffer."""
    nq = n_coordinates(data)
    ncol = _jac_columns(nq)
    w = np.empty((nq + 3, ncol))
    Dl = w[nq + 1 :]
    lam = _dynamics(x, u, p, data, 2, True, w[nq], 0, w, Dl)
    for r in range(first, 2):
        for col in range(ncol):
            jac[r - first, col] = Dl[r, col]
    return lam


@njit(cache=True, error_model="numpy")
def contact_force(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                  out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """Stance contact force lam = [lambda_x, lambda_y] of the stance KKT system."""
    if want_jac:
        out[0], out[1] = _stance_force_jac(x, u, p, data, jac, 0)
    else:
        out[0], out[1] = _stance_force(x, u, p, data, jac)


@njit(cache=True, error_model="numpy")
def liftoff_guard(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                  out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """Liftoff: normal force lambda_y (direction -1)."""
    if want_jac:
        out[0] = _stance_force_jac(x, u, p, data, jac, 1)[1]
    else:
        out[0] = _stance_force(x, u, p, data, jac)[1]


@njit(cache=True, error_model="numpy")
def touchdown_guard(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                    out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """Touchdown: foot height y_f - r_foot (direction -1)."""
    nq = n_coordinates(data)
    ncol = _jac_columns(nq)
    c = math.cos(x[Q_PHI] + x[Q_ALPHA])
    out[0] = x[Q_Y] - x[Q_L] * c - data[D_RFOOT]
    if want_jac:
        sg = math.sin(x[Q_PHI] + x[Q_ALPHA])
        for col in range(ncol):
            jac[0, col] = 0.0
        jac[0, Q_Y] = 1.0
        jac[0, Q_PHI] = jac[0, Q_ALPHA] = x[Q_L] * sg
        jac[0, Q_L] = -c


@njit(cache=True, error_model="numpy")
def touchdown_rate(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                   out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """d/dt of the touchdown guard: the foot's vertical velocity. Section 4's switching
    has the foot descending at touchdown; a foot rising through the ground at the NLP's
    touchdown dipped below it before, where the motion really touched down."""
    nq = n_coordinates(data)
    ncol = _jac_columns(nq)
    g = x[Q_PHI] + x[Q_ALPHA]
    c, sg = math.cos(g), math.sin(g)
    gd = x[nq + Q_PHI] + x[nq + Q_ALPHA]
    out[0] = x[nq + Q_Y] - x[nq + Q_L] * c + x[Q_L] * sg * gd
    if want_jac:
        for col in range(ncol):
            jac[0, col] = 0.0
        jac[0, Q_PHI] = jac[0, Q_ALPHA] = x[nq + Q_L] * sg + x[Q_L] * c * gd
        jac[0, Q_L] = sg * gd
        jac[0, nq + Q_Y] = 1.0
        jac[0, nq + Q_L] = -c
        jac[0, nq + Q_PHI] = jac[0, nq + Q_ALPHA] = x[Q_L] * sg


# ---------------------------------------------------------------------------------------
# impact (section 3): [[M, -J^T], [J, 0]] [qd+; Lambda] = [M qd-; 0]


@njit(cache=True, error_model="numpy")
def _impact(x: np.ndarray, p: np.ndarray, data: np.ndarray, want: bool, qdp: np.ndarray,
            D: np.ndarray, M: np.ndarray, Mqm: np.ndarray, Dl: np.ndarray,
            lam: np.ndarray) -> float:
    """qd+ and the impulse Lambda into lam (2,) (and D[i, col] = d qd+_i / d col,
    Dl[r, col] = d Lambda_r / d col with `want`); returns the collision loss and leaves M
    in M, M qd- in Mqm."""
    nq = n_coordinates(data)
    ncol = _jac_columns(nq)
    lg = _leg(x, data, nq)
    R, mot = _factor(lg, p, data, 2)
    _mass_matrix(x, p, data, nq, M)
    for i in range(nq):
        si = 0.0
        for k in range(nq):
            si += M[i, k] * x[nq + k]
        Mqm[i] = si
    z0, z1, z2, z3, z4, l0, l1 = _kkt_core(R, 2, Mqm[0], Mqm[1], Mqm[2], Mqm[3], Mqm[4], 0.0,
                                           0.0)
    qdp[0], qdp[1], qdp[2], qdp[3], qdp[4] = z0, z1, z2, z3, z4
    lam[0] = l0
    lam[1] = l1
    for i in range(5, nq):
        qdp[i] = x[nq + i]  # a SEA motor is decoupled from the contact: M qd-/j_mot
    loss = 0.0
    for i in range(nq):
        dMv = Mqm[i]
        for k in range(nq):
            dMv -= M[i, k] * qdp[k]
        loss += 0.5 * (x[nq + i] - qdp[i]) * dMv
    if not want:
        return loss
    for i in range(nq):
        for col in range(ncol):
            D[i, col] = 0.0
    for r in range(2):
        for col in range(ncol):
            Dl[r, col] = 0.0
    v = x[nq:]
    wg0, wg1, wgg, wgl, wl0, wl1, wlg = _dmass_times(lg, data, v[0] - z0, v[1] - z1,
                                                     v[2] + v[3] - z2 - z3, v[4] - z4)
    _add_reduced(D, Q_PHI, 1.0, wg0, wg1, wgg, wgl)
    _add_reduced(D, Q_ALPHA, 1.0, wg0, wg1, wgg, wgl)
    _add_reduced(D, Q_L, 1.0, wl0, wl1, wlg, 0.0)
    for i in range(nq):
        for k in range(nq):
            D[i, nq + k] = M[i, k]
    for j in range(2):
        fi = _force_index(data, j)
        D[fi, 2 * nq + NU + P_UBAR + j] += _motor_inertia(p, data, j)[1] * (v[fi] - qdp[fi])
    _add_contact_derivatives(lg, nq, z2 + z3, z4, l0, l1, D, Dl, False)
    _kkt_solve_columns(R, mot, 2, D, Dl, ncol)
    return loss


@njit(cache=True, error_model="numpy")
def impact_jump(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """Touchdown impact map x- -> x+ = [q, qd+] (fully plastic, positions unchanged)."""
    nq = n_coordinates(data)
    ncol = _jac_columns(nq)
    w = np.empty((nq + 2, nq))
    Dl = np.empty((2, ncol))
    lam = np.empty(2)
    _impact(x, p, data, want_jac, w[nq], jac[nq : 2 * nq], w[:nq], w[nq + 1], Dl, lam)
    for i in range(nq):
        out[i] = x[i]
        out[nq + i] = w[nq, i]
    if want_jac:
        for i in range(nq):
            for col in range(ncol):
                jac[i, col] = 0.0
            jac[i, i] = 1.0


@njit(cache=True, error_model="numpy")
def impact_impulse(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                   out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """Touchdown impulse Lambda = [Lambda_x, Lambda_y] of the plastic impact's KKT system
    (section 3); a rolling foot that lands with tangential velocity can get Lambda_y < 0
    (the ground would pull), which section 4 forbids."""
    nq = n_coordinates(data)
    ncol = _jac_columns(nq)
    w = np.empty((nq + 2, nq))
    D = np.empty((nq, ncol))
    _impact(x, p, data, want_jac, w[nq], D, w[:nq], w[nq + 1], jac, out)


@njit(cache=True, error_model="numpy")
def _dot_dmass(x: np.ndarray, data: np.ndarray, nq: int, v: np.ndarray) -> tuple:
    """(v^T (dM/dgamma) v, v^T (dM/dl) v)."""
    vg = v[Q_PHI] + v[Q_ALPHA]
    wg0, wg1, wgg, wgl, wl0, wl1, wlg = _dmass_times(_leg(x, data, nq), data, v[0], v[1], vg,
                                                     v[Q_L])
    return (v[0] * wg0 + v[1] * wg1 + vg * wgg + v[Q_L] * wgl,
            v[0] * wl0 + v[1] * wl1 + vg * wlg)


@njit(cache=True, error_model="numpy")
def _add_kinetic_gradient(x: np.ndarray, p: np.ndarray, data: np.ndarray, nq: int,
                          v: np.ndarray, sign: float, row: np.ndarray) -> None:
    """row += sign * d(v^T M v / 2) / d(q, p) at fixed velocity v: M depends on gamma and
    l (the phi and alpha columns alike) and, through the motor inertias, on ubar."""
    dg, dl = _dot_dmass(x, data, nq, v)
    row[Q_PHI] += 0.5 * sign * dg
    row[Q_ALPHA] += 0.5 * sign * dg
    row[Q_L] += 0.5 * sign * dl
    for j in range(2):
        fi = _force_index(data, j)
        row[2 * nq + NU + P_UBAR + j] += 0.5 * sign * _motor_inertia(p, data, j)[1] * v[fi] ** 2


@njit(cache=True, error_model="numpy")
def impact_loss(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """Collision loss qd-^T M qd- / 2 - qd+^T M qd+ / 2 = (qd- - qd+)^T M (qd- - qd+) / 2."""
    nq = n_coordinates(data)
    ncol = _jac_columns(nq)
    D = np.empty((nq, ncol))
    w = np.empty((nq + 3, nq))
    M = w[:nq]
    qdp = w[nq]
    Mqm = w[nq + 1]
    Dl = np.empty((2, ncol))
    lam = np.empty(2)
    out[0] = _impact(x, p, data, want_jac, qdp, D, M, Mqm, Dl, lam)
    if not want_jac:
        return
    # T- - T+ with T = qd^T M qd / 2: differentiate both terms, qd+ through D
    Mqp = w[nq + 2]
    for i in range(nq):
        si = 0.0
        for k in range(nq):
            si += M[i, k] * qdp[k]
        Mqp[i] = si
    for col in range(ncol):
        jac[0, col] = 0.0
    for i in range(nq):
        mi = Mqp[i]
        for col in range(ncol):
            jac[0, col] -= mi * D[i, col]
    _add_kinetic_gradient(x, p, data, nq, x[nq:], 1.0, jac[0])
    _add_kinetic_gradient(x, p, data, nq, qdp, -1.0, jac[0])
    for i in range(nq):
        jac[0, nq + i] += Mqm[i]


# ---------------------------------------------------------------------------------------
# motor power, electrical losses, costs (sections 2, 4); these quadratures allocate
# nothing and run without refcounts like the dynamics (see flight_rhs)


@njit(cache=True, error_model="numpy")
def _motor_terms(x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray, nq: int,
                 j: int) -> tuple:
    """Joint j's motor: (force index fi, F, w, P = F w, e = ubar^2 / P_max F^2, de/dF,
    de/dubar) (section 2)."""
    fi = _force_index(data, j)
    w = x[nq + fi]
    F = u[j]
    ub = p[P_UBAR + j]
    cl = ub * ub / data[D_PMAX + j]
    return fi, F, w, F * w, cl * F * F, 2.0 * cl * F, 2.0 * ub / data[D_PMAX + j] * F * F


@allocation_free(error_model="numpy")
def motor_quad(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
               out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """[P_alpha, P_l, e_alpha, e_l]: motor power P = F w (w: SEA motor velocity, PEA joint
    velocity) and electrical loss rate e = ubar^2 / P_max F^2 (section 2)."""
    nq = n_coordinates(data)
    ncol = _jac_columns(nq)
    if want_jac:
        for r in range(4):
            for col in range(ncol):
                jac[r, col] = 0.0
    for j in range(2):
        fi, F, w, P, e, de_dF, de_dub = _motor_terms(x, u, p, data, nq, j)
        out[j] = P
        out[2 + j] = e
        if want_jac:
            jac[j, nq + fi] = F
            jac[j, 2 * nq + j] = w
            jac[2 + j, 2 * nq + j] = de_dF
            jac[2 + j, 2 * nq + NU + P_UBAR + j] = de_dub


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
           k: int, out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """The three cost integrands of section 4 from the motor powers and losses into
    out[0:3], jac[0:3] (k < 0), or only cost k into out[0], jac[0]. Scalar code, no buffer:
    cost r's derivative is cP[r] dP_j + ce[r] de_j summed over the joints."""
    nq = n_coordinates(data)
    ncol = _jac_columns(nq)
    fa, Fa, wa, Pa, ea, eFa, eua = _motor_terms(x, u, p, data, nq, 0)
    fl, Fl, wl, Pl, el, eFl, eul = _motor_terms(x, u, p, data, nq, 1)
    pa, da = _positive_part(Pa, eps)
    pl, dl = _positive_part(Pl, eps)
    pe, de = _positive_part(Pa + Pl + ea + el, eps)
    values = (pa + pl, ea + el, pe)
    cpa = (da, 0.0, de)
    cpl = (dl, 0.0, de)
    ce = (0.0, 1.0, de)
    for r in range(3):
        if k >= 0 and r != k:
            continue
        row = 0 if k >= 0 else r
        out[row] = values[r]
        if want_jac:
            for col in range(ncol):
                jac[row, col] = 0.0
            jac[row, nq + fa] = cpa[r] * Fa
            jac[row, nq + fl] = cpl[r] * Fl
            jac[row, 2 * nq] = cpa[r] * wa + ce[r] * eFa
            jac[row, 2 * nq + 1] = cpl[r] * wl + ce[r] * eFl
            jac[row, 2 * nq + NU + P_UBAR] = ce[r] * eua
            jac[row, 2 * nq + NU + P_UBAR + 1] = ce[r] * eul


@allocation_free(error_model="numpy")
def cost_quad(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
              out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """[positive motor work, electrical losses, positive electrical work] rates, max(., 0)
    smoothed with width data[D_SMOOTH] (section 4)."""
    _costs(x, u, p, data, data[D_SMOOTH], -1, out, jac, want_jac)


@allocation_free(error_model="numpy")
def cost_exact_quad(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                    out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """The three cost rates with the exact max(., 0): what a reported COT integrates."""
    _costs(x, u, p, data, 0.0, -1, out, jac, want_jac)


@allocation_free(error_model="numpy")
def objective_quad(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                   out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """The selected cost rate data[D_COST] (0, 1, 2) of cost_quad."""
    _costs(x, u, p, data, data[D_SMOOTH], int(data[D_COST]), out, jac, want_jac)


@allocation_free(error_model="numpy")
def loss_quad(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
              out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """Loss breakdown rates (section 4): damping power b w_rel^2 of hip and leg, negative
    motor work max(-P, 0) of hip and leg."""
    nq = n_coordinates(data)
    ncol = _jac_columns(nq)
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
            jac[j, 2 * nq + NU + P_UBAR + j] = _damping_ubar(p, data, j) * wrel * wrel
            jac[2 + j, nq + fi] = -dneg * u[j]
            jac[2 + j, 2 * nq + j] = -dneg * w


@allocation_free(error_model="numpy")
def effort_quad(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """Motor effort F_alpha^2 + F_l^2: the smooth stand-in cost of a homotopy's first
    stages (the true costs have kinks and flat directions far from an optimum)."""
    nq = n_coordinates(data)
    out[0] = u[0] * u[0] + u[1] * u[1]
    if want_jac:
        for col in range(_jac_columns(nq)):
            jac[0, col] = 0.0
        jac[0, 2 * nq] = 2.0 * u[0]
        jac[0, 2 * nq + 1] = 2.0 * u[1]


ACCOUNTING_NAMES = (
    "positive_motor_work", "electrical_losses", "positive_electrical_work",
    "damping_hip", "damping_leg", "negative_work_hip", "negative_work_leg",
    "positive_work_hip", "positive_work_leg", "electrical_losses_hip",
    "electrical_losses_leg", "motor_power",
)
N_ACCOUNTING = len(ACCOUNTING_NAMES)


@njit(cache=True, error_model="numpy")
def accounting_quad(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                    out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """Everything a result reports, as rates (ACCOUNTING_NAMES): the three exact cost
    rates, the loss breakdown (loss_quad), positive motor work and electrical losses per
    joint, and the signed total motor power (the energy balance of section 4)."""
    nq = n_coordinates(data)
    ncol = _jac_columns(nq)
    cost_exact_quad(t, x, u, p, data, out[0:3], jac[0:3], want_jac)
    loss_quad(t, x, u, p, data, out[3:7], jac[3:7], want_jac)
    motor = np.empty(4)
    mj = np.empty((4, ncol))
    motor_quad(t, x, u, p, data, motor, mj, want_jac)
    for j in range(2):
        pos, dpos = _positive_part(motor[j], 0.0)
        out[7 + j] = pos
        out[9 + j] = motor[2 + j]
        if want_jac:
            for col in range(ncol):
                jac[7 + j, col] = dpos * mj[j, col]
                jac[9 + j, col] = mj[2 + j, col]
    out[11] = motor[0] + motor[1]
    if want_jac:
        for col in range(ncol):
            jac[11, col] = mj[0, col] + mj[1, col]


@njit(cache=True, error_model="numpy")
def energy_quad(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray, data: np.ndarray,
                out: np.ndarray, jac: np.ndarray, want_jac: bool) -> None:
    """[kinetic qd^T M qd / 2, gravitational g sum m_i y_i, spring sum k d^2 / 2] energy."""
    nq = n_coordinates(data)
    ncol = _jac_columns(nq)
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
    _add_kinetic_gradient(x, p, data, nq, qd, 1.0, jac[0])
    for i in range(nq):
        jac[0, nq + i] = Mqd[i]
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
    F_lim - F, F_lim + F, w_lim - w, w_lim + w with F_lim = r c_lim P_max / ubar,
    w_lim = r ubar (1 - c_lim), r = data[D_LIMIT_SCALE] (1 in MODEL.md)."""
    nq = n_coordinates(data)
    ncol = _jac_columns(nq)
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
        scale = data[D_LIMIT_SCALE]
        flim = scale * cl * data[D_PMAX + j] / ub
        wlim = scale * ub * (1.0 - cl)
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
            jac[r + 2, cub] = jac[r + 3, cub] = scale * (1.0 - cl)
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
    ncol = _jac_columns(nq)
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
    ts = _forces(x, u, p, data, nq, np.empty((1, 1)), False)
    for i in range(nq):
        tau[i] = 0.0
    for j in range(2):
        m = _motor_index(data, j)
        tau[3 + j] += ts[j]
        if m >= 0:
            tau[m] -= ts[j]
        tau[_force_index(data, j)] += u[j]


@njit(cache=True, error_model="numpy")
def contact_kernel(x: np.ndarray, data: np.ndarray, foot: np.ndarray, g: np.ndarray,
                   J: np.ndarray, a: np.ndarray) -> None:
    """Foot centre (x_f, y_f), contact constraints g, J = dg/dq (2, nq), a = Jdot qd."""
    nq = n_coordinates(data)
    gam = x[Q_PHI] + x[Q_ALPHA]
    foot[0] = x[Q_X] + x[Q_L] * math.sin(gam)
    foot[1] = x[Q_Y] - x[Q_L] * math.cos(gam)
    _contact(x, data, nq, g, J, a)

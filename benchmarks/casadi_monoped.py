"""The monoped of MODEL.md sections 1-3 in CasADi SX: the peer model of issue 9's benchmark.

Derived from MODEL.md alone, not from `monoped.kernels`: the kinetic energy of the body
table gives M as its Hessian in qd, h follows from the Lagrangian as
`h = d(M qd)/dq qd - dT/dq + dV/dq` (the Christoffel/Coriolis terms written through the
chain rule, plus gravity), and the stance, impact and cost expressions are written as
the specification states them. CasADi's algorithmic differentiation then gives every
derivative. The fixed Table I numbers come from `monoped.parameters.FixedParameters`, so
the two implementations share data, not equations; `tests/project/test_casadi_peer.py` checks
that they agree to rounding.

    model = CasadiMonoped("PEA", "SEA")
    xdot = model.flight_rhs(x, u, p)           # casadi.Function, also callable on MX/SX
    x_plus, Lambda, loss = model.impact(x, p)

State `x = [q, qd]` with `q = [x, y, phi, alpha, l, (u_alpha if SEA hip), (u_l if SEA
leg)]`, controls `u = [F_alpha, F_l]`, parameters `p = [k_alpha, k_l, ubar_alpha,
ubar_l, u_off_alpha, u_off_l]` (`monoped.parameters.FREE_PARAMETER_NAMES` order; an
offset acts only on a PEA joint).

CasADi is an optional dependency (`pip install -e '.[benchmark]'`).
"""

from __future__ import annotations

import casadi as ca

from monoped.parameters import FREE_PARAMETER_NAMES, FixedParameters

GRAVITY = 1.0  # normalized units: m_o = l_o = g = 1
JOINTS = ("alpha", "l")  # hip, leg: the order of every per-joint pair
COST_NAMES = ("positive_motor_work", "electrical_losses", "positive_electrical_work")
LOSS_NAMES = ("damping_hip", "damping_leg", "negative_work_hip", "negative_work_leg")


def smooth_positive_part(z: ca.SX, eps: ca.SX | float) -> ca.SX:
    """max(z, 0) smoothed as (sqrt(z^2 + eps^2) + z) / 2 (exact for eps = 0)."""
    return (ca.sqrt(z * z + eps * eps) + z) / 2


def _spd_solve(M: ca.SX, b: ca.SX) -> ca.SX:
    """M^-1 b for a symmetric positive definite M by CasADi's sparse symbolic LDL^T
    (no pivoting needed; ~40 % fewer operations than the generic `casadi.solve`, a QR)."""
    D, LT, perm = ca.ldl(M)
    return ca.ldl_solve(b, D, LT, perm)


def _kkt_solve(M: ca.SX, J: ca.SX, a: ca.SX, b: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(z, lam) of [[M, -J^T], [J, 0]] [z; lam] = [a; b] with two constraint rows, by the
    Schur complement: lam = (J M^-1 J^T)^-1 (b - J M^-1 a), z = M^-1 (a + J^T lam)."""
    Y = _spd_solve(M, ca.horzcat(a, J.T))
    S = ca.mtimes(J, Y[:, 1:])
    r = b - ca.mtimes(J, Y[:, 0])
    det = S[0, 0] * S[1, 1] - S[0, 1] * S[1, 0]
    lam = ca.vertcat(S[1, 1] * r[0] - S[0, 1] * r[1], S[0, 0] * r[1] - S[1, 0] * r[0]) / det
    return Y[:, 0] + ca.mtimes(Y[:, 1:], lam), lam


class CasadiMonoped:
    """One actuator configuration (hip, leg in {"PEA", "SEA"}) as CasADi SX functions.

    Attributes are `casadi.Function`s of (x, u, p) (see each builder for its outputs) and
    the symbols and expressions they were built from (`x`, `u`, `p`, `M`, `h`, `tau`,
    `J`, ...), so a transcription can either call the functions or reuse expressions.
    """

    def __init__(self, hip: str = "PEA", leg: str = "SEA",
                 fixed: FixedParameters | None = None) -> None:
        self.hip, self.leg = hip.upper(), leg.upper()
        for a in (self.hip, self.leg):
            if a not in ("PEA", "SEA"):
                raise ValueError(f"actuator must be PEA or SEA, got {a!r}")
        self.fixed = FixedParameters() if fixed is None else fixed
        self.sea = (self.hip == "SEA", self.leg == "SEA")
        coords = ["x", "y", "phi", "alpha", "l"]
        coords += [f"u_{j}" for j, s in zip(JOINTS, self.sea, strict=True) if s]
        self.coordinates: tuple[str, ...] = tuple(coords)
        self.nq = len(coords)
        self.nx = 2 * self.nq
        self.nu = 2
        self.np = len(FREE_PARAMETER_NAMES)

        self.q = ca.SX.sym("q", self.nq)
        self.qd = ca.SX.sym("qd", self.nq)
        self.x = ca.vertcat(self.q, self.qd)
        self.u = ca.SX.sym("u", self.nu)
        self.p = ca.SX.sym("p", self.np)
        self.eps = ca.SX.sym("eps")
        self.c_contact = ca.SX.sym("c")
        self._build()

    # -- index helpers ------------------------------------------------------------------
    def joint_index(self, j: int) -> int:
        """Coordinate index of joint j (0: alpha, 1: l)."""
        return 3 + j

    def motor_index(self, j: int) -> int | None:
        """Coordinate index of joint j's SEA motor, None for a PEA joint."""
        if not self.sea[j]:
            return None
        return self.coordinates.index(f"u_{JOINTS[j]}")

    def force_index(self, j: int) -> int:
        """Coordinate the motor force F_j acts on; its velocity is the motor velocity w_j."""
        m = self.motor_index(j)
        return self.joint_index(j) if m is None else m

    # -- parameters of section 2 -------------------------------------------------------------
    def motor_inertia(self, j: int) -> ca.SX:
        """Reflected motor inertia j_unsc / ubar^2 of joint j (section 1)."""
        f = self.fixed
        j_unsc = (f.j_unsc_alpha, f.j_unsc_l)[j]
        return j_unsc / self.p[2 + j] ** 2

    def damping(self, j: int) -> ca.SX:
        """b = 2 zeta sqrt(k I), I = j_leg (hip) or m3 (leg): the inertia the spring moves
        with the foot free (section 2)."""
        f = self.fixed
        j_leg = f.j2 + f.m2 * f.l2**2 + f.j3 + f.m3 * (f.l_o - f.l3) ** 2
        inertia = (j_leg, f.m3)[j]
        zeta = (f.zeta_alpha, f.zeta_l)[j]
        return 2 * zeta * ca.sqrt(self.p[j] * inertia)

    def spring(self, j: int) -> tuple[ca.SX, ca.SX]:
        """(deflection, relative velocity) of joint j's spring-damper: SEA from the joint
        to its motor coordinate, PEA from the joint to the rest position + u_off."""
        f = self.fixed
        rest = (f.alpha_o, f.l_o)[j]
        jq = self.joint_index(j)
        m = self.motor_index(j)
        if m is None:
            return rest + self.p[4 + j] - self.q[jq], -self.qd[jq]
        return rest + self.q[m] - self.q[jq], self.qd[m] - self.qd[jq]

    # -- the model ----------------------------------------------------------------------
    def _build(self) -> None:
        f = self.fixed
        q, qd, u, p = self.q, self.qd, self.u, self.p
        gam = q[2] + q[3]
        e = ca.vertcat(ca.sin(gam), -ca.cos(gam))
        hip = q[0:2]
        self.gamma = gam
        self.foot = hip + q[4] * e

        # body table of section 1: (COM position, angle, mass, inertia)
        bodies = [
            (hip, q[2], f.m1, f.j1),
            (hip + f.l2 * e, gam, f.m2, f.j2),
            (hip + (q[4] - f.l3) * e, gam, f.m3, f.j3),
        ]
        T = 0
        V = 0
        for pos, ang, m, j in bodies:
            v = ca.jtimes(pos, q, qd)
            w = ca.jtimes(ang, q, qd)
            T += (m * ca.dot(v, v) + j * w * w) / 2
            V += GRAVITY * m * pos[1]
        for j in range(2):  # motor rotors: own coordinate (SEA) or joint diagonal (PEA)
            T += self.motor_inertia(j) * qd[self.force_index(j)] ** 2 / 2
        self.kinetic, self.potential = T, V
        self.M = ca.hessian(T, qd)[0]
        Mqd = ca.mtimes(self.M, qd)
        self.h = (ca.mtimes(ca.jacobian(Mqd, q), qd) - ca.gradient(T, q)
                  + ca.gradient(V, q))

        # springs, dampers, motors (section 2)
        tau = [ca.SX(0)] * self.nq
        self.damper_power = []
        for j in range(2):
            d, wrel = self.spring(j)
            k, b = p[j], self.damping(j)
            jq, m = self.joint_index(j), self.motor_index(j)
            if m is None:
                tau[jq] = k * d + b * wrel + u[j]
            else:
                ts = k * d + b * wrel
                tau[jq] = ts
                tau[m] = u[j] - ts
            self.damper_power.append(b * wrel**2)
        self.tau = ca.vertcat(*tau)

        # motors: velocity, power, electrical loss rate
        self.w = ca.vertcat(*[qd[self.force_index(j)] for j in range(2)])
        self.P = u * self.w
        ubar = p[2:4]
        pmax = ca.DM([f.P_max_alpha, f.P_max_l])
        self.e_loss = ubar**2 / pmax * u**2
        clim = ca.DM([f.c_lim_alpha, f.c_lim_l])
        self.force_limit = clim * pmax / ubar
        self.velocity_limit = ubar * (1 - clim)

        # rolling contact (section 3)
        self.g_contact = ca.vertcat(self.foot[0] + f.r_foot * gam - self.c_contact,
                                    self.foot[1] - f.r_foot)
        self.J = ca.jacobian(self.g_contact, q)
        self.Jdot_qd = ca.mtimes(ca.jacobian(ca.mtimes(self.J, qd), q), qd)

        # flight: M qdd + h = tau
        qdd_flight = _spd_solve(self.M, self.tau - self.h)
        # stance: [[M, -J^T], [J, 0]] [qdd; lambda] = [tau - h; -Jdot qd]
        qdd_stance, self.lam = _kkt_solve(self.M, self.J, self.tau - self.h, -self.Jdot_qd)
        # touchdown: [[M, -J^T], [J, 0]] [qd+; Lambda] = [M qd-; 0], positions unchanged
        qd_plus, self.Lambda = _kkt_solve(self.M, self.J, Mqd, ca.SX(2, 1))
        loss = (ca.dot(qd, Mqd) - ca.dot(qd_plus, ca.mtimes(self.M, qd_plus))) / 2

        # costs and the loss breakdown (section 4)
        pos = smooth_positive_part
        eps = self.eps
        cost = ca.vertcat(pos(self.P[0], eps) + pos(self.P[1], eps),
                          ca.sum1(self.e_loss),
                          pos(ca.sum1(self.P + self.e_loss), eps))
        losses = ca.vertcat(self.damper_power[0], self.damper_power[1],
                            pos(-self.P[0], 0), pos(-self.P[1], 0))

        x = self.x
        self.foot_height = ca.Function("foot_height", [x], [self.foot[1] - f.r_foot],
                                       ["x"], ["height"])
        self.foot_velocity = ca.Function(
            "foot_velocity", [x], [ca.jtimes(self.foot[1], self.q, self.qd)], ["x"], ["vy"])
        self.flight_rhs = ca.Function("flight_rhs", [x, u, p], [ca.vertcat(qd, qdd_flight)],
                                      ["x", "u", "p"], ["xdot"])
        self.stance_rhs = ca.Function("stance_rhs", [x, u, p], [ca.vertcat(qd, qdd_stance)],
                                      ["x", "u", "p"], ["xdot"])
        self.contact_force = ca.Function("contact_force", [x, u, p], [self.lam],
                                         ["x", "u", "p"], ["lambda"])
        self.impact = ca.Function("impact", [x, p], [ca.vertcat(q, qd_plus), self.Lambda, loss],
                                  ["x", "p"], ["x_plus", "Lambda", "loss"])
        self.contact_constraints = ca.Function("contact_constraints", [x, self.c_contact],
                                               [self.g_contact], ["x", "c"], ["g"])
        self.mass_matrix = ca.Function("mass_matrix", [x, p], [self.M], ["x", "p"], ["M"])
        self.bias = ca.Function("bias", [x, p], [self.h], ["x", "p"], ["h"])
        self.generalized_forces = ca.Function("generalized_forces", [x, u, p], [self.tau],
                                              ["x", "u", "p"], ["tau"])
        self.motor = ca.Function("motor", [x, u, p], [ca.vertcat(self.P, self.e_loss)],
                                 ["x", "u", "p"], ["P_e"])
        self.motor_velocity = ca.Function("motor_velocity", [x], [self.w], ["x"], ["w"])
        self.limits = ca.Function("limits", [p], [self.force_limit, self.velocity_limit],
                                  ["p"], ["F_lim", "w_lim"])
        self.cost_rates = ca.Function("cost_rates", [x, u, p, eps], [cost],
                                      ["x", "u", "p", "eps"], ["rates"])
        self.loss_rates = ca.Function("loss_rates", [x, u, p], [losses],
                                      ["x", "u", "p"], ["rates"])

    def __repr__(self) -> str:
        return f"CasadiMonoped(hip={self.hip!r}, leg={self.leg!r})"


__all__ = ["COST_NAMES", "LOSS_NAMES", "CasadiMonoped", "smooth_positive_part"]

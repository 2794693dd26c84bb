"""Touchdown impact map of MODEL.md section 3:
[[M, -J^T], [J, 0]] [qd+; Lambda] = [M qd-; 0], positions unchanged, collision loss
qd-^T M qd- / 2 - qd+^T M qd+ / 2 >= 0."""

import itertools
import zlib

import numpy as np
import pytest

from monoped import Monoped
from monoped import kernels as kn
from monoped.model import random_state

CONFIGS = list(itertools.product(("PEA", "SEA"), ("PEA", "SEA")))


def touchdown_states(model, rng, n=10):
    """States with the foot on the ground (y_f = r_foot) and moving down."""
    nq = model.nq
    for _ in range(n):
        x = random_state(model, rng, scale=1.5)
        q, qd = x[:nq], x[nq:]
        q[1] = model.fixed.r_foot + q[4] * np.cos(q[2] + q[3])
        J = model.contact_jacobian(q)
        if J[1] @ qd > -0.1:
            qd[1] -= 0.1 + J[1] @ qd  # make the foot descend
        yield q, qd


def parameters(model, rng):
    ubar = rng.uniform(0.5, 4, 2)
    return model.parameter_vector({"ubar_alpha": ubar[0], "ubar_l": ubar[1]})


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
def test_impact_stops_the_contact_point_and_loses_kinetic_energy(hip, leg):
    """J qd+ = 0; the loss is >= 0 and equals the kinetic-energy drop; positions are
    unchanged; M (qd+ - qd-) = J^T Lambda lies in the range of J^T, Lambda is what
    `impact_impulse` reports, with a pushing (positive) normal impulse."""
    model = Monoped(hip, leg)
    rng = np.random.default_rng(zlib.crc32(f"impact{hip}{leg}".encode()))
    nq = model.nq
    for q, qd in touchdown_states(model, rng):
        p = parameters(model, rng)
        qdp, loss = model.impact(q, qd, p)
        J = model.contact_jacobian(q)
        np.testing.assert_allclose(J @ qdp, 0.0, atol=1e-12)
        kinetic_drop = (model.energy_terms(q, qd, p)[0] - model.energy_terms(q, qdp, p)[0])
        assert loss > 0.0
        assert abs(loss - kinetic_drop) <= 1e-12 * max(1.0, loss)
        x, out = np.concatenate([q, qd]), np.empty(model.nx)
        kn.impact_jump(0.0, x, np.zeros(2), p, model.data, out, np.empty((1, 1)), False)
        np.testing.assert_array_equal(out[:nq], q)
        M = model.mass_matrix(q, p)
        impulse = np.linalg.lstsq(J.T, M @ (qdp - qd), rcond=None)[0]
        np.testing.assert_allclose(J.T @ impulse, M @ (qdp - qd), atol=1e-12)
        Lam = np.empty(2)
        kn.impact_impulse(0.0, x, np.zeros(2), p, model.data, Lam, np.empty((1, 1)), False)
        np.testing.assert_allclose(Lam, impulse, rtol=1e-10, atol=1e-12)
        # without tangential contact velocity the normal impulse pushes; with it, the
        # bilateral no-slip constraint may also pull (no friction limit, MODEL.md sec. 4)
        qd_normal = qd - np.linalg.pinv(J[:1]) @ (J[:1] @ qd)
        if J[1] @ qd_normal < 0:
            assert np.linalg.solve(J @ np.linalg.solve(M, J.T), -J @ qd_normal)[1] > 0.0
            kn.impact_jump(0.0, np.concatenate([q, qd_normal]), np.zeros(2), p, model.data,
                           out, np.empty((1, 1)), False)
            impulse = np.linalg.lstsq(J.T, M @ (out[nq:] - qd_normal), rcond=None)[0]
            assert impulse[1] > 0.0


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
def test_motor_inertia_in_impact(hip, leg):
    """Section 1 in the impact: a SEA motor coordinate's velocity is unchanged and the rest
    of qd+ does not depend on that motor's ubar; a PEA motor's reflected inertia
    j_unsc / ubar^2 sits on its joint and changes qd+."""
    model = Monoped(hip, leg)
    rng = np.random.default_rng(zlib.crc32(f"motor{hip}{leg}".encode()))
    names = model.coordinates
    for q, qd in touchdown_states(model, rng, 5):
        p = parameters(model, rng)
        qdp = model.impact(q, qd, p)[0]
        for j, (joint, act) in enumerate((("alpha", model.hip), ("l", model.leg))):
            p2 = p.copy()
            p2[2 + j] *= 0.5  # ubar of this joint's motor: 4x its reflected inertia
            qdp2 = model.impact(q, qd, p2)[0]
            if act == "SEA":
                m = names.index("u_" + joint)
                # unchanged up to rounding in the Schur-complement solve
                assert qdp[m] == pytest.approx(qd[m], rel=1e-14, abs=1e-15)
                assert qdp2[m] == pytest.approx(qd[m], rel=1e-14, abs=1e-15)
                np.testing.assert_allclose(qdp2, qdp, rtol=0, atol=1e-13)
            else:
                assert np.abs(qdp2 - qdp).max() > 1e-4

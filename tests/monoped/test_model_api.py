"""The Python API of the monoped model (`monoped.Monoped`): configurations and their
coordinates (MODEL.md section 1), parameter handling, the motor, cost and loss
definitions of sections 2 and 4, and the path constraints of section 4."""

import itertools
import subprocess
import sys

import numpy as np
import pytest

from monoped import Monoped
from monoped import kernels as kn
from monoped.model import COST_NAMES, random_state
from monoped.parameters import FREE_PARAMETERS

CONFIGS = list(itertools.product(("PEA", "SEA"), ("PEA", "SEA")))


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
def test_coordinates_in_model_order(hip, leg):
    """Section 1: [x, y, phi, alpha, l] then u_alpha (SEA hip), u_l (SEA leg)."""
    model = Monoped(hip=hip, leg=leg)
    expected = ["x", "y", "phi", "alpha", "l"]
    expected += ["u_alpha"] * (hip == "SEA") + ["u_l"] * (leg == "SEA")
    assert list(model.coordinates) == expected
    assert model.nq == len(expected) and model.nx == 2 * len(expected)
    assert kn.n_coordinates(model.data) == model.nq


def test_invalid_configuration_and_overrides_raise_value_error():
    """Unknown actuators, unknown or out-of-range fixed parameters are refused clearly."""
    with pytest.raises(ValueError, match="hip actuator"):
        Monoped(hip="XEA")
    with pytest.raises(ValueError, match="leg actuator"):
        Monoped(leg=3)
    with pytest.raises(ValueError, match="unknown fixed parameter 'mass'"):
        Monoped(mass=1.0)
    with pytest.raises(ValueError, match="m1"):
        Monoped(m1=-1.0)
    with pytest.raises(ValueError):
        Monoped(m1="heavy")
    with pytest.raises(ValueError, match="unknown free parameter"):
        Monoped().parameter_vector({"k": 1.0})
    with pytest.raises(ValueError, match="6 entries"):
        Monoped().parameter_vector([1.0, 2.0])
    with pytest.raises(ValueError, match="q must have 6"):
        Monoped().mass_matrix(np.zeros(5))


def test_overrides_and_parameters_reach_the_kernels():
    """A fixed override changes `data`; parameter_vector defaults to the initial values."""
    base, heavy = Monoped(), Monoped(m1=0.9)
    assert heavy.fixed.m1 == 0.9
    assert heavy.data[kn.D_M1] == 0.9 and base.data[kn.D_M1] == base.fixed.m1
    q = np.array([0, 1, 0.1, 0.2, 0.9, 0.0])
    assert heavy.mass_matrix(q)[0, 0] - base.mass_matrix(q)[0, 0] == pytest.approx(0.2)
    vec = base.parameter_vector()
    np.testing.assert_array_equal(vec, [fp.initial for fp in FREE_PARAMETERS])
    assert base.parameter_vector({"k_l": 7.0})[1] == 7.0
    assert base.stance_data(0.25)[kn.D_CONTACT] == 0.25
    assert base.data[kn.D_CONTACT] == 0.0


def test_import_is_light():
    """`from monoped import Monoped` pulls in neither the shooting core (only its compile
    cache, `shooting.jitcache`), the CLI, plotting nor Ipopt (numba and numpy only)."""
    heavy = ["shooting.transcription", "shooting.nlp", "monoped.cli", "monoped.config",
             "matplotlib", "cyipopt"]
    code = f"import sys; from monoped import Monoped; print([m in sys.modules for m in {heavy}])"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == str([False] * len(heavy))


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
def test_motor_power_losses_and_costs_follow_definitions(hip, leg):
    """Sections 2 and 4: P = F w (w: SEA motor velocity, PEA joint velocity),
    e = ubar^2 / P_max F^2, the three cost integrands, the loss breakdown b w_rel^2 and
    max(-P, 0); the smoothed max lies above the exact one and converges to it."""
    model = Monoped(hip, leg)
    f = model.fixed
    rng = np.random.default_rng(len(model.coordinates) + 10 * (hip == "SEA"))
    names = model.coordinates
    j_leg = f.j2 + f.m2 * f.l2**2 + f.j3 + f.m3 * (f.l_o - f.l3) ** 2
    for _ in range(20):
        x = random_state(model, rng)
        q, qd = x[:model.nq], x[model.nq:]
        F = rng.uniform(-2, 2, 2)
        p = model.parameter_vector({"ubar_alpha": rng.uniform(0.5, 3), "ubar_l": 1.7})
        w = []
        damping = []
        for joint, act, zeta, inertia, k in (("alpha", hip, f.zeta_alpha, j_leg, p[0]),
                                             ("l", leg, f.zeta_l, f.m3, p[1])):
            i = names.index(joint)
            motor_vel = qd[names.index("u_" + joint)] if act == "SEA" else qd[i]
            w.append(motor_vel)
            wrel = motor_vel - qd[i] if act == "SEA" else -qd[i]
            damping.append(2 * zeta * np.sqrt(k * inertia) * wrel**2)
        P = F * np.array(w)
        e = p[2:4] ** 2 / np.array([f.P_max_alpha, f.P_max_l]) * F**2
        np.testing.assert_allclose(model.motor_power(q, qd, F, p), P, rtol=1e-15)
        np.testing.assert_allclose(model.electrical_loss_rate(F, p), e, rtol=1e-15)
        exact = [np.maximum(P, 0).sum(), e.sum(), max((P + e).sum(), 0.0)]
        np.testing.assert_allclose(model.cost_rates(q, qd, F, p), exact, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(model.loss_rates(q, qd, F, p),
                                   damping + list(np.maximum(-P, 0)), rtol=1e-13, atol=1e-15)
        smooth = model.cost_rates(q, qd, F, p, smoothing=1e-2)
        assert np.all(smooth >= np.array(exact) - 1e-15)
        assert np.all(smooth - exact <= 1e-2)
        np.testing.assert_allclose(model.cost_rates(q, qd, F, p, smoothing=1e-9), exact,
                                   atol=1e-9)
        for k, name in enumerate(COST_NAMES):
            out = np.empty(1)
            kn.objective_quad(0.0, x, F, p, model.kernel_data(cost=name), out,
                              np.empty((1, 1)), False)
            assert out[0] == pytest.approx(exact[k], abs=1e-15)


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
@pytest.mark.parametrize("phase", ["flight", "stance"])
def test_path_constraints_follow_section_4(hip, leg, phase):
    """Section 4 path constraints, each row g >= 0: 0.5 <= l <= 1.15, SEA |u_l| <= 0.15 and
    |u_a| <= pi/4, |F| <= c_lim P_max / ubar, |w| <= ubar (1 - c_lim), stance lambda_y >= 0
    (and the optional friction cone), flight y_f >= r_foot."""
    model = Monoped(hip, leg)
    f = model.fixed
    rng = np.random.default_rng(7 + model.nq)
    mu = 0.6 if phase == "stance" else 0.0
    names = model.path_constraint_names(phase, mu)
    assert len(names) == kn.path_constraint_count(model.kernel_data(mu=mu), phase == "stance")
    x = random_state(model, rng)
    q, qd = x[:model.nq], x[model.nq:]
    F = rng.uniform(-1, 1, 2)
    p = model.parameter_vector({"ubar_alpha": 1.3, "ubar_l": 2.9})
    g = dict(zip(names, model.path_constraints(q, qd, F, p, phase, mu), strict=True))
    assert g["l_min"] == pytest.approx(q[4] - 0.5) and g["l_max"] == pytest.approx(1.15 - q[4])
    for j, (joint, act, umax) in enumerate((("alpha", hip, np.pi / 4), ("l", leg, 0.15))):
        i = model.coordinates.index(("u_" if act == "SEA" else "") + joint)
        if act == "SEA":
            assert g[f"u_{joint}_upper"] == pytest.approx(umax - q[i])
            assert g[f"u_{joint}_lower"] == pytest.approx(umax + q[i])
        flim = f.c_lim_alpha * f.P_max_alpha / p[2 + j]
        wlim = p[2 + j] * (1 - f.c_lim_alpha)
        assert g[f"F_{joint}_upper"] == pytest.approx(flim - F[j])
        assert g[f"F_{joint}_lower"] == pytest.approx(flim + F[j])
        assert g[f"w_{joint}_upper"] == pytest.approx(wlim - qd[i])
        assert g[f"w_{joint}_lower"] == pytest.approx(wlim + qd[i])
    if phase == "flight":
        assert g["foot_height"] == pytest.approx(model.foot_position(q)[1] - f.r_foot)
    else:
        lam = model.stance_acceleration(q, qd, F, p)[1]
        assert g["lambda_y"] == pytest.approx(lam[1])
        assert g["friction_upper"] == pytest.approx(mu * lam[1] - lam[0])
        assert g["friction_lower"] == pytest.approx(mu * lam[1] + lam[0])


def test_kernels_compile_for_the_contract_signature():
    """docs/kernel-contract.md: every kernel accepts exactly
    (float64, float64[::1] x 5, float64[:, ::1], boolean) -> none, the type the shooting
    core calls it through."""
    from numba import types

    vec, mat = types.float64[::1], types.float64[:, ::1]
    args = (types.float64, vec, vec, vec, vec, vec, mat, types.boolean)
    names = ["flight_rhs", "stance_rhs", "touchdown_guard", "liftoff_guard", "impact_jump",
             "impact_loss", "contact_force", "motor_quad", "cost_quad", "cost_exact_quad",
             "objective_quad", "loss_quad", "energy_quad", "flight_path", "stance_path"]
    for name in names:
        kernel = getattr(kn, name)
        kernel.compile(args)
        assert kernel.overloads[args].signature.return_type == types.none

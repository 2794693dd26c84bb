"""What each damping ratio refers to (MODEL.md section 2, `model.damping`).

The default is MODEL.md's `b_alpha = 2 zeta_alpha sqrt(k_alpha j_leg)`, `b_l = 2 zeta_l
sqrt(k_l m3)` to the last bit; each alternative gives the coefficient its formula says,
with derivatives that match central differences (the rotor-inertia reference moves with
the free no-load speed); a bad choice is a configuration error.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_model_derivatives import KERNELS, central_differences, evaluate, random_arguments
from test_model_dynamics import CONFIGS, seeded, test_passive_model_conserves_energy

from monoped import Monoped
from monoped.config import ConfigError, config_from_dict
from monoped.parameters import DampingReference, FixedParameters

FIXED = FixedParameters()
J_LEG = FIXED.j2 + FIXED.m2 * FIXED.l2**2 + FIXED.j3 + FIXED.m3 * (FIXED.l_o - FIXED.l3) ** 2
PARAMETERS = {"k_alpha": 7.3, "k_l": 31.0, "ubar_alpha": 1.7, "ubar_l": 2.6}


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
def test_default_is_model_md_to_the_bit(hip, leg):
    """No `damping` and DampingReference() both give exactly 2 zeta sqrt(k j_leg) and
    2 zeta sqrt(k m3) (the kernels' own coefficient, read through the damping power)."""
    p = PARAMETERS
    expected = [2.0 * FIXED.zeta_alpha * math.sqrt(p["k_alpha"] * J_LEG),
                2.0 * FIXED.zeta_l * math.sqrt(p["k_l"] * FIXED.m3)]
    for model in (Monoped(hip, leg), Monoped(hip, leg, damping=DampingReference())):
        assert model.damping_coefficients(p).tolist() == expected


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
def test_each_reference_gives_its_formula(hip, leg):
    """rotor_inertia: 2 zeta sqrt(k j_unsc / ubar^2); total_mass: 2 zeta_l sqrt(k_l
    (m1 + m2 + m3)); coefficient: the given b, whatever k and zeta are."""
    p = PARAMETERS
    zeta = {"zeta_alpha": 0.15, "zeta_l": 0.3}
    rotor = Monoped(hip, leg, DampingReference(hip="rotor_inertia", leg="rotor_inertia"), **zeta)
    np.testing.assert_allclose(rotor.damping_coefficients(p), [
        2 * 0.15 * math.sqrt(p["k_alpha"] * FIXED.j_unsc_alpha / p["ubar_alpha"] ** 2),
        2 * 0.3 * math.sqrt(p["k_l"] * FIXED.j_unsc_l / p["ubar_l"] ** 2)], rtol=1e-15)
    mass = Monoped(hip, leg, DampingReference(leg="total_mass"), **zeta)
    b = mass.damping_coefficients(p)
    assert b[1] == pytest.approx(2 * 0.3 * math.sqrt(p["k_l"] * 1.0), rel=1e-15)
    assert b[0] == pytest.approx(2 * 0.15 * math.sqrt(p["k_alpha"] * J_LEG), rel=1e-15)
    fixed = Monoped(hip, leg, DampingReference(hip="coefficient", hip_coefficient=0.42,
                                               leg="coefficient", leg_coefficient=0.0), **zeta)
    for k in (0.5, 80.0):
        assert fixed.damping_coefficients({**p, "k_alpha": k, "k_l": k}).tolist() == [0.42, 0.0]


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
@pytest.mark.parametrize("name", ["flight_rhs", "stance_rhs", "loss_quad", "accounting_quad"])
def test_rotor_reference_derivatives_match_central_differences(hip, leg, name):
    """With b depending on ubar (rotor_inertia) and with a fixed b, the Jacobians of the
    kernels that carry b (dynamics, loss and accounting rates) still match central
    differences to 1e-6 relative, the ubar column included."""
    size, data_kw = KERNELS[name]
    kernel = getattr(__import__("monoped.kernels", fromlist=[name]), name)
    rng = seeded("damping", hip, leg, name)
    for damping in (DampingReference(hip="rotor_inertia", leg="rotor_inertia"),
                    DampingReference(hip="coefficient", hip_coefficient=0.3, leg="total_mass")):
        model = Monoped(hip, leg, damping)
        data = model.kernel_data(**data_kw)
        n = size(model)
        x, u, p = random_arguments(model, rng)
        jac = evaluate(kernel, n, 0.7, x, u, p, data)[1]
        fd = central_differences(kernel, n, 0.7, x, u, p, data)
        scale = np.maximum(1.0, np.abs(fd).max(axis=1, keepdims=True))
        assert (np.abs(jac - fd) / (np.abs(fd) + 1e-2 * scale)).max() < 1e-6


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
def test_passive_model_still_conserves_energy_with_damping_off(hip, leg):
    """The passive-model energy test (zeta = 0, no motor force) holds unchanged under the
    default reference, which the model builds through DampingReference now."""
    for phase in ("flight", "stance"):
        test_passive_model_conserves_energy(hip, leg, phase)


def test_rotor_reference_with_zero_ratio_dissipates_nothing():
    """zeta = 0 under the rotor reference and a zero fixed coefficient: b = 0 exactly."""
    for damping in (DampingReference("rotor_inertia", "rotor_inertia"),
                    DampingReference("coefficient", "coefficient", 0.0, 0.0)):
        model = Monoped("SEA", "PEA", damping, zeta_alpha=0.0, zeta_l=0.0)
        assert model.damping_coefficients(PARAMETERS).tolist() == [0.0, 0.0]


@pytest.mark.parametrize(("damping", "key"), [
    ({"hip": "rotor"}, "model.damping.hip"),
    ({"leg": "leg_inertia"}, "model.damping.leg"),
    ({"hip": "coefficient"}, "model.damping.hip_coefficient"),
    ({"leg_coefficient": 0.1}, "model.damping.leg_coefficient"),
    ({"hip": "coefficient", "hip_coefficient": -0.1}, "model.damping.hip_coefficient"),
    ({"hip": "coefficient", "hip_coefficient": "big"}, "model.damping.hip_coefficient"),
    ({"hips": "leg_inertia"}, "model.damping.hips"),
])
def test_bad_damping_reference_is_a_config_error(damping, key):
    """A bad value names the file and the key, as every key of the schema does."""
    with pytest.raises(ConfigError) as err:
        config_from_dict({"model": {"damping": damping}}, source="bad.yaml")
    assert err.value.file == "bad.yaml" and err.value.path == key


def test_bad_damping_reference_is_a_model_error():
    """A coefficient reference without its coefficient is refused by the model."""
    with pytest.raises(ValueError, match="hip_coefficient"):
        Monoped("PEA", "SEA", DampingReference(hip="coefficient"))


def test_sensitivities_differentiate_the_same_damping_reference():
    """dCOT*/dtheta (monoped.sensitivity) rebuilds the model with theta moved: under a
    variant's damping reference, not MODEL.md's."""
    from monoped.sensitivity import model_with

    damping = DampingReference(hip="rotor_inertia", leg="total_mass")
    moved = model_with(Monoped("SEA", "SEA", damping, zeta_l=0.1), zeta_alpha=0.3)
    again = Monoped("SEA", "SEA", damping, zeta_l=0.1, zeta_alpha=0.3)
    assert moved.damping == damping
    assert moved.damping_coefficients(PARAMETERS).tolist() == \
        again.damping_coefficients(PARAMETERS).tolist()

"""Exact first derivatives of every monoped kernel against central finite differences.

Covers MODEL.md sections 1-4: the flight and stance right-hand sides (d qdd and d lambda
w.r.t. q, qd, F, p), the guards, the impact map and loss, motor power, costs, losses,
energy and path constraints, in all four actuator configurations.
"""

import itertools
import zlib

import numpy as np
import pytest

from monoped import Monoped
from monoped import kernels as kn
from monoped.model import random_state

CONFIGS = list(itertools.product(("PEA", "SEA"), ("PEA", "SEA")))

# kernel name -> (output size function, kernel_data keywords)
KERNELS = {
    "flight_rhs": (lambda m: m.nx, {}),
    "stance_rhs": (lambda m: m.nx, {"contact": 0.3}),
    "touchdown_guard": (lambda m: 1, {}),
    "touchdown_rate": (lambda m: 1, {}),
    "liftoff_guard": (lambda m: 1, {"contact": 0.3}),
    "impact_jump": (lambda m: m.nx, {}),
    "impact_loss": (lambda m: 1, {}),
    "impact_impulse": (lambda m: 2, {}),
    "effort_quad": (lambda m: 1, {}),
    "accounting_quad": (lambda m: kn.N_ACCOUNTING, {}),
    "contact_force": (lambda m: 2, {}),
    "motor_quad": (lambda m: 4, {}),
    "cost_quad": (lambda m: 3, {"smoothing": 0.05}),
    "cost_exact_quad": (lambda m: 3, {}),
    "objective_quad": (lambda m: 1, {"smoothing": 0.02, "cost": 2}),
    "loss_quad": (lambda m: 4, {}),
    "energy_quad": (lambda m: 3, {}),
    "flight_path": (lambda m: len(m.path_constraint_names("flight")), {}),
    "stance_path": (lambda m: len(m.path_constraint_names("stance", 0.7)), {"mu": 0.7}),
}


def random_arguments(model, rng):
    """A random state, control and parameter vector inside the parameter bounds."""
    x = random_state(model, rng)
    u = rng.uniform(-1.0, 1.0, 2)
    p = model.parameter_vector({
        "k_alpha": rng.uniform(1.0, 30.0), "k_l": rng.uniform(5.0, 60.0),
        "ubar_alpha": rng.uniform(0.5, 4.0), "ubar_l": rng.uniform(0.5, 4.0),
        "u_off_alpha": rng.uniform(-0.5, 0.5), "u_off_l": rng.uniform(-0.1, 0.1),
    })
    return x, u, p


def evaluate(kernel, n, t, x, u, p, data, want_jac=True):
    out = np.full(n, np.nan)
    jac = np.full((n, x.size + u.size + p.size + 1), np.nan)
    kernel(t, x, u, p, data, out, jac, want_jac)
    return out, jac


def central_differences(kernel, n, t, x, u, p, data, step=1e-5):
    """Central differences over the columns [x | u | p | t] of the contract."""
    z = np.concatenate([x, u, p, [t]])
    nx, nu = x.size, u.size
    cols = []
    for k in range(z.size):
        h = step * max(1.0, abs(z[k]))
        zp, zm = z.copy(), z.copy()
        zp[k] += h
        zm[k] -= h
        fp = evaluate(kernel, n, zp[-1], zp[:nx], zp[nx:nx + nu], zp[nx + nu:-1], data, False)[0]
        fm = evaluate(kernel, n, zm[-1], zm[:nx], zm[nx:nx + nu], zm[nx + nu:-1], data, False)[0]
        cols.append((fp - fm) / (2.0 * h))
    return np.array(cols).T


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
@pytest.mark.parametrize("name", list(KERNELS))
def test_jacobian_matches_central_differences(hip, leg, name):
    """Every Jacobian block [d/dx | d/du | d/dp | d/dt] of kernel `name` equals central
    differences to 1e-6 relative (row scale), on several random states."""
    model = Monoped(hip, leg)
    size, data_kw = KERNELS[name]
    kernel = getattr(kn, name)
    data = model.kernel_data(**data_kw)
    rng = np.random.default_rng(zlib.crc32(f"{hip}{leg}{name}".encode()))
    n = size(model)
    for _ in range(3):
        x, u, p = random_arguments(model, rng)
        out, jac = evaluate(kernel, n, 0.7, x, u, p, data)
        out_nojac = evaluate(kernel, n, 0.7, x, u, p, data, want_jac=False)[0]
        np.testing.assert_array_equal(out, out_nojac)
        assert np.all(np.isfinite(jac))
        fd = central_differences(kernel, n, 0.7, x, u, p, data)
        # relative 1e-6 per entry, plus an absolute floor at the finite differences'
        # own noise level (1e-8 of the row's largest entry) for entries near zero
        scale = np.maximum(1.0, np.abs(fd).max(axis=1, keepdims=True))
        err = np.abs(jac - fd) / (np.abs(fd) + 1e-2 * scale)
        assert err.max() < 1e-6, (
            f"{name} {hip}/{leg}: max rel. error {err.max():.2e} at (row, col) "
            f"{np.unravel_index(err.argmax(), err.shape)}"
        )


@pytest.mark.parametrize(("hip", "leg"), CONFIGS)
def test_touchdown_rate_is_the_guards_time_derivative(hip, leg):
    """touchdown_rate = d/dt touchdown_guard along any motion: the guard's position
    gradient times the velocities (the guard depends on positions only)."""
    model = Monoped(hip, leg)
    rng = np.random.default_rng(7)
    nq = model.nq
    for _ in range(3):
        x, u, p = random_arguments(model, rng)
        _, dg = evaluate(kn.touchdown_guard, 1, 0.0, x, u, p, model.data)
        rate, _ = evaluate(kn.touchdown_rate, 1, 0.0, x, u, p, model.data)
        assert np.all(dg[0, nq:] == 0.0)
        assert rate[0] == pytest.approx(dg[0, :nq] @ x[nq:], rel=1e-12, abs=1e-14)
        # the model's method, against the contact Jacobian's row of the foot height
        vy = model.contact_jacobian(x[:nq])[1] @ x[nq:]
        assert model.foot_velocity(x[:nq], x[nq:]) == pytest.approx(vy, rel=1e-12,
                                                                    abs=1e-14)

"""The CasADi peer model (benchmarks/casadi_monoped.py, issue 9) against monoped.kernels.

The peer is derived from MODEL.md sections 1-3 independently (Lagrangian by CasADi AD);
the kernels by hand. Agreement to rounding at random states in all four configurations
means the benchmark compares two solvers of the same problem, and cross-checks both
derivations. Skipped when CasADi (the optional `benchmark` extra) is absent.
"""

import importlib.util
import pathlib
import sys

import numpy as np
import pytest

ca = pytest.importorskip("casadi")

from monoped import Monoped  # noqa: E402
from monoped import kernels as kn  # noqa: E402
from monoped.model import random_state  # noqa: E402

CONFIGS = [("PEA", "PEA"), ("PEA", "SEA"), ("SEA", "PEA"), ("SEA", "SEA")]
EPS = 1e-3  # cost smoothing width
N_STATES = 25  # random states per configuration
RTOL = 1e-12  # values: max |peer - kernel| / max |kernel| (seen: <= 7e-14)
RTOL_JAC = 1e-12  # Jacobians: AD against hand derivation (seen: <= 1.3e-14)


def _load(name):
    """A module of benchmarks/ (scripts, not a package) by file, registered by name."""
    if name not in sys.modules:
        path = pathlib.Path(__file__).resolve().parents[2] / "benchmarks" / f"{name}.py"
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


peer = _load("casadi_monoped")


def _samples(model, seed):
    """Random states, controls and parameters (PEA offsets nonzero so they take part)."""
    rng = np.random.default_rng(seed)
    for _ in range(N_STATES):
        x = random_state(model, rng)
        u = rng.uniform(-1.0, 1.0, 2)
        p = model.parameter_vector({
            "k_alpha": rng.uniform(0.5, 60.0), "k_l": rng.uniform(0.5, 60.0),
            "ubar_alpha": rng.uniform(0.3, 4.0), "ubar_l": rng.uniform(0.3, 4.0),
            "u_off_alpha": rng.uniform(-0.3, 0.3), "u_off_l": rng.uniform(-0.1, 0.1)})
        yield x, u, p


def _kernel(model, name, n, x, u, p, data):
    out = np.empty(n)
    jac = np.empty((n, model.ncol))
    getattr(kn, name)(0.0, x, u, p, data, out, jac, True)
    return out, jac


def _rel(a, b):
    a, b = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
    return np.max(np.abs(a - b)) / max(np.max(np.abs(a)), 1e-300)


@pytest.fixture(scope="module", params=CONFIGS, ids=["/".join(c) for c in CONFIGS])
def pair(request):
    hip, leg = request.param
    return Monoped(hip, leg), peer.CasadiMonoped(hip, leg)


def _peer_values(cm, x, u, p):
    """kernel name -> (output size, the peer's value), smoothing EPS where it applies."""
    x_plus, _, loss = cm.impact(x, p)
    lam = cm.contact_force(x, u, p)
    return {
        "flight_rhs": (cm.nx, cm.flight_rhs(x, u, p)),
        "stance_rhs": (cm.nx, cm.stance_rhs(x, u, p)),
        "contact_force": (2, lam),
        "liftoff_guard": (1, lam[1]),
        "impact_jump": (cm.nx, x_plus),
        "impact_loss": (1, loss),
        "touchdown_guard": (1, cm.foot_height(x)),
        "touchdown_rate": (1, cm.foot_velocity(x)),
        "cost_quad": (3, cm.cost_rates(x, u, p, EPS)),
        "cost_exact_quad": (3, cm.cost_rates(x, u, p, 0.0)),
        "loss_quad": (4, cm.loss_rates(x, u, p)),
        "motor_quad": (4, cm.motor(x, u, p)),
    }


def test_values_match_kernels(pair):
    """MODEL.md sections 1-4: flight and stance dynamics (M qdd + h = tau, stance KKT),
    contact force lambda, plastic impact map and collision loss, foot height, motor power
    and electrical loss rate, the three (smoothed and exact) cost integrands and the loss
    breakdown agree with the numba kernels to 1e-12 relative at random states."""
    model, cm = pair
    data = model.kernel_data(smoothing=EPS)
    worst = {}
    for x, u, p in _samples(model, 1):
        for name, (n, value) in _peer_values(cm, x, u, p).items():
            ref = _kernel(model, name, n, x, u, p, data)[0]
            worst[name] = max(worst.get(name, 0.0), _rel(ref, value))
    bad = {k: v for k, v in worst.items() if not v < RTOL}
    assert not bad, f"relative errors above {RTOL}: {bad}"


def test_jacobians_match_kernels(pair):
    """The kernels' hand-derived Jacobians [d/dx | d/du | d/dp] of the dynamics, contact
    force, impact map and cost integrands equal CasADi's AD of the peer (d/dt = 0)."""
    model, cm = pair
    data = model.kernel_data(smoothing=EPS)
    z = ca.vertcat(cm.x, cm.u, cm.p)
    exprs = {
        "flight_rhs": cm.flight_rhs(cm.x, cm.u, cm.p),
        "stance_rhs": cm.stance_rhs(cm.x, cm.u, cm.p),
        "contact_force": cm.contact_force(cm.x, cm.u, cm.p),
        "impact_jump": cm.impact(cm.x, cm.p)[0],
        "cost_quad": cm.cost_rates(cm.x, cm.u, cm.p, EPS),
        "touchdown_rate": cm.foot_velocity(cm.x),
    }
    jac = {name: ca.Function(name, [cm.x, cm.u, cm.p], [ca.jacobian(e, z)])
           for name, e in exprs.items()}
    worst = {}
    for x, u, p in _samples(model, 2):
        for name, fn in jac.items():
            ad = np.array(fn(x, u, p))
            ref = _kernel(model, name, ad.shape[0], x, u, p, data)[1]
            assert np.all(ref[:, -1] == 0.0)  # autonomous
            worst[name] = max(worst.get(name, 0.0), _rel(ref[:, :-1], ad))
    bad = {k: v for k, v in worst.items() if not v < RTOL_JAC}
    assert not bad, f"relative Jacobian errors above {RTOL_JAC}: {bad}"


def test_impact_impulse(pair):
    """MODEL.md section 3, touchdown: the peer's impulse Lambda (no kernel returns it)
    satisfies M (qd+ - qd-) = J^T Lambda with the kernels' M, J and qd+, and the foot is
    at rest after it (J qd+ = 0)."""
    model, cm = pair
    nq = model.nq
    for x, _, p in _samples(model, 3):
        q, qd = x[:nq], x[nq:]
        x_plus, Lam, _ = cm.impact(x, p)
        qd_plus = model.impact(q, qd, p)[0]
        M, J = model.mass_matrix(q, p), model.contact_jacobian(q)
        lhs = M @ (qd_plus - qd)
        assert _rel(lhs, J.T @ np.array(Lam).ravel()) < 1e-11
        assert np.max(np.abs(J @ np.array(x_plus).ravel()[nq:])) < 1e-12 * np.max(np.abs(qd))


def test_limits_match_path_kernels(pair):
    """Section 2 limits: the peer's |F| <= c_lim P_max / ubar and |w| <= ubar (1 - c_lim)
    give the motor rows of the kernels' flight_path (F_lim -+ F, w_lim -+ w)."""
    model, cm = pair
    data = model.kernel_data()
    n = len(model.path_constraint_names("flight"))
    first = 2 + 2 * (model.nq - 5)  # after the leg-length and SEA motor-position rows
    for x, u, p in _samples(model, 4):
        rows = _kernel(model, "flight_path", n, x, u, p, data)[0][first:first + 8]
        F_lim, w_lim = (np.array(v).ravel() for v in cm.limits(p))
        w = np.array(cm.motor_velocity(x)).ravel()
        mine = np.concatenate([[F_lim[j] - u[j], F_lim[j] + u[j], w_lim[j] - w[j],
                                w_lim[j] + w[j]] for j in range(2)])
        assert _rel(rows, mine) < RTOL


# ---------------------------------------------------------------------------------------
# the peer's stride OCP (benchmarks/casadi_stride.py)


stride = _load("casadi_stride")  # imports the registered casadi_monoped


@pytest.fixture(scope="module")
def passive_stride():
    """Descent and stance of a passive stride simulated with the project's event-driven
    simulator (touchdown and liftoff located by guards), as a plain-data guess."""
    from monoped.stride import simulate_stride

    model = Monoped("PEA", "SEA")
    params = {"k_alpha": 2.0, "k_l": 20.0, "ubar_alpha": 2.0, "ubar_l": 0.5}
    x0 = np.array([0.0, 1.1, 0.0, 0.3, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    sim = simulate_stride(model, x0, model.parameter_vector(params), rtol=1e-11, atol=1e-13,
                          sensitivities=False)
    guess = {"durations": {}, "parameters": params, "phases": {}}
    for ph, res in zip(stride.PHASES[:2], sim.phases[:2], strict=True):
        t = np.linspace(res.t0, res.t1, 401)
        X = np.array([sim.sol(ti) for ti in t])
        X[0], X[-1] = res.x0, res.x1  # the states on either side of the events
        guess["durations"][ph] = res.t1 - res.t0
        guess["phases"][ph] = {"times": t - res.t0, "states": X, "controls": np.zeros((401, 2))}
    guess["durations"]["ascent"] = 0.5  # the passive ascent never reaches an apex: unused
    guess["phases"]["ascent"] = guess["phases"]["descent"]
    return guess


@pytest.mark.parametrize("transcription, integrator", [
    ("collocation", None), ("multiple_shooting", "rk"), ("multiple_shooting", "cvodes")])
def test_stride_rows_vanish_on_simulated_motion(passive_stride, transcription, integrator):
    """MODEL.md sections 3-4 as the peer transcribes them: on a motion simulated with the
    project's own integrator and event location, the descent and stance dynamics rows
    (collocation defects, interval continuity) vanish to discretization accuracy, and the
    touchdown (foot height 0, impact map), impulse (Lambda_y >= 0) and liftoff (lambda_y
    = 0) rows to the simulator's accuracy; so the two codes pose the same switching."""
    problem = stride.build("PEA", "SEA", intervals=(8, 12, 8), transcription=transcription,
                           integrator=integrator or "rk", clearance=0.0)
    w0 = stride.initial_point(problem, passive_stride)
    v = stride.constraint_violations(problem, w0)
    for group in ("descent:continuity", "descent:defects", "stance:continuity",
                  "stance:defects"):
        assert v.get(group, 0.0) < 2e-4, (group, v.get(group))
    for group in ("touchdown:foot_height", "touchdown:impact_map", "touchdown:impulse",
                  "liftoff:lambda_y"):
        assert v[group] < 1e-8, (group, v[group])
    # node path constraints of the two phases hold on this slow passive motion
    assert max(val for k, val in v.items() if k.startswith(("descent:nodes",
                                                            "stance:nodes"))) == 0.0


def test_guess_round_trip():
    """A result's `phases` is a guess: interpolating it back onto the same grid gives the
    same node states and controls (and parameters, durations), so stages chain exactly
    (up to the rounding of normalized times)."""
    problem = stride.build("SEA", "PEA", intervals=(3, 4, 3), transcription="multiple_shooting",
                           steps=1)
    rng = np.random.default_rng(5)
    w = rng.uniform(0.1, 0.9, problem.lbx.size)
    w = np.clip(w, problem.lbx, problem.ubx)
    result = stride._result(problem, w, {"f": 0.0, "lam_x": w * 0, "lam_g": np.zeros(
        problem.lbg.size)}, {"return_status": "-", "success": True, "iter_count": 0}, 0.0, 0.0)
    np.testing.assert_allclose(stride.initial_point(problem, result), w, rtol=1e-13, atol=1e-15)


def test_clearance_taper():
    """The peer's swing clearance profile is ours (monoped.ocp.clearance_taper, MODEL.md
    section 4): 1 away from the contacts, 0 at touchdown and liftoff, cubic over the
    quarter of the phase next to them."""
    from monoped.ocp import clearance_taper as ours

    taper = stride.clearance_taper
    assert taper(0.0, "descent") == 1.0 and taper(1.0, "descent") == 0.0
    assert taper(0.0, "ascent") == 0.0 and taper(1.0, "ascent") == 1.0
    assert taper(0.875, "descent") == pytest.approx(0.125)
    assert taper(0.125, "ascent") == pytest.approx(0.125)
    for tau in np.linspace(0.0, 1.0, 17):
        for phase in ("descent", "ascent"):
            assert taper(tau, phase) == ours(tau, phase, 0.25)
    with pytest.raises(ValueError):
        taper(0.5, "stance")

"""The parametric sensitivity of an optimum (shooting.parametric) on problems whose optimum
is known as a function of the parameter, and against central differences of re-solves.

Double integrator s'' = u (x = [s, v]), rest to rest over the fixed time T to the
distance d, min int u^2: J* = 12 d^2 / T^3, so dJ*/dd = 24 d / T^3 and dJ*/dT =
-36 d^2 / T^4 (d enters the final-state bounds, T the fixed duration's: both are bounds of
the NLP). The optimal motion is linear in d, so dw*/dd = w* / d exactly.

Cart with linear drag c, periodic up to the shift V T (the monoped's velocity enters the
same way): J* = c^2 V^2 T, so dJ*/dV = 2 c^2 V T, dJ*/dc = 2 c V^2 T (c in the dynamics'
data, V in the periodicity rows).

With a bound on the velocity below the unconstrained peak 1.5 d / T, the bound is
strongly active at the middle nodes; at the peak exactly it is weakly active (touched
with a zero multiplier).
"""

import numpy as np
import pytest

from shooting import OdeSystem
from shooting.condensing import transcribe
from shooting.examples import effort_quad, linear_data, linear_rhs
from shooting.guess import Guess
from shooting.layout import ShootingOptions
from shooting.ocp import Ocp, OcpPhase
from shooting.parametric import envelope_derivatives, parametric_sensitivity, predict
from shooting.solve import SolverOptions, solve

TIGHT = SolverOptions(tolerance=1e-11, constraint_tolerance=1e-11,
                      hessian_approximation="exact")
TRANSCRIPTIONS = pytest.mark.parametrize("transcription", ["lifted", "condensed"])
N = 8


def double_integrator(drag: float = 0.0) -> OdeSystem:
    data = linear_data(np.array([[0.0, 1.0], [0.0, -drag]]), np.array([[0.0], [1.0]]),
                       np.zeros((2, 0)), np.zeros(2))
    return OdeSystem(linear_rhs, 2, 1, data=data)


def rest_to_rest(theta, transcription="lifted", v_max=np.inf):
    d, T = theta
    phase = OcpPhase("move", double_integrator(), N, (T, T), state_upper=[np.inf, v_max],
                     initial_lower=[0, 0], initial_upper=[0, 0], final_lower=[d, 0],
                     final_upper=[d, 0], lagrange=effort_quad)
    return transcribe(Ocp([phase], nu=1, np=0),
                      ShootingOptions("rk4", 3, transcription=transcription))


def cart(theta, transcription="lifted"):
    V, c, T = theta[0], theta[1], 2.0
    phase = OcpPhase("cruise", double_integrator(drag=c), 6, (T, T),
                     initial_lower=[0, -np.inf], initial_upper=[0, np.inf],
                     lagrange=effort_quad)
    ocp = Ocp([phase], nu=1, np=0, periodic=True, periodic_shift=[V, 0.0],
              periodic_controls=True)
    return transcribe(ocp, ShootingOptions("rk4", 8, transcription=transcription))


def solved(nlp, T):
    n = nlp.layouts[0].N
    r = solve(nlp, Guess([np.zeros((n + 1, 2))], [np.zeros((n + 1, 1))], np.zeros(0), [T]),
              TIGHT)
    assert r.success, r.message
    return r


def resolve_differences(make, theta, k, h):
    """Central differences of the re-solved optimum (objective, point) in theta_k."""
    out = []
    for s in (1.0, -1.0):
        t = np.array(theta, float)
        t[k] += s * h
        out.append(solved(make(t), 1.0))
    return ((out[0].objective - out[1].objective) / (2 * h), (out[0].w - out[1].w) / (2 * h))


@TRANSCRIPTIONS
def test_rest_to_rest_cost_derivatives_are_analytic(transcription):
    """dJ*/dd and dJ*/dT of rest-to-rest equal the analytic 24 d / T^3 and -36 d^2 / T^4."""
    theta = np.array([1.5, 1.2])
    d, T = theta

    def make(t):
        return rest_to_rest(t, transcription)

    nlp = make(theta)
    r = solved(nlp, T)
    s = parametric_sensitivity(nlp, r.w, r.solution.multipliers, make, theta, ("d", "T"))
    exact = [24 * d / T**3, -36 * d**2 / T**4]
    np.testing.assert_allclose(s.dobjective, exact, rtol=1e-8)
    # the envelope theorem alone (values of the rebuilt NLP, no tangent): the same rates
    np.testing.assert_allclose(envelope_derivatives(nlp, r.w, r.solution.multipliers, make,
                                                    theta), exact, rtol=1e-8)
    np.testing.assert_allclose(s.dobjective_tangent, exact, rtol=1e-6)
    # the optimum is linear in d: w*(d) = d w*(1) (but for the duration, the last variable)
    move = np.arange(nlp.n) < nlp.n - 1
    np.testing.assert_allclose(s.dw[move, 0], r.w[move] / d, atol=1e-8)
    # the tangent in T against re-solves
    _, dw_T = resolve_differences(make, theta, 1, 1e-4)
    np.testing.assert_allclose(s.dw[:, 1], dw_T, atol=1e-5 * np.abs(dw_T).max())
    assert s.kkt_residual < 1e-10
    assert not s.singular
    assert s.second_order


@TRANSCRIPTIONS
def test_periodic_shift_and_drag_derivatives_are_analytic(transcription):
    """dJ*/dV and dJ*/dc of the periodic cruise equal 2 c^2 V T and 2 c V^2 T."""
    theta = np.array([1.3, 0.7])
    V, c, T = 1.3, 0.7, 2.0

    def make(t):
        return cart(t, transcription)

    nlp = make(theta)
    r = solved(nlp, T)
    assert r.objective == pytest.approx(c**2 * V**2 * T, rel=1e-9)
    s = parametric_sensitivity(nlp, r.w, r.solution.multipliers, make, theta, ("V", "c"))
    np.testing.assert_allclose(s.dobjective, [2 * c**2 * V * T, 2 * c * V**2 * T], rtol=1e-7)
    for k in range(2):
        dF, dw = resolve_differences(make, theta, k, 1e-4)
        assert s.dobjective[k] == pytest.approx(dF, rel=1e-6)
        np.testing.assert_allclose(s.dw[:, k], dw, atol=1e-5 * max(1.0, np.abs(dw).max()))


# -- the full primal-dual tangent against re-solves ------------------------------------------
#
# Two problems with the velocity and a model parameter (the drag c, in the dynamics' data),
# theta = (V, c), whose optima have bounds strongly active that move with both:
# * the periodic cruise with a free duration T in [1.5, 3]: J* = c^2 V^2 T is least at the
#   lower bound T = 1.5, whose multiplier c^2 V^2 (up to the discretization) moves with
#   V and c; V enters the periodicity rows as the shift V T, so their Jacobian's T
#   column is -V (the monoped's velocity enters so: x(T) = x(0) + v T, T free);
# * the sprint: rest to rest over V T in T = 1 with drag, the control held in
#   [-7, 7]: it saturates at the start (upper bound) and at the end (lower bound), by
#   amounts that move with V (the final-state bound) and c (the dynamics, so the matching
#   rows' Jacobian).
# Each tangent (dw, dlambda, dz_L, dz_U) is compared with central differences of the
# optimum re-solved at theta +- h (fixed variables aside: Ipopt treats them as parameters
# and reports no multiplier of theirs). A wrong sign of the lower-bound multipliers'
# tangent, or the theta-derivative of J^T lambda left out of the right-hand side, each
# puts errors of the size of the tangent itself into these comparisons.

def cruise_free_duration(theta, transcription="lifted"):
    V, c = theta
    phase = OcpPhase("cruise", double_integrator(drag=c), 6, (1.5, 3.0),
                     initial_lower=[0, -np.inf], initial_upper=[0, np.inf],
                     lagrange=effort_quad)
    ocp = Ocp([phase], nu=1, np=0, periodic=True, periodic_shift=[V, 0.0],
              periodic_controls=True)
    return transcribe(ocp, ShootingOptions("rk4", 8, transcription=transcription))


def sprint(theta, transcription="lifted", u_max=7.0):
    V, c = theta
    phase = OcpPhase("sprint", double_integrator(drag=c), N, (1.0, 1.0),
                     initial_lower=[0, 0], initial_upper=[0, 0], final_lower=[V, 0],
                     final_upper=[V, 0], lagrange=effort_quad)
    ocp = Ocp([phase], nu=1, np=0, control_lower=-u_max, control_upper=u_max)
    return transcribe(ocp, ShootingOptions("rk4", 3, transcription=transcription))


def resolved_tangent(make, theta, k, T, h=1e-4):
    """Central differences of the re-solved optimum in theta_k: (dw, dlambda, dz_L, dz_U)."""
    sides = []
    for s in (1.0, -1.0):
        t = np.array(theta, float)
        t[k] += s * h * max(1.0, abs(theta[k]))
        r = solved(make(t), T)
        m = r.solution.multipliers
        sides.append((r.w, m.constraints, m.lower, m.upper))
    step = 2 * h * max(1.0, abs(theta[k]))
    return [(a - b) / step for a, b in zip(*sides, strict=True)]


@pytest.mark.parametrize(("make", "theta", "T", "lower", "upper"), [
    (cruise_free_duration, (1.3, 0.7), 2.0, ["lower:T.cruise"], []),
    (sprint, (1.5, 0.7), 1.0, ["lower:u[7][0]", "lower:u[8][0]"],
     ["upper:u[0][0]", "upper:u[1][0]", "upper:u[2][0]"]),
])
@TRANSCRIPTIONS
def test_the_full_tangent_matches_resolves_for_a_velocity_and_a_model_parameter(
        make, theta, T, lower, upper, transcription):
    """dw*/dtheta and the tangents of the constraint, lower- and upper-bound multipliers,
    for the velocity V and the drag c, equal central differences of re-solves (to 1e-5
    of each tangent's size; they agree to about 1e-8)."""
    theta = np.array(theta)

    def build(t):
        return make(t, transcription)

    nlp = build(theta)
    r = solved(nlp, T)
    s = parametric_sensitivity(nlp, r.w, r.solution.multipliers, build, theta, ("V", "c"))
    assert s.second_order and s.weakly_active_names() == []
    held = s.active_names()
    if transcription == "lifted":          # the condensed NLP names its variables as it has
        assert held == [*lower, *upper]
    free = nlp.lower != nlp.upper
    for k in range(2):
        dw, dlam, dzl, dzu = resolved_tangent(build, theta, k, T)
        for name, ours, theirs in (
                ("dw", s.dw[:, k], dw),
                ("dlambda", s.dmultipliers.constraints[:, k], dlam),
                ("dz_L", s.dmultipliers.lower[free, k], dzl[free]),
                ("dz_U", s.dmultipliers.upper[free, k], dzu[free])):
            size = max(np.abs(theirs).max(), 1e-3)
            assert np.abs(ours - theirs).max() <= 1e-5 * size, (name, k, ours, theirs)
        # the held bounds' multipliers do move: the comparison is not of zeros
        for held_here, dz in ((lower, dzl), (upper, dzu)):
            if held_here:
                assert np.abs(dz[free]).max() > 0.1


def test_multipliers_follow_ipopts_sign_convention():
    """grad f + J^T lambda - z_L + z_U = 0 with cyipopt's mult_g; the other sign of lambda
    leaves a residual of the size of the gradient."""
    theta = np.array([1.5, 1.0])
    nlp = rest_to_rest(theta)
    r = solved(nlp, 1.0)
    s = parametric_sensitivity(nlp, r.w, r.solution.multipliers, rest_to_rest, theta)
    assert s.stationarity < 1e-8
    assert s.stationarity_flipped > 1.0


@TRANSCRIPTIONS
def test_active_velocity_bound_is_held_and_the_tangent_matches_resolves(transcription):
    """An active bound stays active along the tangent, which matches re-solves."""
    d, T, v_max = 1.5, 1.0, 2.0        # below the free peak 1.5 d / T = 2.25

    def make(t):
        return rest_to_rest([d, T], transcription, v_max=float(t))

    nlp = make(v_max)
    r = solved(nlp, T)
    assert r.objective > 12 * d**2          # the bound costs something
    s = parametric_sensitivity(nlp, r.w, r.solution.multipliers, make, v_max, ("v_max",))
    held = [n for n in s.active_names() if "x[" in n]
    assert held and all(n.startswith("upper:") or n.startswith("bound:") for n in held)
    assert s.weakly_active_names() == []
    h = 1e-4
    dF, dw = resolve_differences(lambda t: make(t[0]), [v_max], 0, h)
    # envelope theorem: dF/dv_max is the bound multipliers' sum (negative: a looser
    # bound costs less)
    assert s.dobjective[0] < 0.0
    assert s.dobjective[0] == pytest.approx(dF, rel=1e-5)
    rate = envelope_derivatives(nlp, r.w, r.solution.multipliers, make, v_max)
    assert rate.shape == (1,) and rate[0] == pytest.approx(s.dobjective[0], rel=1e-10)
    np.testing.assert_allclose(s.dw[:, 0], dw, atol=1e-4 * np.abs(dw).max())
    # a small step keeps the active set; a step past the free peak releases the bound
    assert s.changes(0.01) == {"violated": [], "released": []}
    assert s.changes(1.0)["released"]
    # the predicted point is second-order close to the re-solve, the old optimum first-order
    dv = 0.02
    g = predict(r.solution, s, dv)
    target = solved(make(v_max + dv), T).w
    err_pred = np.abs(nlp.pack(g) - target).max()
    err_old = np.abs(r.w - target).max()
    assert err_pred < 0.05 * err_old
    assert np.all(g.multipliers.lower >= 0.0) and np.all(g.multipliers.upper >= 0.0)


def test_a_bound_at_the_free_peak_is_reported_weakly_active():
    """A bound touched by the free optimum is reported weakly active."""
    d, T = 1.5, 1.0
    v_peak = 1.5 * d / T          # reached at t = T / 2, a node of the grid

    def make(t):
        return rest_to_rest([d, T], v_max=float(t))

    nlp = make(v_peak)
    r = solved(nlp, T)
    assert r.objective == pytest.approx(12 * d**2, rel=1e-7)
    s = parametric_sensitivity(nlp, r.w, r.solution.multipliers, make, v_peak, ("v_max",))
    name = f"upper:move.x[{N // 2}][1]"
    assert s.weakly_active_names() == [name]
    # held (its multiplier is above its slack): tightening the bound keeps it active,
    # loosening it releases it (its predicted multiplier would turn negative)
    assert s.changes(-0.01) == {"violated": [], "released": []}
    assert s.changes(0.01) == {"violated": [], "released": [name]}


def test_a_builder_that_changes_the_layout_is_refused():
    """A builder whose NLP has another layout than the solved one is refused."""
    nlp = rest_to_rest([1.5, 1.0])
    r = solved(nlp, 1.0)
    with pytest.raises(ValueError, match="layout"):
        parametric_sensitivity(nlp, r.w, r.solution.multipliers,
                               lambda t: cart([1.3, 0.7]) if t > 1.0 else nlp, 1.0)


def _shooting_like_rows(rng, intervals=40, nx=4, nu=2):
    """Rows of a held-constraint matrix of multiple shooting: matching conditions
    x_{k+1} - A x_k - B u_k (identity in x_{k+1}: independent by construction), bound rows
    on single variables (some held twice, as a control node shared by two phases'
    bounds), an exact combination of two matching rows, and one off a combination by
    1e-13 (dependent at the tolerance)."""
    import scipy.sparse as sp

    nw = nx + nu
    n = (intervals + 1) * nw
    rows = []
    for k in range(intervals):
        for i in range(nx):
            r = np.zeros(n)
            r[k * nw:(k + 1) * nw] = rng.normal(size=nw)
            r[(k + 1) * nw + i] = 1.0
            rows.append(r)
    for j in rng.choice(n, size=25, replace=False):
        r = np.zeros(n)
        r[j] = 1.0
        rows += [r, -2.0 * r] if j % 3 == 0 else [r]
    rows.append(rows[5] - 3.0 * rows[6])
    near = rows[10] + rows[11]
    near[-1] += 1e-13
    rows.append(near)
    order = rng.permutation(len(rows))
    return sp.csr_matrix(np.array(rows)[order])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_independent_rows_are_a_basis_of_the_held_rows(seed):
    """The held rows kept for the reduced KKT system: linearly independent and as many as
    the rank of all of them (a dense SVD at the same tolerance), the one off a
    combination by 1e-13 dropped too."""
    from shooting.parametric import _independent_rows

    C = _shooting_like_rows(np.random.default_rng(seed))
    dense = C.toarray()
    unit = dense / np.linalg.norm(dense, axis=1, keepdims=True)
    rank = np.linalg.matrix_rank(unit, tol=1e-9)
    keep = _independent_rows(C, 1e-9)
    assert keep.size == rank < C.shape[0]
    assert np.linalg.matrix_rank(unit[keep], tol=1e-9) == keep.size
    assert np.all(np.diff(keep) > 0)


def test_light_rows_basis_and_the_solve_that_shows_a_dependency_it_missed():
    """The light rows' basis (``exhaustive=False``) drops the repeated bounds but keeps
    every heavier row, an exact combination of two matching rows included; the reduced
    KKT solve with it then shows the dependency (K singular, or rates blown up along
    the null space), which sends parametric_sensitivity to the whole QR, whose basis
    solves cleanly."""
    import scipy.sparse as sp

    from shooting.parametric import BLOWN_UP, _independent_rows, _reduced_kkt

    rng = np.random.default_rng(3)
    C = _shooting_like_rows(rng)
    light = _independent_rows(C, 1e-9, exhaustive=False)
    whole = _independent_rows(C, 1e-9)
    assert set(whole) < set(light) and light.size - whole.size == 2   # the two combinations
    n = C.shape[1]
    W = sp.identity(n, format="csc")
    top, bottom = rng.normal(size=(n, 1)), rng.normal(size=(C.shape[0], 1))
    bottom = C @ np.linalg.lstsq(C.toarray(), bottom, rcond=None)[0]    # consistent rows

    def clean(keep):
        _, _, rhs, _, singular, X = _reduced_kkt(W, C[keep], np.zeros(n), top, bottom[keep], n)
        return not singular and np.abs(X).max() <= BLOWN_UP * max(1.0, np.abs(rhs).max())

    assert not clean(light) and clean(whole)

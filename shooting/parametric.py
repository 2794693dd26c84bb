"""Parametric sensitivity of an NLP optimum: how the optimal point, its multipliers and the
optimal objective move with a problem parameter theta that is not a decision variable.

After sIPOPT (Pirnay, Lopez-Negrete and Biegler, *Optimal sensitivity based on IPOPT*,
Math. Prog. Comp. 4, 2012): at a KKT point s* = (w*, lambda*, z*) of the NLP of theta
that satisfies the strong second-order conditions, LICQ and strict complementarity, the
implicit function theorem on the KKT conditions gives ds*/dtheta from one linear solve
with the KKT matrix at s*. sIPOPT solves the *barrier* KKT system Ipopt has factored
(bounds entering through Sigma = Z / X); here the active set is explicit, which is that
system's limit mu -> 0:

* held (a row of the system): equality rows, fixed variables, and the *strongly active*
  inequalities and bounds, whose multiplier (in Ipopt's scaled units) exceeds
  ``multiplier_tol`` and their slack (the side of slack * multiplier = mu they are on);
* dropped: the others;
* *weakly active* (slack and multiplier both O(sqrt(mu)), where strict complementarity
  fails and the optimum is not differentiable in theta): reported by name, held or not,
  with :meth:`ParametricSensitivity.changes` saying which rows a step dtheta would
  violate (dropped ones) and which it would release (held ones whose multiplier would
  change sign) -- the events sIPOPT's fix-relax strategy handles.

The reduced system, with W the exact Hessian of the Lagrangian, A the held rows of the
constraint Jacobian and E the held bounds' selection rows::

    [ W  A^T  E^T ] [ dw   ]     [ d/dtheta grad_w L        ]
    [ A   0    0  ] [ dlam ] = - [ d/dtheta (c - b)  (held) ]
    [ E   0    0  ] [ dnu  ]     [ -d/dtheta bound  (held)  ]

(nu = -z_L at a lower bound, z_U at an upper one), sparse, one LU for every parameter.
Held rows that are linear combinations of others (LICQ fails: two phases' motor-force
rows on the control node they share) are left out by a pivoted QR and reported; they
hold through the rows they depend on.

Multiplier convention (Ipopt's, as cyipopt returns it in ``mult_g``, ``mult_x_L``,
``mult_x_U``, checked by the stationarity residual at every solution): the Lagrangian is
``L = f + lambda^T g - z_L^T (w - w_L) + z_U^T (w - w_U)`` with z_L, z_U >= 0, so
``grad f + J^T lambda - z_L + z_U = 0``, and a row at its lower bound cl has lambda <= 0,
at its upper bound cu lambda >= 0.

The theta-derivatives are central differences in theta at the fixed point w of the NLP's
own (exact) functions, rebuilt by ``make_nlp(theta)`` with the same layout: objective,
constraints, gradient, Jacobian and bounds. The envelope theorem then gives the
optimal objective's derivative without the tangent, ``dF*/dtheta = dL/dtheta`` at fixed
(w*, lambda*, z*); its value along the tangent (the objective differenced at w* +- h dw)
is reported beside it as a check of the two against each other.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.linalg import qr
from scipy.sparse.linalg import LinearOperator, onenormest, splu
from scipy.sparse.linalg import norm as sparse_norm

from shooting.guess import Guess, Multipliers
from shooting.nlp import Hessian, Nlp
from shooting.transcription import EvaluationError

NlpBuilder = Callable[[Any], Nlp]
"""``make_nlp(theta)``: the NLP (either transcription) of parameter theta, with the layout
of the one that was solved."""


@dataclass(frozen=True)
class ActiveSet:
    """Which constraints and bounds the sensitivity system holds (module docstring).

    ``rows``: held constraint rows (equalities and strongly active inequalities), ``side``:
    per held row -1 at cl, +1 at cu, 0 an equality; ``lower``/``upper``: variables held at
    their lower (fixed variables included) or upper bound; ``weak_*``: the weakly active
    rows and bounds (dropped, reported)."""

    rows: np.ndarray
    side: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    weak_rows: np.ndarray
    weak_lower: np.ndarray
    weak_upper: np.ndarray


def stationarity(grad: np.ndarray, jac: sp.spmatrix, mult: Multipliers) -> np.ndarray:
    """``grad f + J^T lambda - z_L + z_U``: zero at a KKT point in Ipopt's convention."""
    return grad + jac.T @ mult.constraints - mult.lower + mult.upper


def activity_tolerance(mu: float | None) -> float:
    """The default ``weak_tol`` of :func:`active_set`: ``max(1e-6, 30 sqrt(mu))``
    for Ipopt's final barrier parameter mu (scaled units). At an interior-point solution
    slack times multiplier is about mu: a strictly complementary pair has one of them O(1)
    and the other O(mu), a weakly active one both O(sqrt(mu)) (seen: slack 4e-7,
    multiplier 1.8e-5 at mu = 9e-13). A heuristic for the report only: whether a row is
    held follows the side of mu it is on, and :meth:`ParametricSensitivity.changes` says
    which rows a step would violate or release."""
    return max(1e-6, 30.0 * float(np.sqrt(mu))) if mu is not None and mu > 0.0 else 1e-6


def active_set(nlp: Nlp, w: np.ndarray, g: np.ndarray, mult: Multipliers,
               multiplier_tol: float = 1e-6, weak_tol: float = 1e-6) -> ActiveSet:
    """Classify rows and bounds at (w, mult) in the units Ipopt works in (the NLP's user
    scaling): held (strongly active) where the multiplier exceeds ``multiplier_tol`` and
    the slack (the side of the barrier's complementarity slack * multiplier = mu it is
    on); weakly active where both are below ``weak_tol`` (reported, held or not)."""
    so = float(nlp.obj_scaling)
    gs = np.asarray(nlp.g_scaling, float)
    xs = np.asarray(nlp.x_scaling, float)
    lam = mult.constraints
    eq = nlp.cl == nlp.cu
    lam_s = np.abs(lam) * so / gs
    side = np.where(lam < 0.0, -1, 1)
    slack = np.where(side < 0, g - nlp.cl, nlp.cu - g) * gs
    near = np.minimum(np.abs(g - nlp.cl), np.abs(nlp.cu - g)) * gs
    strong = ~eq & (lam_s >= multiplier_tol) & (lam_s >= slack)
    weak = ~eq & (np.maximum(lam_s, near) <= weak_tol)
    rows = np.flatnonzero(eq | strong)
    fixed = nlp.lower == nlp.upper

    def bounds(z: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z_s = z * so / xs
        d_s = np.where(np.isfinite(dist), dist * xs, np.inf)
        hold = ~fixed & (z_s >= multiplier_tol) & (z_s >= d_s)
        return hold, ~fixed & (np.maximum(z_s, d_s) <= weak_tol)

    hold_lo, weak_lo = bounds(mult.lower, w - nlp.lower)
    hold_hi, weak_hi = bounds(mult.upper, nlp.upper - w)
    hold_hi &= ~hold_lo
    return ActiveSet(rows, np.where(eq[rows], 0, side[rows]),
                     np.flatnonzero(hold_lo | fixed), np.flatnonzero(hold_hi),
                     np.flatnonzero(weak), np.flatnonzero(weak_lo), np.flatnonzero(weak_hi))


@dataclass
class ParametricSensitivity:
    """The first-order sensitivity of an optimum w.r.t. parameters ``names`` at ``theta``.

    Per parameter (last axis, p of them): ``dobjective`` (p,) dF*/dtheta by the envelope
    theorem, ``dobjective_tangent`` (p,) the same along the tangent (a check), ``dw``
    (n, p), ``dmultipliers`` (arrays (m, p), (n, p), (n, p)), ``dg`` (m, p) the
    constraints' rate along the tangent, ``dcl``/``dcu``/``dlower``/``dupper`` the bounds'
    rates. Diagnostics: ``kkt_residual`` (relative, of the linear solve),
    ``stationarity`` (max |grad L| at the solution, Ipopt's multiplier signs) and
    ``stationarity_flipped`` (with lambda's sign flipped: the convention check),
    ``singular`` (the reduced KKT matrix was exactly; solved more regularized),
    ``condition`` (1-norm estimate, of the regularized matrix), ``inertia`` (positive,
    negative, zero eigenvalues of the reduced KKT matrix, when small enough to compute:
    (n, held, 0) is the second-order sufficient condition with independent held rows:
    :attr:`second_order`), ``seconds``,
    ``dependent`` (held rows left out of the system as linear combinations of others)."""

    names: tuple[str, ...]
    theta: np.ndarray
    objective: float
    dobjective: np.ndarray
    dobjective_tangent: np.ndarray
    w: np.ndarray
    dw: np.ndarray
    multipliers: Multipliers
    dmultipliers: Multipliers
    g: np.ndarray
    dg: np.ndarray
    dcl: np.ndarray
    dcu: np.ndarray
    dlower: np.ndarray
    dupper: np.ndarray
    active: ActiveSet
    kkt_residual: float
    stationarity: float
    stationarity_flipped: float
    singular: bool
    condition: float
    inertia: tuple[int, int, int] | None
    seconds: float
    dependent: list[str] = field(default_factory=list)
    nlp: Nlp | None = field(repr=False, default=None)

    @property
    def second_order(self) -> bool | None:
        """The reduced KKT matrix has the inertia (n, held rows, 0) (None: not computed):
        the held rows independent and the Hessian positive definite on their null space,
        the second-order sufficient condition of the optimum, with the active set held."""
        if self.inertia is None:
            return None
        a = self.active
        held = a.rows.size + a.lower.size + a.upper.size - len(self.dependent)
        return self.inertia == (self.w.size, held, 0)

    def index(self, name: str) -> int:
        return self.names.index(name)

    def _dtheta(self, dtheta: float | Sequence[float] | np.ndarray) -> np.ndarray:
        d = np.atleast_1d(np.asarray(dtheta, float))
        if d.shape != (len(self.names),):
            raise ValueError(f"dtheta: {len(self.names)} values ({self.names}), got {d.shape}")
        return d

    def _row_names(self, rows: np.ndarray) -> list[str]:
        return [self.nlp.row_names[int(i)] for i in rows]

    def _var_names(self, cols: np.ndarray, which: str) -> list[str]:
        return [f"{which}:{self.nlp.variable_name(int(j))}" for j in cols]

    def active_names(self) -> list[str]:
        """The held inequality rows and bounds (not the equalities and fixed variables)."""
        a = self.active
        fixed = self.nlp.lower == self.nlp.upper
        return (self._row_names(a.rows[a.side != 0]) + self._var_names(
            a.lower[~fixed[a.lower]], "lower") + self._var_names(a.upper, "upper"))

    def weakly_active_names(self) -> list[str]:
        a = self.active
        return (self._row_names(a.weak_rows) + self._var_names(a.weak_lower, "lower")
                + self._var_names(a.weak_upper, "upper"))

    def changes(self, dtheta: float | Sequence[float] | np.ndarray,
                tol: float = 1e-9) -> dict[str, list[str]]:
        """What the first-order step ``dtheta`` does to the active set: ``violated``, the
        dropped rows and bounds (weakly active included) it would take past their bounds
        (by more than ``tol`` in scaled units); ``released``, the held ones whose
        multiplier would change sign (their constraint would want to come loose)."""
        d = self._dtheta(dtheta)
        nlp, a = self.nlp, self.active
        gs, xs = np.asarray(nlp.g_scaling, float), np.asarray(nlp.x_scaling, float)
        g1 = self.g + self.dg @ d
        cl1, cu1 = nlp.cl + self.dcl @ d, nlp.cu + self.dcu @ d
        w1 = self.w + self.dw @ d
        lo1, hi1 = nlp.lower + self.dlower @ d, nlp.upper + self.dupper @ d
        dropped = np.ones(nlp.m, dtype=bool)
        dropped[a.rows] = False
        bad_rows = np.flatnonzero(dropped & (((cl1 - g1) * gs > tol) | ((g1 - cu1) * gs > tol)))
        free = np.ones(nlp.n, dtype=bool)
        free[a.lower] = free[a.upper] = False
        bad_lo = np.flatnonzero(free & ((lo1 - w1) * xs > tol))
        bad_hi = np.flatnonzero(free & ((w1 - hi1) * xs > tol))
        lam1 = self.multipliers.constraints + self.dmultipliers.constraints @ d
        rel_rows = a.rows[(a.side * lam1[a.rows]) < 0.0]
        fixed = nlp.lower == nlp.upper
        zl1 = self.multipliers.lower + self.dmultipliers.lower @ d
        zu1 = self.multipliers.upper + self.dmultipliers.upper @ d
        rel_lo = a.lower[~fixed[a.lower] & (zl1[a.lower] < 0.0)]
        rel_hi = a.upper[zu1[a.upper] < 0.0]
        return {"violated": self._row_names(bad_rows) + self._var_names(bad_lo, "lower")
                + self._var_names(bad_hi, "upper"),
                "released": self._row_names(rel_rows) + self._var_names(rel_lo, "lower")
                + self._var_names(rel_hi, "upper")}

    def summary(self) -> dict[str, Any]:
        """The JSON-ready numbers (no arrays of the NLP's size)."""
        return {"parameters": list(self.names), "theta": self.theta.tolist(),
                "objective": self.objective,
                "dobjective": dict(zip(self.names, self.dobjective.tolist(), strict=True)),
                "dobjective_tangent": dict(zip(self.names, self.dobjective_tangent.tolist(),
                                               strict=True)),
                "kkt_residual": self.kkt_residual, "stationarity": self.stationarity,
                "stationarity_flipped": self.stationarity_flipped, "singular": self.singular,
                "condition": self.condition,
                "inertia": None if self.inertia is None else list(self.inertia),
                "second_order": self.second_order,
                "held_rows": int(self.active.rows.size), "dependent": self.dependent,
                "held_bounds": int(self.active.lower.size + self.active.upper.size),
                "active": self.active_names(), "weakly_active": self.weakly_active_names(),
                "seconds": self.seconds}


def _bound_rate(plus: np.ndarray, minus: np.ndarray, h: float) -> np.ndarray:
    ok = np.isfinite(plus) & np.isfinite(minus)
    return np.where(ok, (np.where(ok, plus, 0.0) - np.where(ok, minus, 0.0)) / (2.0 * h), 0.0)


def _check_layout(nlp: Nlp, other: Nlp) -> None:
    if (other.n, other.m) != (nlp.n, nlp.m) or other.layout_key != nlp.layout_key:
        raise ValueError("make_nlp(theta) changed the NLP's layout (variables or rows): a "
                         "parameter of the sensitivity must not")


def _lagrange_hessian(nlp: Nlp, w: np.ndarray, lam: np.ndarray,
                      hessian: Hessian | None) -> sp.csc_matrix:
    if hessian is None:
        hessian = nlp.exact_hessian()
    r, c = hessian.structure()
    L = sp.csc_matrix((hessian.values(w, lam, 1.0), (r, c)), shape=(nlp.n, nlp.n))
    return (L + L.T - sp.diags(L.diagonal())).tocsc()


# rows with at most this many entries: bounds, and links of two variables (a control
# node shared by two phases, a lifted parameter's copies); the rows a held bound repeats
LIGHT_ROW = 2


def _independent_rows(C: sp.csr_matrix, tol: float = 1e-9, exhaustive: bool = True
                      ) -> np.ndarray:
    """Indices of a maximal set of linearly independent rows of C (rows normalized, pivoted
    QR of C^T, rank at ``tol`` relative to the largest pivot), ascending.

    ``exhaustive=False``: the QR of the light rows only (at most :data:`LIGHT_ROW`
    entries, on the columns they touch), every other row kept. A held bound repeats a
    bound or a link, and that is where dependent rows come from; the whole QR costs
    O(n m^2), 15 s for the 3468 held rows of a stride on 264 intervals (both ways the
    same two links dropped) and minutes on the finest grids. A dependency it misses
    shows in the KKT solve (:func:`parametric_sensitivity` then asks for the whole)."""
    if C.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    C = C.tocsr(copy=True)
    C.eliminate_zeros()
    rows = np.arange(C.shape[0]) if exhaustive else \
        np.flatnonzero(np.diff(C.indptr) <= LIGHT_ROW)
    sub = C[rows]
    norms = np.sqrt(np.asarray(sub.multiply(sub).sum(axis=1)).ravel())
    sub = (sp.diags(1.0 / np.maximum(norms, 1e-300)) @ sub).tocsr()
    M = sub[:, np.unique(sub.indices)].T.toarray()
    if M.size == 0:                       # no entries: the light rows are empty ones
        return np.setdiff1d(np.arange(C.shape[0]), rows)
    _, R, piv = qr(M, mode="economic", pivoting=True)
    d = np.abs(np.diag(R))
    rank = int((d > tol * max(d[0], 1e-300)).sum()) if d.size else 0
    dropped = np.setdiff1d(rows, rows[piv[:rank]])
    return np.setdiff1d(np.arange(C.shape[0]), dropped)


# a solve of the reduced KKT system with a component above this (relative to its right
# side) ran along a null direction: held rows left dependent
BLOWN_UP = 1e8


def _reduced_kkt(W: sp.csc_matrix, Ck: sp.csr_matrix, shift: np.ndarray,
                 top: np.ndarray, bottom: np.ndarray, n: int
                 ) -> tuple[sp.csc_matrix, sp.csc_matrix, np.ndarray, Any, bool, np.ndarray]:
    """The reduced KKT system [[W, Ck^T], [Ck, 0]] X = [top; bottom] solved with ``shift``
    on W's diagonal (the regularization) and refined against the unshifted matrix K0;
    returns K0, K, the right side, K's factors, whether K was singular, and X."""
    K0 = sp.bmat([[W, Ck.T], [Ck, None]], format="csc")
    K = sp.bmat([[W + sp.diags(shift), Ck.T], [Ck, None]], format="csc")
    rhs = np.vstack([top, bottom])
    lu, singular = _factor(K, n)
    X = lu.solve(rhs)
    # refined against the unregularized system: the regularization's bias shrinks by
    # delta / eigenvalue per step in the determined directions, a flat one stays bounded
    for _ in range(3 if singular else 2):
        X = X + lu.solve(rhs - K0 @ X)
    return K0, K, rhs, lu, singular, X


def _factor(K: sp.csc_matrix, n: int) -> tuple[Any, bool]:
    """LU of K, or, if K is exactly singular, of K regularized (+delta on the primal
    block, -delta on the dual one; refined against K afterwards)."""
    try:
        return splu(K), False
    except RuntimeError:
        delta = 1e-9 * max(1.0, float(abs(K).max()))
        d = np.r_[np.full(n, delta), np.full(K.shape[0] - n, -delta)]
        return splu((K + sp.diags(d)).tocsc()), True


def parametric_sensitivity(nlp: Nlp, w: np.ndarray, multipliers: Multipliers,
                           make_nlp: NlpBuilder, theta: float | Sequence[float] | np.ndarray,
                           names: Sequence[str] | None = None, relative_step: float = 1e-5,
                           multiplier_tol: float = 1e-6, weak_tol: float | None = None,
                           hessian: Hessian | None = None, inertia_limit: int = 2000,
                           regularization: float = 1e-8, dependency_tol: float = 1e-9
                           ) -> ParametricSensitivity:
    """The sensitivity (module docstring) of the optimum ``w`` with Ipopt's ``multipliers``
    of ``nlp`` (= ``make_nlp(theta)``) w.r.t. ``theta``: one number (``make_nlp`` then
    takes a float) or a vector (it takes the vector). Steps in theta: ``relative_step``
    times max(1, |theta_k|). ``multiplier_tol``/``weak_tol``: :func:`active_set`'s (None:
    :func:`activity_tolerance` of the multipliers' mu). ``hessian``: an exact-Hessian
    object of ``nlp`` to reuse (its ``structure()``/``values(w, lambda, sigma)``); by
    default the NLP's own (:meth:`~shooting.nlp.Nlp.exact_hessian`).
    ``inertia_limit``: the largest reduced KKT matrix whose inertia is computed (dense
    eigenvalues). ``regularization``: delta I added to the Hessian in the NLP's scaled
    variables, relative to its largest entry, so that a flat direction of the optimum (a
    free parameter without effect, say) takes a small change instead of an arbitrary one
    (two steps of iterative refinement against the unregularized matrix follow); the
    inertia is that of the unregularized matrix. ``dependency_tol``: held rows
    whose normalized pivot falls below it are dependent (:func:`_independent_rows`)."""
    t_start = time.perf_counter()
    scalar = np.ndim(theta) == 0
    th = np.atleast_1d(np.asarray(theta, float)).copy()
    p = th.size
    names = tuple(names) if names is not None else tuple(f"theta[{k}]" for k in range(p))
    if len(names) != p:
        raise ValueError(f"{len(names)} names for {p} parameters")
    w = np.asarray(w, float)
    n, m = nlp.n, nlp.m
    rows_j, cols_j = nlp.jacobian_structure()

    def jac_matrix(values: np.ndarray) -> sp.csr_matrix:
        return sp.csr_matrix((values, (rows_j, cols_j)), shape=(m, n))

    ev = nlp.evaluate(w, True)
    A = jac_matrix(ev.jac)
    mult = _closed(nlp, ev.grad, A, multipliers)
    lam = mult.constraints
    res = stationarity(ev.grad, A, mult)
    flipped = ev.grad - A.T @ lam - mult.lower + mult.upper
    act = active_set(nlp, w, ev.g, mult, multiplier_tol,
                     activity_tolerance(mult.mu) if weak_tol is None else weak_tol)

    # theta-derivatives at fixed w (central differences of the rebuilt NLP's functions)
    d_f, d_g, d_gradL = np.zeros(p), np.zeros((m, p)), np.zeros((n, p))
    d_cl, d_cu, d_lo, d_hi = (np.zeros((m, p)), np.zeros((m, p)), np.zeros((n, p)),
                              np.zeros((n, p)))
    steps = relative_step * np.maximum(1.0, np.abs(th))
    pairs = []
    for k in range(p):
        (np_, ep), (nm_, em) = _pair(nlp, make_nlp, th, k, steps[k], scalar, w, True)
        h = steps[k]
        d_f[k] = (ep.f - em.f) / (2.0 * h)
        d_g[:, k] = (ep.g - em.g) / (2.0 * h)
        d_gradL[:, k] = (ep.grad - em.grad) / (2.0 * h) + \
            jac_matrix((ep.jac - em.jac) / (2.0 * h)).T @ lam
        d_cl[:, k] = _bound_rate(np_.cl, nm_.cl, h)
        d_cu[:, k] = _bound_rate(np_.cu, nm_.cu, h)
        d_lo[:, k] = _bound_rate(np_.lower, nm_.lower, h)
        d_hi[:, k] = _bound_rate(np_.upper, nm_.upper, h)
        pairs.append((np_, nm_))

    # envelope theorem: dF*/dtheta = dL/dtheta at fixed (w*, lambda*, z*)
    dobj = _envelope(mult, d_f, d_g, d_cl, d_cu, d_lo, d_hi)

    # the reduced KKT system
    W = _lagrange_hessian(nlp, w, lam, hessian)
    held = np.r_[act.lower, act.upper]
    k_rows, k_held = act.rows.size, held.size
    E = sp.csr_matrix((np.ones(k_held), (np.arange(k_held), held)), shape=(k_held, n))
    C = sp.vstack([A[act.rows], E]).tocsr()
    side_lo = (act.side <= 0)[:, None]
    c_rhs = -np.vstack([d_g[act.rows] - np.where(side_lo, d_cl[act.rows], d_cu[act.rows]),
                        -np.vstack([d_lo[act.lower], d_hi[act.upper]])])
    xs = np.asarray(nlp.x_scaling, float)
    Wc = W.tocoo()
    delta = regularization * float(np.abs(Wc.data / (xs[Wc.row] * xs[Wc.col])).max(
        initial=0.0))
    # held rows that repeat others (a bound on a control node shared by two phases'
    # node constraints, say) would make K singular: hold a basis of them; the others
    # hold through it, their multipliers keep their values. The light rows' basis
    # first; a solve that shows a dependency it missed (K singular, or multiplier rates
    # blown up along the null space of the held rows) is made again with the whole
    keep = None
    for exhaustive in (False, True):
        basis = _independent_rows(C, dependency_tol, exhaustive)
        if keep is not None and np.array_equal(basis, keep):
            break               # the whole QR holds the same rows: the solve stands
        keep = basis
        K0, K, rhs, lu, singular, X = _reduced_kkt(W, C[keep], delta * xs**2, -d_gradL,
                                                   c_rhs[keep], n)
        scale = max(1.0, float(np.abs(rhs).max(initial=0.0)))
        if not singular and np.abs(X).max(initial=0.0) <= BLOWN_UP * scale:
            break
    dependent = np.setdiff1d(np.arange(C.shape[0]), keep)
    # against the unregularized system: what the regularization left unsolved included
    kkt_residual = float(np.abs(K0 @ X - rhs).max(initial=0.0)) / scale
    op = LinearOperator(K.shape, matvec=lu.solve, rmatvec=lambda v: lu.solve(v, trans="T"),
                        dtype=float)
    try:
        condition = float(onenormest(op) * sparse_norm(K, 1))
    except (ValueError, RuntimeError):
        condition = float("nan")
    inertia = None
    if K.shape[0] <= inertia_limit:
        ev_k = np.linalg.eigvalsh(K0.toarray())
        tiny = 1e-10 * max(1.0, float(np.abs(ev_k).max()))
        inertia = (int((ev_k > tiny).sum()), int((ev_k < -tiny).sum()),
                   int((np.abs(ev_k) <= tiny).sum()))

    dw = X[:n]
    dual = np.zeros((k_rows + k_held, p))
    dual[keep] = X[n:]
    dlam = np.zeros((m, p))
    dlam[act.rows] = dual[:k_rows]
    dnu = dual[k_rows:]
    dzl, dzu = np.zeros((n, p)), np.zeros((n, p))
    dzl[act.lower] = -dnu[:act.lower.size]
    dzu[act.upper] = dnu[act.lower.size:]
    dg = A @ dw + d_g

    # the objective along the tangent: the envelope theorem's check
    d_tan = np.full(p, np.nan)
    for k, (np_, nm_) in enumerate(pairs):
        h = steps[k]
        try:
            d_tan[k] = (np_.evaluate(w + h * dw[:, k], False).f -
                        nm_.evaluate(w - h * dw[:, k], False).f) / (2.0 * h)
        except EvaluationError:
            pass
    return ParametricSensitivity(
        names, th, float(ev.f), dobj, d_tan, w.copy(), dw, mult,
        Multipliers(dlam, dzl, dzu), ev.g.copy(), dg, d_cl, d_cu, d_lo, d_hi, act,
        kkt_residual, float(np.abs(res).max(initial=0.0)),
        float(np.abs(flipped).max(initial=0.0)), singular, condition, inertia,
        time.perf_counter() - t_start, _held_names(nlp, act, dependent), nlp)


def _held_names(nlp: Nlp, act: ActiveSet, index: np.ndarray) -> list[str]:
    """Names of held rows (in the order: constraint rows, lower bounds, upper bounds)."""
    k, kl = act.rows.size, act.lower.size
    out = []
    for i in index.tolist():
        if i < k:
            out.append(nlp.row_names[int(act.rows[i])])
        elif i < k + kl:
            out.append(f"lower:{nlp.variable_name(int(act.lower[i - k]))}")
        else:
            out.append(f"upper:{nlp.variable_name(int(act.upper[i - k - kl]))}")
    return out


def predict(solution: Guess, sensitivity: ParametricSensitivity,
            dtheta: float | Sequence[float] | np.ndarray) -> Guess:
    """The first-order prediction of the optimum at theta + dtheta (the predictor of a
    predictor-corrector continuation): ``solution``'s point and multipliers moved along
    the tangent, bound multipliers clipped at 0; the barrier parameter and layout stay
    ``solution``'s. Without multipliers in ``solution``, the primal point only."""
    d = sensitivity._dtheta(dtheta)
    nlp = sensitivity.nlp
    w1 = nlp.pack(solution) + sensitivity.dw @ d
    guess = nlp.unpack(w1)
    mult = solution.multipliers
    if mult is not None:
        dm = sensitivity.dmultipliers
        guess.multipliers = Multipliers(
            mult.constraints + dm.constraints @ d,
            np.maximum(mult.lower + dm.lower @ d, 0.0),
            np.maximum(mult.upper + dm.upper @ d, 0.0), mult.mu)
        guess.layout = solution.layout or nlp.layout_key
    return guess


def _pair(nlp: Nlp, make_nlp: NlpBuilder, th: np.ndarray, k: int, h: float, scalar: bool,
          w: np.ndarray, derivatives: bool) -> list[tuple[Nlp, Any]]:
    """The NLP rebuilt at theta_k +- h (layout checked) and evaluated at ``w``: the two
    sides of a central difference in theta."""
    out = []
    for s in (1.0, -1.0):
        tk = th.copy()
        tk[k] += s * h
        other = make_nlp(float(tk[0]) if scalar else tk)
        _check_layout(nlp, other)
        out.append((other, other.evaluate(w, derivatives)))
    return out


def _closed(nlp: Nlp, grad: np.ndarray, A: sp.spmatrix, multipliers: Multipliers
            ) -> Multipliers:
    """A copy of ``multipliers`` where a fixed variable's bound multiplier is whatever
    closes its stationarity row (Ipopt treats fixed variables as parameters and may not
    report one)."""
    mult = Multipliers(multipliers.constraints.copy(), multipliers.lower.copy(),
                       multipliers.upper.copy(), multipliers.mu)
    fixed = np.flatnonzero(nlp.lower == nlp.upper)
    r_fixed = (grad + A.T @ mult.constraints)[fixed]
    mult.lower[fixed] = np.maximum(r_fixed, 0.0)
    mult.upper[fixed] = np.maximum(-r_fixed, 0.0)
    return mult


def _envelope(mult: Multipliers, d_f: np.ndarray, d_g: np.ndarray, d_cl: np.ndarray,
              d_cu: np.ndarray, d_lo: np.ndarray, d_hi: np.ndarray) -> np.ndarray:
    """dL/dtheta at fixed (w*, multipliers): the envelope theorem's dF*/dtheta, from the
    theta-rates of the objective, the constraints and their bounds (a row's active side
    by its multiplier's sign)."""
    lam = mult.constraints
    d_b = np.where((lam < 0.0)[:, None], d_cl, d_cu)
    return d_f + lam @ (d_g - d_b) + mult.lower @ d_lo - mult.upper @ d_hi


def envelope_derivatives(nlp: Nlp, w: np.ndarray, multipliers: Multipliers,
                         make_nlp: NlpBuilder, theta: float | Sequence[float] | np.ndarray,
                         relative_step: float = 1e-5) -> np.ndarray:
    """dF*/dtheta of the optimum ``w`` by the envelope theorem alone: two evaluations of
    the rebuilt NLP's values per parameter (no derivatives, no linear solve), for the
    parameters whose tangent is not wanted. Same arguments as
    :func:`parametric_sensitivity`; returns one rate per parameter."""
    scalar = np.ndim(theta) == 0
    th = np.atleast_1d(np.asarray(theta, float)).copy()
    w = np.asarray(w, float)
    rows_j, cols_j = nlp.jacobian_structure()
    ev = nlp.evaluate(w, True)
    A = sp.csr_matrix((ev.jac, (rows_j, cols_j)), shape=(nlp.m, nlp.n))
    mult = _closed(nlp, ev.grad, A, multipliers)
    steps = relative_step * np.maximum(1.0, np.abs(th))
    out = np.zeros(th.size)
    for k in range(th.size):
        (np_, ep), (nm_, em) = _pair(nlp, make_nlp, th, k, steps[k], scalar, w, False)
        h = steps[k]
        out[k] = _envelope(mult, np.array([(ep.f - em.f) / (2.0 * h)]),
                           ((ep.g - em.g) / (2.0 * h))[:, None],
                           _bound_rate(np_.cl, nm_.cl, h)[:, None],
                           _bound_rate(np_.cu, nm_.cu, h)[:, None],
                           _bound_rate(np_.lower, nm_.lower, h)[:, None],
                           _bound_rate(np_.upper, nm_.upper, h)[:, None])[0]
    return out


__all__ = ["ActiveSet", "NlpBuilder", "ParametricSensitivity", "active_set",
           "activity_tolerance", "envelope_derivatives", "parametric_sensitivity", "predict",
           "stationarity"]

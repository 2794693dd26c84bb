"""MUSCOD-style condensing: the node states inside each phase eliminated from the NLP.

:class:`CondensedShooting` implements :class:`~shooting.nlp.Nlp` over the lifted
:class:`~shooting.transcription.MultipleShooting` of the same Ocp (``self.lifted``, which
it calls by name). Ipopt sees each phase's *start* state, the control node values, the
parameters and the durations (``w_c``); the other node states are the forward simulation
of the phase from its start (``x_{k+1} = F_k(x_k, u_k, u_{k+1}, p, h, t0)``), and their
bounds become constraints. That simulation *is* the lifted evaluation
(:meth:`MultipleShooting.evaluate_simulated`: each interval starts where the one before
it ended, so every interval is integrated once, with its sensitivities, and the matching
conditions hold exactly). Everything else is the lifted NLP's, through the implicit
function theorem on its matching conditions ``G(w_s, w_c) = 0``:

* ``dw_s/dw_c = Z = -G_s^-1 G_c`` (G_s: the block-bidiagonal matching Jacobian w.r.t. the
  eliminated states, one sparse LU per point);
* constraint Jacobian ``J_o[:, c] + J_o[:, s] Z``, gradient ``grad_c + Z^T grad_s``;
* Hessian of the Lagrangian ``D^T H(w, lambda) D`` with ``D = [I; Z]`` and the matching
  rows' multipliers the adjoint ``mu = -G_s^-T (sigma grad_s + J_o[:, s]^T lambda_o +
  lambda_bounds)``: the lifted block-wise exact Hessian carries the curvature of the
  elimination.

The result is a small dense NLP (PEA/SEA on 8/12/8: 101 variables instead of 437) with
the lifted one's constraints, names and certificate; what it trades is the conditioning
of single shooting within each phase (a guess whose node states disagree with its
controls is replaced by the simulation of those controls).
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from shooting.guess import Guess
from shooting.layout import PhaseLayout, ShootingOptions
from shooting.nlp import Nlp
from shooting.ocp import Ocp
from shooting.transcription import Evaluation, MultipleShooting


class CondensedShooting(Nlp):
    """The condensed NLP of ``ocp`` (module docstring): a :class:`~shooting.nlp.Nlp`, so
    :func:`shooting.solve.solve`, the certificate and the parametric sensitivity take it
    as they take the lifted one. ``ocp``, ``layouts`` and ``stats`` are the lifted NLP's
    (the same Ocp, the same grid; its counters, which this NLP's evaluations advance)."""

    def __init__(self, ocp: Ocp, options: ShootingOptions | None = None) -> None:
        # the options as given (a re-solve built from them stays condensed); the lifted
        # NLP underneath integrates by the same options as a lifted one
        self.options = replace(options or ShootingOptions(), transcription="condensed")
        lifted = MultipleShooting(ocp, replace(self.options, transcription="lifted"))
        self._lifted = lifted
        self.ocp: Ocp = lifted.ocp
        self.layouts: list[PhaseLayout] = lifted.layouts
        self.stats = lifted.stats
        n = lifted.n
        self.elim = np.concatenate([lay.xcols[1:].ravel() for lay in lifted.layouts])
        self.keep = np.setdiff1d(np.arange(n), self.elim)
        self.match = np.concatenate([np.arange(lifted.m)[lay.matching.rows]
                                     for lay in lifted.layouts])
        self.other = np.setdiff1d(np.arange(lifted.m), self.match)
        s_lo, s_hi = lifted.lower[self.elim], lifted.upper[self.elim]
        self.bounded = np.flatnonzero(np.isfinite(s_lo) | np.isfinite(s_hi))   # in elim
        self.n = self.keep.size
        self.m = self.other.size + self.bounded.size
        self.lower, self.upper = lifted.lower[self.keep], lifted.upper[self.keep]
        self.cl = np.concatenate([lifted.cl[self.other], s_lo[self.bounded]])
        self.cu = np.concatenate([lifted.cu[self.other], s_hi[self.bounded]])
        self.x_scaling = lifted.x_scaling[self.keep]
        self.g_scaling = np.concatenate([lifted.g_scaling[self.other],
                                         lifted.x_scaling[self.elim[self.bounded]]])
        self.obj_scaling = lifted.obj_scaling
        self.row_names = [lifted.row_names[i] for i in self.other] + \
            [f"bound:{lifted.variable_name(int(j))}" for j in self.elim[self.bounded]]
        self._layout_key = lifted.layout_key + "|condensed"
        self._lifted_rows, self._lifted_cols = lifted.jacobian_structure()
        self._rows, self._cols = self._pattern()
        self.nnz = self._rows.size
        self._cache: Evaluation | None = None
        self._hessian: CondensedHessian | None = None

    @property
    def lifted(self) -> MultipleShooting:
        """The lifted NLP underneath: the discretization (layouts, step counts, samples)
        and the kernels' plumbing, for code that needs them (:class:`~shooting.nlp.Nlp`)."""
        return self._lifted

    @property
    def layout_key(self) -> str:
        return self._layout_key

    # -- the elimination -------------------------------------------------------------------
    def lifted_point(self, w_c: np.ndarray) -> np.ndarray:
        """The lifted point of ``w_c``: node states by forward simulation of each phase
        (the evaluation's, so a point just evaluated is not simulated again)."""
        return self.evaluate(w_c, derivatives=False).condensed["lifted_w"].copy()

    def _split(self, jac_values: np.ndarray) -> tuple[sp.csr_matrix, sp.csr_matrix,
                                                      sp.csc_matrix, sp.csr_matrix]:
        """The lifted Jacobian's blocks: other rows x (kept, eliminated) columns, and the
        matching rows x (eliminated, kept) columns."""
        J = sp.csr_matrix((jac_values, (self._lifted_rows, self._lifted_cols)),
                          shape=(self.lifted.m, self.lifted.n))
        Jo, Jm = J[self.other], J[self.match]
        return Jo[:, self.keep], Jo[:, self.elim], Jm[:, self.elim].tocsc(), Jm[:, self.keep]

    def _condense(self, jac_values: np.ndarray) -> tuple[np.ndarray, np.ndarray, Any,
                                                         sp.csr_matrix]:
        """(condensed Jacobian, dense m x n; Z; the LU of G_s; J_o[:, s])."""
        Joc, Jos, Gs, Gc = self._split(jac_values)
        lu = splu(Gs)
        Z = -lu.solve(Gc.toarray())
        Jc = np.vstack([Joc.toarray() + Jos @ Z, Z[self.bounded]])
        return Jc, Z, lu, Jos

    def _pattern(self) -> tuple[np.ndarray, np.ndarray]:
        """The condensed Jacobian's fixed pattern: its structure at generic values of the
        lifted one (random values cancel nowhere)."""
        rng = np.random.default_rng(0)
        Jc, _, _, _ = self._condense(rng.uniform(0.5, 1.5, self._lifted_rows.size))
        rows, cols = np.nonzero(Jc)
        return rows.astype(np.int64), cols.astype(np.int64)

    # -- the NLP ---------------------------------------------------------------------------
    def evaluate(self, w_c: np.ndarray, derivatives: bool = True) -> Evaluation:
        c = self._cache
        if c is not None and (c.jac is not None or not derivatives) and np.array_equal(c.w, w_c):
            return c
        lifted = self.lifted
        w = np.zeros(lifted.n)
        w[self.keep] = w_c
        # the eliminated node states (left 0 here) are the simulation's
        want = derivatives or lifted.options.eager_derivatives
        ev = lifted.evaluate_simulated(w, want)
        w = ev.w
        g = np.concatenate([ev.g[self.other], w[self.elim[self.bounded]]])
        jac = grad = None
        extra: dict[str, Any] = {"lifted_w": w, "lifted": ev}
        if want:
            t1 = time.perf_counter()
            Jc, Z, lu, Jos = self._condense(ev.jac)
            jac = Jc[self._rows, self._cols]
            grad = ev.grad[self.keep] + Z.T @ ev.grad[self.elim]
            extra.update(Z=Z, lu=lu, Jos=Jos)
            self.stats["evaluation_time"] += time.perf_counter() - t1
        out = Evaluation(np.array(w_c, dtype=float), ev.f, g, grad, jac, ev.phases, ev.lagrange,
                         condensed=extra)
        self._cache = out
        return out

    def jacobian_structure(self) -> tuple[np.ndarray, np.ndarray]:
        return self._rows, self._cols

    def exact_hessian(self) -> CondensedHessian:
        if self._hessian is None:
            self._hessian = CondensedHessian(self)
        return self._hessian

    # -- guesses and names -----------------------------------------------------------------
    def pack(self, guess: Guess) -> np.ndarray:
        return self.lifted.pack(guess)[self.keep]

    def unpack(self, w_c: np.ndarray) -> Guess:
        return self.lifted.unpack(self.lifted_point(w_c))

    def variable_name(self, j: int) -> str:
        return self.lifted.variable_name(int(self.keep[j]))

    def set_proximal(self, reference: Guess | None, states: float = 0.0, controls: float = 0.0,
                     parameters: float = 0.0, durations: float = 0.0) -> None:
        """The lifted NLP's proximal term (:meth:`MultipleShooting.set_proximal`), whose
        eliminated states' part acts through the simulation."""
        self._cache = None
        self.lifted.set_proximal(reference, states=states, controls=controls,
                                 parameters=parameters, durations=durations)

    def step_samples(self) -> dict[str, tuple[np.ndarray, np.ndarray, float]]:
        """:meth:`MultipleShooting.step_samples` in this NLP's rows (none is a matching
        condition, so all of them are kept)."""
        row = np.full(self.lifted.m, -1, dtype=np.int64)
        row[self.other] = np.arange(self.other.size)
        return {key: (row[rows], pos, spacing)
                for key, (rows, pos, spacing) in self.lifted.step_samples().items()}


class CondensedHessian:
    """Lower-triangular (dense) Hessian of the condensed Lagrangian (module docstring)."""

    def __init__(self, nlp: CondensedShooting) -> None:
        self.nlp = nlp
        self.lifted = nlp.lifted.exact_hessian()
        self.rows, self.cols = np.tril_indices(nlp.n)
        self._lr, self._lc = self.lifted.structure()

    def structure(self) -> tuple[np.ndarray, np.ndarray]:
        return self.rows, self.cols

    def values(self, w_c: np.ndarray, lam: np.ndarray, sigma: float) -> np.ndarray:
        nlp = self.nlp
        ev = nlp.evaluate(w_c, derivatives=True)
        c = ev.condensed
        Z, lu, Jos = c["Z"], c["lu"], c["Jos"]
        n_o = nlp.other.size
        lam_o = lam[:n_o]
        rhs = sigma * c["lifted"].grad[nlp.elim] + Jos.T @ lam_o
        rhs[nlp.bounded] += lam[n_o:]
        mu = -lu.solve(rhs, trans="T")
        lam_full = np.zeros(nlp.lifted.m)
        lam_full[nlp.other] = lam_o
        lam_full[nlp.match] = mu
        hv = self.lifted.values(c["lifted_w"], lam_full, sigma)
        n = nlp.lifted.n
        H = sp.csr_matrix((hv, (self._lr, self._lc)), shape=(n, n))
        H = H + sp.triu(H.T, 1)         # the full symmetric matrix from its lower triangle
        D = np.zeros((n, nlp.n))
        D[nlp.keep, np.arange(nlp.n)] = 1.0
        D[nlp.elim] = Z
        # einsum, not BLAS: at these sizes (n_c ~ 100) OpenBLAS's threads cost more than
        # they save, three times the whole projection on a loaded 2-core machine
        Hc = np.einsum("ij,ik->jk", D, H @ D)
        return Hc[self.rows, self.cols]


def transcribe(ocp: Ocp, options: ShootingOptions | None = None) -> Nlp:
    """The NLP of ``ocp`` by ``options.transcription``: ``lifted`` (every node state a
    variable, block-sparse) or ``condensed`` (node states inside a phase eliminated)."""
    transcription = (options or ShootingOptions()).transcription
    if transcription == "lifted":
        return MultipleShooting(ocp, options)
    if transcription == "condensed":
        return CondensedShooting(ocp, options)
    raise ValueError(f"transcription: expected 'lifted' or 'condensed', got {transcription!r}")


__all__ = ["CondensedHessian", "CondensedShooting", "transcribe"]

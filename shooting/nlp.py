"""The NLP interface both transcriptions implement: what the solver, the certificate, the
parametric sensitivity and an application may ask of a transcribed OCP.

:class:`Nlp` is a :class:`typing.Protocol`: :func:`shooting.solve.solve`,
:func:`shooting.certificate.certify`, :mod:`shooting.parametric` and
:func:`shooting.workflow.solve_ocp` take any object with these members.
:class:`~shooting.transcription.MultipleShooting` (lifted: every node state a variable)
and :class:`~shooting.condensing.CondensedShooting` (node states inside a phase
eliminated) subclass it explicitly and inherit the methods written here once over the
other members (:meth:`Nlp.clip_to_bounds`, :meth:`Nlp.violations`, :meth:`Nlp.binding`,
:meth:`Nlp.transfer`).

What belongs to the discretization rather than to the NLP's variables (the phase
layouts with their grids, step counts and constraint samples, the kernels' evaluation
at points) is the lifted NLP's: ``nlp.lifted`` is that NLP (a lifted one is its own), so
code that reads the discretization says so, and a condensed NLP hands out nothing
through a side door.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from shooting.guess import Guess, Multipliers

if TYPE_CHECKING:
    from shooting.layout import PhaseLayout, ShootingOptions
    from shooting.ocp import Ocp
    from shooting.transcription import Evaluation, MultipleShooting


class EvaluationError(ArithmeticError):
    """The NLP functions cannot be evaluated at this point (an integration failed)."""


@runtime_checkable
class Hessian(Protocol):
    """An exact Hessian of the Lagrangian ``sigma f + lam^T g``: a fixed lower-triangular
    pattern and its values at a point (what Ipopt's ``hessian`` callback wants)."""

    def structure(self) -> tuple[np.ndarray, np.ndarray]: ...

    def values(self, w: np.ndarray, lam: np.ndarray, sigma: float) -> np.ndarray: ...


@runtime_checkable
class Nlp(Protocol):
    """A transcribed OCP as Ipopt sees it (sizes, bounds, scalings, one cached
    evaluation per point, sparsity patterns), with the names and guesses around it.

    ``n`` variables, ``m`` constraints, ``nnz`` Jacobian entries; bounds ``lower``,
    ``upper`` (n,) and ``cl``, ``cu`` (m,); Ipopt's user scaling ``x_scaling``,
    ``g_scaling``, ``obj_scaling``; ``row_names`` (m,) and :meth:`variable_name`;
    ``layout_key`` (multipliers are reusable between NLPs of equal keys); ``stats``
    (counters: ``evaluations``, ``integrations`` (integrator calls, one per phase),
    ``intervals`` (shooting intervals integrated), ``failures``, ``evaluation_time``).
    """

    ocp: Ocp
    options: ShootingOptions
    layouts: list[PhaseLayout]
    n: int
    m: int
    nnz: int
    lower: np.ndarray
    upper: np.ndarray
    cl: np.ndarray
    cu: np.ndarray
    x_scaling: np.ndarray
    g_scaling: np.ndarray
    obj_scaling: float
    row_names: list[str]
    stats: dict[str, Any]

    @property
    def layout_key(self) -> str: ...

    @property
    def lifted(self) -> MultipleShooting:
        """The lifted NLP of the same Ocp and discretization (a lifted NLP is its own)."""
        ...

    def evaluate(self, w: np.ndarray, derivatives: bool = True) -> Evaluation:
        """Objective, constraints and (with ``derivatives``) gradient and Jacobian values
        at w; raises :class:`~shooting.transcription.EvaluationError` where the
        integration fails."""
        ...

    def jacobian_structure(self) -> tuple[np.ndarray, np.ndarray]: ...

    def exact_hessian(self) -> Hessian:
        """The exact Hessian of this NLP's Lagrangian (built once, then the same)."""
        ...

    def pack(self, guess: Guess) -> np.ndarray: ...

    def unpack(self, w: np.ndarray) -> Guess: ...

    def variable_name(self, j: int) -> str: ...

    def set_proximal(self, reference: Guess | None, states: float = 0.0,
                     controls: float = 0.0, parameters: float = 0.0,
                     durations: float = 0.0) -> None:
        """Add (None: remove) a proximal term on the objective (see
        :meth:`MultipleShooting.set_proximal`)."""
        ...

    def step_samples(self) -> dict[str, tuple[np.ndarray, np.ndarray, float]]:
        """The rows of the path constraints held at integrator steps, by constraint and
        interval: row indices, positions in the interval (0 .. 1), mean spacing."""
        ...

    # -- written once over the members above ---------------------------------------------
    def clip_to_bounds(self, w: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(w, self.lower), self.upper)

    def violations(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bound violations of the constraints (m,) and of the variables (n,), >= 0."""
        g = self.evaluate(w, derivatives=False).g
        vg = np.maximum(np.maximum(self.cl - g, g - self.cu), 0.0)
        vx = np.maximum(np.maximum(self.lower - w, w - self.upper), 0.0)
        return vg, vx

    def binding(self, w: np.ndarray, multipliers: np.ndarray | None = None,
                tol: float = 1e-6) -> list[str]:
        """Names of the inequality constraints active at w (largest multiplier first)."""
        g = self.evaluate(w, derivatives=False).g
        ineq = self.cl < self.cu
        act = ineq & ((np.abs(g - self.cl) <= tol * np.maximum(1.0, np.abs(self.cl))) |
                      (np.abs(g - self.cu) <= tol * np.maximum(1.0, np.abs(self.cu))))
        idx = np.flatnonzero(act)
        if multipliers is not None:
            idx = idx[np.argsort(-np.abs(multipliers[idx]))]
        return [self.row_names[j] for j in idx]

    def transfer(self, other: Nlp, guess: Guess) -> Guess:
        """``guess`` (a solution of ``other``) with its multipliers carried over to this NLP,
        for a re-solve on other step counts or constraint samples: bound multipliers where
        the variables are the same; constraint multipliers by row name (rows new here
        start at 0), except those of the path constraints held at integrator steps.

        A sampled path constraint's multipliers approximate its multiplier density
        times the samples' spacing, so they go over by position in the interval: the
        density interpolated at the new samples times the new spacing, which keeps the
        constraint's total force where the samples get denser (carried by sample ordinal,
        the 5th of 14 samples would hand its multiplier to the 5th of 74, a fifth of the
        way along, and an active arc's force would multiply)."""
        mult = guess.multipliers
        out = guess.copy()
        out.multipliers, out.layout = None, ""
        if mult is None or other.n != self.n or mult.constraints.shape[0] != other.m:
            return out
        lam = np.zeros(self.m)
        by_name = np.ones(self.m, dtype=bool)
        before = other.step_samples()
        for key, (rows, pos, spacing) in self.step_samples().items():
            by_name[rows] = False
            old = before.get(key)
            if old is not None and old[0].size:
                lam[rows] = np.interp(pos, old[1], mult.constraints[old[0]] / old[2]) * spacing
        index = {name: i for i, name in enumerate(other.row_names)}
        for i in np.flatnonzero(by_name).tolist():
            j = index.get(self.row_names[i])
            if j is not None:
                lam[i] = mult.constraints[j]
        out.multipliers = Multipliers(lam, mult.lower.copy(), mult.upper.copy(), mult.mu)
        out.layout = self.layout_key
        return out


__all__ = ["EvaluationError", "Hessian", "Nlp"]

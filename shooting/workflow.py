"""One call from an :class:`~shooting.ocp.Ocp` to a solved and certified result.

:func:`solve_ocp` is the three steps every OCP goes through, with the library's defaults:
transcribe (:func:`shooting.condensing.transcribe`, lifted or condensed by
``ShootingOptions.transcription``), solve with Ipopt (:func:`shooting.solve.solve`), and
re-simulate the solution with events (:func:`shooting.certificate.certify`).

Which :class:`~shooting.solve.SolverOptions` to use: the library's defaults
(limited-memory Hessian, warm start at mu 1e-4) need no second derivatives and suit a
first solve of a new, small problem; :data:`EXACT` (the exact block Hessian of
:mod:`shooting.hessian`, warm start at mu 1e-6: the settings of the monoped's configs)
converges in far fewer iterations on stiff, constrained problems and is the one to use
for repeated or warm-started solves (the README's Performance section measures both).
"""

from __future__ import annotations

from typing import Any

from shooting.certificate import CertificateOptions
from shooting.guess import Guess
from shooting.layout import ShootingOptions
from shooting.ocp import Ocp
from shooting.refinement import solve_refined
from shooting.regrid import RegridOptions
from shooting.result import Result
from shooting.solve import OcpResult, SolverOptions

EXACT = SolverOptions(hessian_approximation="exact", warm_start_mu=1e-6)
"""Exact Hessian, warm starts at mu 1e-6 (the monoped application's settings)."""


def solve_ocp(ocp: Ocp, guess: Guess, options: ShootingOptions | None = None,
              solver: SolverOptions | None = None,
              certificate: CertificateOptions | None = None, refine_intervals: int = 0,
              regrid: RegridOptions | None = None,
              discretization_tolerance: float | None = 1e-3,
              estimate_discretization: bool = True, confirm_discretization: bool = False,
              **certify_args: Any) -> tuple[OcpResult, Result]:
    """Transcribe ``ocp`` by ``options``, solve it from ``guess`` with ``solver`` and
    certify the solution; returns ``(result, certificate)`` (the three calls of the module
    docstring, to be made one by one where the NLP itself is wanted: re-solves, reports).
    ``certify_args`` go to :func:`~shooting.certificate.certify` (``quad``, ``nquad``).

    Every optimum also says how far its objective is from the continuous-time optimum:
    ``result.discretization_error`` (relative to ``max(|J|, 1)``), from one warm re-solve
    on the uniformly bisected grid (``estimate_discretization``), with a
    :class:`~shooting.refinement.DiscretizationWarning` when it exceeds
    ``discretization_tolerance``. ``refine_intervals`` > 0: up to that many rounds of
    refining the grid where the solution needs it (``regrid``'s criteria) and re-solving
    warm, until the estimate meets the tolerance (:func:`shooting.refinement.refine`;
    ``result.rounds`` reports each round, ``result.refinement`` why it stopped);
    ``confirm_discretization``: that stop confirmed by a round on the grid bisected
    everywhere (:class:`~shooting.refinement.RefinementOptions`)."""
    return solve_refined(ocp, guess, options, solver, certificate, refine_intervals, regrid,
                         discretization_tolerance, estimate_discretization,
                         confirm=confirm_discretization, **certify_args)


__all__ = ["EXACT", "solve_ocp"]

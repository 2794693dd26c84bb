"""Generic shooting core: Runge-Kutta integration with exact sensitivities, events, hybrid runs,
and the optimal-control workflow on top of it.

Knows nothing of any model; models hand in numba kernels of ``docs/kernel-contract.md``.

The OCP workflow (``docs/tutorial.md``), exported here and imported on first use::

    from shooting import Ocp, OcpPhase, ShootingOptions, check_ocp, solve_ocp
    ocp = Ocp([OcpPhase("move", system, 10, (1.0, 1.0), lagrange=effort)], nu=1, np=0)
    check_ocp(ocp, guess)                        # kernels' Jacobians vs central differences
    result, certificate = solve_ocp(ocp, guess, ShootingOptions("rk4", 4))

``Ocp``, ``OcpPhase``, ``PathConstraint``, ``PointConstraint``, ``TerminalCost``
(:mod:`shooting.ocp`); ``Guess`` (:mod:`shooting.guess`); ``MultipleShooting``,
``ShootingOptions`` (:mod:`shooting.transcription`); ``CondensedShooting``, ``transcribe``
(:mod:`shooting.condensing`); ``SolverOptions``, ``solve_nlp`` (:func:`shooting.solve.solve`);
``CertificateOptions``, ``certify`` (:mod:`shooting.certificate`); ``check_kernel``,
``check_ocp`` (:mod:`shooting.check`); ``solve_ocp``, ``EXACT`` (:mod:`shooting.workflow`);
``complex_step`` (:mod:`shooting.complexstep`: a kernel from its value alone);
``DiscretizationWarning`` (:mod:`shooting.refinement`). Every name is imported on first
access.

* :func:`integrate_interval` -- one interval ``t0 .. t0 + h`` with ``u`` linear from ``u0``
  to ``u1``: end state, quadratures, derivatives w.r.t. ``[x0 | u0 | u1 | p | h | t0]``,
  optionally ending at a :class:`Guard`; :func:`integrate_phase` -- all intervals of a
  phase in one jitted call.
* Schemes as data (:mod:`shooting.tableaus`): ``"rk4"`` (fixed step), ``"rkf45"``,
  ``"dopri5"`` (fixed step with ``n_steps``/``grid``, or error-controlled).
* :func:`simulate` -- hybrid runs over :class:`Phase` sequences (guards, :class:`Jump`
  maps, :class:`ControlGrid` controls), with derivatives through every event.

Example (kernels are plain ``@njit(cache=True)`` functions of the contract; here a point
mass thrown over flat ground, from :mod:`shooting.examples`)::

    import numpy as np
    from shooting import Guard, Jump, OdeSystem, Phase, integrate_interval, simulate
    from shooting.examples import ball_bounce_jump, ball_ground_guard, ball_rhs

    ball = OdeSystem(ball_rhs, nx=4, nu=2)
    p = np.array([1.0, 0.0, 0.8])                   # gravity, drag, restitution
    x0 = np.array([0.0, 1.0, 0.5, 0.0])
    r = integrate_interval(ball, x0, np.zeros(2), np.zeros(2), p, h=2.0,
                           event=Guard(ball_ground_guard, direction=-1))
    r.t, r.x, r.x_dx0, r.x_du0, r.x_du1, r.x_dp, r.x_dh, r.x_dt0, r.t_dz
    bounce = Phase(ball, Guard(ball_ground_guard, -1), Jump(ball_bounce_jump))
    run = simulate([bounce], x0, p, cycle=True, t_final=5.0)
    run.t_events, run.sol(2.5), run.x1_dx0
"""

# ruff: noqa: E402  (the cache is keyed before any module below defines a cached function)
from shooting import jitcache

jitcache.track(__name__)

import importlib

# every name, imported on first access: ``import shooting`` costs nothing but the cache's
# keying, so that a model's package can key its own cache through ``shooting.jitcache``
# without pulling in the core (the transcription brings scipy.sparse, the solver cyipopt)
_LAZY = {
    "KERNEL_SIGNATURE": "shooting.contract", "KERNEL_TYPE": "shooting.contract",
    "kernel_ref": "shooting.contract", "null_kernel": "shooting.contract",
    "Guard": "shooting.events", "Jump": "shooting.events", "jump_chain": "shooting.events",
    "saltation_matrix": "shooting.events",
    "ControlGrid": "shooting.hybrid", "Phase": "shooting.hybrid", "simulate": "shooting.hybrid",
    "OdeSystem": "shooting.integrate", "column_slices": "shooting.integrate",
    "integrate_interval": "shooting.integrate", "integrate_phase": "shooting.integrate",
    "Result": "shooting.result",
    "DOPRI5": "shooting.tableaus", "RK4": "shooting.tableaus", "RK8": "shooting.tableaus",
    "RKF45": "shooting.tableaus", "Tableau": "shooting.tableaus",
    "get_tableau": "shooting.tableaus",
    "Ocp": "shooting.ocp", "OcpPhase": "shooting.ocp", "PathConstraint": "shooting.ocp",
    "PointConstraint": "shooting.ocp", "TerminalCost": "shooting.ocp",
    "Guess": "shooting.guess", "MultipleShooting": "shooting.transcription",
    "ShootingOptions": "shooting.layout", "CondensedShooting": "shooting.condensing",
    "transcribe": "shooting.condensing", "SolverOptions": "shooting.solve",
    "solve_nlp": "shooting.solve", "CertificateOptions": "shooting.certificate",
    "certify": "shooting.certificate", "check_kernel": "shooting.check",
    "check_ocp": "shooting.check", "solve_ocp": "shooting.workflow",
    "EXACT": "shooting.workflow", "complex_step": "shooting.complexstep",
    "DiscretizationWarning": "shooting.refinement",
}


def __getattr__(name: str) -> object:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'shooting' has no attribute {name!r}")
    # solve_nlp: shooting.solve.solve (the name ``solve`` is the submodule's)
    value = getattr(importlib.import_module(module), "solve" if name == "solve_nlp" else name)
    globals()[name] = value     # found directly from now on, never shadowed by a submodule
    return value


__all__ = list(_LAZY)

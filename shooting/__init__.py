"""Generic shooting core: Runge-Kutta integration with exact sensitivities, events, hybrid runs.

Knows nothing of any model; models hand in numba kernels of ``docs/kernel-contract.md``.

* :func:`integrate_interval` -- one interval ``t0 .. t0 + h`` with ``u`` linear from ``u0``
  to ``u1``: end state, quadratures, derivatives w.r.t. ``[x0 | u0 | u1 | p | h | t0]``,
  optionally ending at a :class:`Guard`; :func:`integrate_phase` -- all intervals of a
  phase in one jitted call.
* Schemes as data (:mod:`shooting.tableaus`): ``"rk4"`` (fixed step), ``"rkf45"``,
  ``"dopri5"`` (fixed step with ``n_steps``/``grid``, or error-controlled).
* :func:`simulate` -- hybrid runs over :class:`Phase` sequences (guards, :class:`Jump`
  maps, :class:`ControlGrid` controls), with derivatives through every event.

Example (kernels are plain ``@njit(cache=True)`` functions of the contract)::

    from monoped import Monoped
    from monoped import kernels as kn
    from shooting import Guard, OdeSystem, integrate_interval

    m = Monoped("PEA", "SEA")
    flight = OdeSystem(kn.flight_rhs, m.nx, 2, data=m.data)
    r = integrate_interval(flight, x0, u0, u1, m.parameter_vector(), h=0.3,
                           event=Guard(kn.touchdown_guard, direction=-1))
    r.x, r.x_dx0, r.x_du0, r.x_du1, r.x_dp, r.x_dh, r.x_dt0, r.t, r.t_dz
"""

from shooting.contract import KERNEL_SIGNATURE, KERNEL_TYPE, kernel_ref, null_kernel
from shooting.events import Guard, Jump, jump_chain, saltation_matrix
from shooting.hybrid import ControlGrid, Phase, simulate
from shooting.integrate import OdeSystem, column_slices, integrate_interval, integrate_phase
from shooting.result import Result
from shooting.tableaus import DOPRI5, RK4, RKF45, Tableau, get_tableau

__all__ = [
    "DOPRI5", "KERNEL_SIGNATURE", "KERNEL_TYPE", "RK4", "RKF45", "ControlGrid", "Guard", "Jump",
    "OdeSystem", "Phase", "Result", "Tableau", "column_slices", "get_tableau",
    "integrate_interval", "integrate_phase", "jump_chain", "kernel_ref", "null_kernel",
    "saltation_matrix", "simulate",
]

"""The NLP of a transcription solved by Ipopt (through cyipopt), and its result.

:class:`IpoptProblem` is the adapter cyipopt wants: the five callbacks and the sparsity
pattern, delegating to the transcription (which caches per point). :func:`solve` runs
Ipopt from a :class:`~shooting.guess.Guess` (primal, and dual when the guess carries the
multipliers of the same NLP) and returns an :class:`OcpResult`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from shooting.guess import Guess, Multipliers
from shooting.nlp import Nlp
from shooting.result import Result
from shooting.transcription import EvaluationError

IPOPT_STATUS = {
    0: "Solve_Succeeded", 1: "Solved_To_Acceptable_Level", 2: "Infeasible_Problem_Detected",
    3: "Search_Direction_Becomes_Too_Small", 4: "Diverging_Iterates",
    5: "User_Requested_Stop", 6: "Feasible_Point_Found",
    -1: "Maximum_Iterations_Exceeded", -2: "Restoration_Failed",
    -3: "Error_In_Step_Computation", -4: "Maximum_CpuTime_Exceeded",
    -5: "Maximum_WallTime_Exceeded", -10: "Not_Enough_Degrees_Of_Freedom",
    -11: "Invalid_Problem_Definition", -12: "Invalid_Option", -13: "Invalid_Number_Detected",
    -100: "Unrecoverable_Exception", -101: "NonIpopt_Exception_Thrown",
    -102: "Insufficient_Memory", -199: "Internal_Error",
}
SUCCESS = (0, 1)

stop_requested: Callable[[], bool] | None = None
"""When set and true at an iteration, every solve stops there (User_Requested_Stop): the
hook through which an application's cancel request (a signal) reaches a running Ipopt."""


@dataclass(frozen=True)
class SolverOptions:
    """Ipopt settings. ``options`` are passed to Ipopt as they are (its own names).

    ``constraint_tolerance`` is Ipopt's ``constr_viol_tol`` (absolute, unscaled): the
    matching conditions must hold far below the re-simulation's tolerance. A warm start
    (a guess with multipliers of the same NLP) starts the barrier at ``warm_start_mu``.
    ``stall``: checkpoints (iteration, violation): a solve still infeasible by more than
    the violation at that iteration stops there (``User_Requested_Stop``), so a start that
    is not converging costs tens of iterations, not ``max_iterations``.
    """

    tolerance: float = 1e-6
    constraint_tolerance: float = 1e-8
    max_iterations: int = 1000
    hessian_approximation: str = "limited-memory"
    print_level: int = 0
    warm_start_mu: float = 1e-4
    max_wall_time: float | None = None
    options: dict[str, Any] = field(default_factory=dict)
    stall: tuple[tuple[int, float], ...] = ()


class IpoptProblem:
    """cyipopt's problem object over a transcription (objective, gradient, constraints,
    jacobian, jacobianstructure, intermediate)."""

    def __init__(self, nlp: Nlp,
                 on_iteration: Callable[[dict[str, float]], bool | None] | None = None) -> None:
        self.nlp = nlp
        self.on_iteration = on_iteration
        self.history: list[dict[str, float]] = []

    def _eval(self, w: np.ndarray, derivatives: bool) -> Any:
        import cyipopt

        try:
            return self.nlp.evaluate(w, derivatives)
        except EvaluationError as err:
            raise cyipopt.CyIpoptEvaluationError(str(err)) from None

    def objective(self, w: np.ndarray) -> float:
        return self._eval(w, False).f

    def gradient(self, w: np.ndarray) -> np.ndarray:
        return self._eval(w, True).grad

    def constraints(self, w: np.ndarray) -> np.ndarray:
        return self._eval(w, False).g

    def jacobian(self, w: np.ndarray) -> np.ndarray:
        return self._eval(w, True).jac

    def jacobianstructure(self) -> tuple[np.ndarray, np.ndarray]:
        return self.nlp.jacobian_structure()

    def intermediate(self, alg_mod: int, iter_count: int, obj_value: float, inf_pr: float,
                     inf_du: float, mu: float, d_norm: float, regularization_size: float,
                     alpha_du: float, alpha_pr: float, ls_trials: int) -> bool:
        rec = {"iteration": iter_count, "objective": obj_value, "inf_pr": inf_pr,
               "inf_du": inf_du, "mu": mu, "alpha_pr": alpha_pr, "ls_trials": ls_trials,
               "restoration": alg_mod == 1}
        self.history.append(rec)
        if stop_requested is not None and stop_requested():
            return False
        if self.on_iteration is not None:
            return self.on_iteration(rec) is not False
        return True


class ExactHessianProblem(IpoptProblem):
    """The adapter with the NLP's exact Hessian of the Lagrangian
    (:meth:`~shooting.nlp.Nlp.exact_hessian`: the lifted NLP's block-wise one, or the
    condensed NLP's projection of it)."""

    def __init__(self, nlp: Nlp,
                 on_iteration: Callable[[dict[str, float]], bool | None] | None = None) -> None:
        super().__init__(nlp, on_iteration)
        self.block_hessian = nlp.exact_hessian()
        self.hessian_time = 0.0

    def hessianstructure(self) -> tuple[np.ndarray, np.ndarray]:
        return self.block_hessian.structure()

    def hessian(self, w: np.ndarray, lagrange: np.ndarray, obj_factor: float) -> np.ndarray:
        import cyipopt

        t0 = time.perf_counter()
        try:
            return self.block_hessian.values(w, lagrange, obj_factor)
        except EvaluationError as err:
            raise cyipopt.CyIpoptEvaluationError(str(err)) from None
        finally:
            self.hessian_time += time.perf_counter() - t0


def _stalled(checkpoints: tuple[tuple[int, float], ...],
             then: Callable[[dict[str, float]], bool | None] | None
             ) -> Callable[[dict[str, float]], bool]:
    """An iteration callback that stops Ipopt at a checkpoint it reaches still infeasible
    (``SolverOptions.stall``), else defers to ``then``."""
    def watch(rec: dict[str, float]) -> bool:
        for it, violation in checkpoints:
            if rec["iteration"] == it and rec["inf_pr"] > violation:
                return False
        return then is None or then(rec) is not False
    return watch


def _user_objective(nlp: Nlp, value: float) -> float:
    """Ipopt's objective (``sign * J``) as the Ocp's objective J (its ``sense``)."""
    if nlp.ocp.sense == "maximize":
        return -float(value)
    return float(value)


class OcpResult(Result):
    """Ipopt's outcome on an OCP: ``status`` (Ipopt's code), ``status_name``, ``message``,
    ``success``, ``objective`` (J in the Ocp's ``sense``; ``history`` has Ipopt's
    ``sign * J``), ``solution`` (a :class:`Guess` carrying the multipliers),
    ``w`` (the NLP point), ``iterations``, ``constraint_violation``,
    ``bound_violation``, ``timing`` {first_evaluation, evaluation (functions, derivatives
    and Hessians), hessian, ipopt, total},
    ``evaluations``, ``failed_evaluations``, ``history`` (per iteration), ``binding``."""


def solve(nlp: Nlp, guess: Guess, options: SolverOptions | None = None,
          on_iteration: Callable[[dict[str, float]], bool | None] | None = None) -> OcpResult:
    """Solve the NLP from ``guess`` (warm-started if it carries this NLP's multipliers)."""
    import cyipopt

    opt = options or SolverOptions()
    t_start = time.perf_counter()
    w0 = nlp.clip_to_bounds(nlp.pack(guess))
    # The first evaluation pays for loading (or compiling) the kernels; timed on its own.
    nlp.stats["evaluation_time"] = 0.0
    first_ok = True
    t0 = time.perf_counter()
    try:
        nlp.evaluate(w0, True)
    except EvaluationError as err:
        first_ok = False
        first_error = str(err)
    t_first = time.perf_counter() - t0
    nlp.stats["evaluation_time"] = 0.0
    if not first_ok:
        return OcpResult(status=-13, status_name="Invalid_Number_Detected",
                         message=f"the initial guess cannot be evaluated: {first_error}",
                         success=False, objective=float("nan"), solution=guess, w=w0,
                         iterations=0, constraint_violation=float("inf"),
                         bound_violation=0.0, timing={"first_evaluation": t_first,
                                                      "evaluation": 0.0, "ipopt": 0.0,
                                                      "total": time.perf_counter() - t_start},
                         evaluations=1, failed_evaluations=1, history=[], binding=[])
    exact = opt.hessian_approximation == "exact"
    watch = on_iteration if not opt.stall else _stalled(opt.stall, on_iteration)
    adapter = ExactHessianProblem(nlp, watch) if exact else IpoptProblem(nlp, watch)
    problem = cyipopt.Problem(n=nlp.n, m=nlp.m, problem_obj=adapter, lb=nlp.lower,
                              ub=nlp.upper, cl=nlp.cl, cu=nlp.cu)
    problem.set_problem_scaling(nlp.obj_scaling, nlp.x_scaling, nlp.g_scaling)
    ipopt_options: dict[str, Any] = {
        "nlp_scaling_method": "user-scaling",
        "tol": opt.tolerance,
        "constr_viol_tol": opt.constraint_tolerance,
        "max_iter": opt.max_iterations,
        "hessian_approximation": opt.hessian_approximation,
        "print_level": opt.print_level,
        "sb": "yes",
    }
    if opt.max_wall_time is not None:
        ipopt_options["max_wall_time"] = float(opt.max_wall_time)
    warm = guess.multipliers is not None and guess.layout == nlp.layout_key
    if warm:
        ipopt_options.update({
            "warm_start_init_point": "yes", "mu_init": opt.warm_start_mu,
            "warm_start_bound_push": 1e-9, "warm_start_bound_frac": 1e-9,
            "warm_start_slack_bound_push": 1e-9, "warm_start_slack_bound_frac": 1e-9,
            "warm_start_mult_bound_push": 1e-9,
        })
    ipopt_options.update(opt.options)
    for key, value in ipopt_options.items():
        problem.add_option(key, value)
    ev0 = nlp.stats["evaluations"]
    fail0 = nlp.stats["failures"]
    t_ipopt = time.perf_counter()
    if warm:
        mult = guess.multipliers
        w_opt, info = problem.solve(w0, lagrange=mult.constraints, zl=mult.lower, zu=mult.upper)
    else:
        w_opt, info = problem.solve(w0)
    wall = time.perf_counter() - t_ipopt
    problem.close()
    status = int(info["status"])
    t_hess = adapter.hessian_time if exact else 0.0
    t_eval = nlp.stats["evaluation_time"] + t_hess
    history = adapter.history
    mu_end = history[-1]["mu"] if history else None
    solution = nlp.unpack(w_opt)
    solution.multipliers = Multipliers(np.asarray(info["mult_g"], float).copy(),
                                       np.asarray(info["mult_x_L"], float).copy(),
                                       np.asarray(info["mult_x_U"], float).copy(), mu_end)
    solution.layout = nlp.layout_key
    try:
        vg, vx = nlp.violations(w_opt)
        cviol, bviol = float(vg.max(initial=0.0)), float(vx.max(initial=0.0))
        binding = nlp.binding(w_opt, solution.multipliers.constraints)
    except EvaluationError:
        cviol, bviol, binding = float("inf"), float("inf"), []
    msg = info.get("status_msg", b"")
    if isinstance(msg, bytes):
        msg = msg.decode(errors="replace")
    return OcpResult(
        status=status, status_name=IPOPT_STATUS.get(status, f"status {status}"),
        message=msg, success=status in SUCCESS, objective=_user_objective(nlp, info["obj_val"]),
        solution=solution, w=np.asarray(w_opt, float).copy(),
        iterations=int(history[-1]["iteration"]) if history else 0,
        constraint_violation=cviol, bound_violation=bviol, warm_start=warm,
        timing={"first_evaluation": t_first, "evaluation": t_eval, "hessian": t_hess,
                "ipopt": max(wall - t_eval, 0.0), "total": time.perf_counter() - t_start},
        evaluations=nlp.stats["evaluations"] - ev0,
        failed_evaluations=nlp.stats["failures"] - fail0, history=history, binding=binding)


__all__ = ["IPOPT_STATUS", "ExactHessianProblem", "IpoptProblem", "OcpResult", "SolverOptions",
           "solve"]

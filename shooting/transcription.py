"""Direct multiple shooting: an :class:`~shooting.ocp.Ocp` as a block-sparse NLP.

The NLP's variables, constraint rows, bounds, scales and Jacobian pattern are its
layout (:class:`~shooting.layout.ShootingLayout`, which :class:`MultipleShooting`
extends); this module evaluates the NLP at a point.

All intervals of a phase are integrated by one :func:`integrate_phase` call per point,
*with* sensitivities (``eager_derivatives``): Ipopt asks for the derivatives at nearly
every point whose values it asks for, so one integration per point serves the objective,
the constraints and both derivatives; a point is evaluated once and cached.

An integration that fails at a trial point (step limit, non-finite state) raises
:class:`EvaluationError`; the Ipopt adapter turns it into a failed evaluation, so Ipopt
cuts its step instead of receiving NaN.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from shooting import check
from shooting._points import evaluate_points
from shooting.contract import kernel_address
from shooting.guess import Guess
from shooting.integrate import integrate_phase
from shooting.layout import PhaseLayout, ShootingLayout, ShootingOptions, phase_step_counts
from shooting.nlp import EvaluationError, Hessian, Nlp
from shooting.ocp import Ocp, PathConstraint


@dataclass
class Evaluation:
    """Everything the NLP callbacks need at one point (computed once, cached)."""

    w: np.ndarray
    f: float
    g: np.ndarray
    grad: np.ndarray | None
    jac: np.ndarray | None
    phases: list[Any]
    lagrange: float
    grad_lagrange: np.ndarray | None = None
    condensed: dict[str, Any] | None = None     # a condensed NLP's elimination at w


class MultipleShooting(ShootingLayout, Nlp):
    """The NLP of an :class:`Ocp` by direct multiple shooting (see the module docstring);
    the lifted implementation of :class:`~shooting.nlp.Nlp`.

    Sizes ``n`` (variables), ``m`` (constraints), ``nnz`` (Jacobian entries); bounds
    ``lower``/``upper`` (variables) and ``cl``/``cu`` (constraints); scaling
    ``x_scaling``, ``g_scaling``, ``obj_scaling`` (Ipopt's user scaling: the NLP it solves
    is in these multiples). Callbacks: :meth:`objective`, :meth:`gradient`,
    :meth:`constraints`, :meth:`jacobian`, :meth:`jacobian_structure`.
    """

    def __init__(self, ocp: Ocp, options: ShootingOptions | None = None) -> None:
        if options is not None and options.transcription != "lifted":
            raise ValueError(f"MultipleShooting is the lifted NLP, the options ask for "
                             f"transcription={options.transcription!r}: build it with "
                             f"shooting.condensing.transcribe(ocp, options) (or solve_ocp), "
                             f"which dispatches on ShootingOptions.transcription")
        ShootingLayout.__init__(self, ocp, options)
        self._cache: Evaluation | None = None
        self._check_pending = check.wanted(self.options)
        self._proximal: tuple[np.ndarray, np.ndarray] | None = None
        self._hessian: Hessian | None = None
        self.stats = {"evaluations": 0, "integrations": 0, "intervals": 0, "failures": 0,
                      "evaluation_time": 0.0}


    @property
    def lifted(self) -> MultipleShooting:
        """This NLP (:attr:`shooting.nlp.Nlp.lifted`: the lifted NLP is its own)."""
        return self

    def exact_hessian(self) -> Hessian:
        """The block-wise exact Hessian of the Lagrangian (:mod:`shooting.hessian`)."""
        if self._hessian is None:
            from shooting.hessian import BlockHessian  # it imports this module

            self._hessian = BlockHessian(self)
        return self._hessian


    def set_proximal(self, reference: Guess | None, states: float = 0.0, controls: float = 0.0,
                     parameters: float = 0.0, durations: float = 0.0) -> None:
        """Add ``sum_j rho_j / 2 ((w_j - ref_j) / scale_j)^2`` to the objective (None
        removes it): a proximal term that keeps a homotopy stage near where it starts,
        with one weight rho per variable group, in units of the variables' scales."""
        self._cache = None
        if reference is None:
            self._proximal = None
            return
        rho = np.zeros(self.n)
        for lay in self.layouts:
            rho[lay.xcols] = states
        rho[self.uoff:self.pcols[0] if self.np else self.tcols[0]] = controls
        rho[self.pcols] = parameters
        rho[self.tcols] = durations
        self._proximal = (self.pack(reference), rho * self.x_scaling**2)


    # -- evaluation ------------------------------------------------------------------------
    def _address(self, kernel: Any) -> int:
        a = self._addresses.get(id(kernel))
        if a is None:
            a = kernel_address(kernel)
            self._addresses[id(kernel)] = a
        return a

    def _points(self, kernel: Any, n_out: int, t: np.ndarray, X: np.ndarray, U: np.ndarray,
                p: np.ndarray, data: np.ndarray, want: bool) -> tuple[np.ndarray, np.ndarray]:
        """A kernel at n points: out (n, n_out) and jac (n, n_out, ncol); ``p`` is one
        parameter vector for all points, or one per point (n, np)."""
        n = t.shape[0]
        P = np.repeat(p[None, :], n, axis=0) if p.ndim == 1 else p
        ncol = X.shape[1] + U.shape[1] + P.shape[1] + 1
        out = np.empty((n, n_out))
        jac = np.empty((n, n_out, ncol) if want else (n, 1, 1))
        evaluate_points(self._address(kernel), np.ascontiguousarray(t),
                        np.ascontiguousarray(X), np.ascontiguousarray(U),
                        np.ascontiguousarray(P), data, out, jac, want)
        return out, jac

    def evaluate(self, w: np.ndarray, derivatives: bool = True) -> Evaluation:
        """All NLP functions at w (cached: the same point is never integrated twice)."""
        c = self._cache
        if c is not None and (c.jac is not None or not derivatives) and \
                np.array_equal(c.w, w):
            return c
        return self._evaluate_counted(w, derivatives, simulate=False)

    def evaluate_simulated(self, w: np.ndarray, derivatives: bool = True) -> Evaluation:
        """All NLP functions at the point whose node states after each phase's first are
        the forward simulation of the phase from its first node: interval k + 1 starts
        where interval k ended (w's own later node states are not read), so every interval
        is integrated once and the matching conditions hold exactly. The evaluation's
        ``w`` is that point, and it is cached as :meth:`evaluate`'s (the condensed NLP's
        evaluation, :mod:`shooting.condensing`)."""
        return self._evaluate_counted(w, derivatives, simulate=True)

    def _evaluate_counted(self, w: np.ndarray, derivatives: bool,
                          simulate: bool) -> Evaluation:
        point = np.array(w, dtype=float)
        # a simulated point's node states are known only after its evaluation
        if self._check_pending and not simulate:
            self._check_kernels(point)
        want = derivatives or self.options.eager_derivatives
        t0 = time.perf_counter()
        try:
            ev = self._evaluate(point, want, simulate)
        except EvaluationError:
            self.stats["failures"] += 1
            raise
        finally:
            self.stats["evaluation_time"] += time.perf_counter() - t0
        if self._check_pending:
            self._check_kernels(ev.w)
        self.stats["evaluations"] += 1
        self._cache = ev
        return ev

    def _check_kernels(self, w: np.ndarray) -> None:
        self._check_pending = False
        check.check_once(self.ocp, self.unpack(w))

    def _evaluate(self, w: np.ndarray, want: bool, simulate: bool = False) -> Evaluation:
        opt = self.options
        p = w[self.pcols]
        T = w[self.tcols]
        t_start = np.concatenate([[0.0], np.cumsum(T)[:-1]])
        Ug = w[self.uoff:self.uoff + self.n_controls * self.nu].reshape(-1, self.nu)
        g = np.zeros(self.m)
        jac = self._jac_template.copy() if want else None
        grad = np.zeros(self.n) if want else None
        lagrange = 0.0
        grad_l = np.zeros(self.n) if want else None
        results = []
        step_sens = want and any(c.steps for ph in self.ocp.phases for c in ph.path)
        for lay in self.layouts:
            N = lay.N
            S = w[lay.xcols]
            U = Ug[lay.gidx]
            H, T0 = lay.interval_times(T, t_start)
            r = integrate_phase(lay.system, S[:-1], U, p, H, T0, method=opt.method,
                                n_steps=lay.n_steps, rtol=opt.rtol, atol=opt.atol,
                                max_steps=opt.max_steps, sensitivities=want,
                                step_sensitivities=step_sens, chained=simulate)
            self.stats["integrations"] += 1
            self.stats["intervals"] += N
            if not r.success or not np.all(np.isfinite(r.x)):
                raise EvaluationError(f"phase {lay.phase.name}: {r.message}")
            if simulate:
                S[1:] = r.x
                w[lay.xcols[1:]] = r.x
            results.append(r)
            blk = lay.matching
            g[blk.rows] = (r.x - S[1:]).ravel()
            if want:
                jac[blk.jac.start:blk.jac.start + lay.matching_dense] = \
                    self._interval_local(lay, r.jac).ravel()
            if lay.system.nquad:
                lagrange += float(r.q.sum())
                if want:
                    gl = self._interval_local(lay, r.jac_q)
                    grad_l += np.bincount(np.broadcast_to(lay.interval_cols[:, None, :],
                                                          gl.shape).ravel(),
                                          weights=gl.ravel(), minlength=self.n)
            memo: dict = {}
            for c, nodes, blk_n, blk_s in lay.path_blocks:
                if blk_n is not None:
                    tk = lay.node_times(T[lay.index], t_start[lay.index], nodes)
                    out, J = self._points(c.kernel, c.n_out, tk, S[nodes], U[nodes], p,
                                          lay.system.data, want)
                    g[blk_n.rows] = out[:, c.rows].ravel()
                    if want:
                        jac[blk_n.jac] = self._node_local(lay, J[:, c.rows, :],
                                                          nodes).ravel()
                if blk_s is not None:
                    self._step_constraint(lay, c, r, U, p, want, g, jac, blk_s, memo)
        for lay in self.layouts:
            ph, N = lay.phase, lay.N
            tN = t_start[lay.index] + T[lay.index]
            xN = w[lay.xcols[-1]]
            uN = Ug[lay.gidx[-1]]
            if lay.index + 1 < self.nph:
                nxt = self.layouts[lay.index + 1]
                blk = lay.linkage
                x1 = w[nxt.xcols[0]]
                if ph.jump is None:
                    g[blk.rows] = x1 - xN
                else:
                    out, J = self._points(ph.jump.kernel, nxt.nx, np.array([tN]), xN[None],
                                          uN[None], p, lay.system.data, want)
                    g[blk.rows] = x1 - out[0]
                    if want:
                        nd = blk.shape[1] * blk.shape[2]
                        jac[blk.jac.start:blk.jac.start + nd] = \
                            -self._node_local(lay, J, np.array([N])).ravel()
            if lay.switching is not None:
                out, J = self._points(ph.guard.kernel, 1, np.array([tN]), xN[None], uN[None],
                                      p, lay.system.data, want)
                g[lay.switching.rows] = out[0]
                if want:
                    jac[lay.switching.jac] = self._node_local(lay, J, np.array([N])).ravel()
        for pc, lay, node, blk in self.point_blocks:
            tk = lay.node_times(T[lay.index], t_start[lay.index], node)
            out, J = self._points(pc.kernel, pc.n_out, np.array([tk]), w[lay.xcols[node]][None],
                                  Ug[lay.gidx[node]][None], p, lay.system.data, want)
            g[blk.rows] = out[0, pc.rows]
            if want:
                jac[blk.jac] = self._node_local(lay, J[:, pc.rows, :], np.array([node])).ravel()
        if self.periodic_block is not None:
            blk, idx, d = self.periodic_block
            g[blk.rows] = w[self.layouts[-1].xcols[-1][idx]] - w[self.layouts[0].xcols[0][idx]] \
                - d * T.sum()
        if not np.all(np.isfinite(g)):
            raise EvaluationError("non-finite constraint values")
        f, grad = self._objective(lagrange, grad_l, T, want)
        if not self.ocp.lagrange_only:
            f, grad = self._terminal_objective(f, grad, w, Ug, p, T, t_start, want)
        if self._proximal is not None:
            ref, rho = self._proximal
            d = w - ref
            f += 0.5 * float(np.dot(rho * d, d))
            if want:
                grad = grad + rho * d
        if want and not (np.all(np.isfinite(jac)) and np.all(np.isfinite(grad))):
            raise EvaluationError("non-finite derivatives")
        return Evaluation(w, f, g, grad, jac, results, lagrange, grad_l)

    def _objective(self, lagrange: float, grad_l: np.ndarray | None, T: np.ndarray,
                   want: bool) -> tuple[float, np.ndarray | None]:
        wgt = self.ocp.objective_weight
        if not self.ocp.per_duration:
            return wgt * lagrange, (wgt * grad_l if want else None)
        total = float(T.sum())
        f = wgt * lagrange / total
        if not want:
            return f, None
        grad = wgt * grad_l / total
        grad[self.tcols] -= f / total
        return f, grad

    def _terminal_objective(self, f: float, grad: np.ndarray | None, w: np.ndarray,
                            Ug: np.ndarray, p: np.ndarray, T: np.ndarray, t_start: np.ndarray,
                            want: bool) -> tuple[float, np.ndarray | None]:
        """The Lagrange part ``f`` (and its gradient) completed to ``sign * J``: plus the
        terminal (Mayer) terms and, with ``minimum_time``, the total duration
        (:class:`~shooting.ocp.Ocp`)."""
        for tc, lay, node in self.terminal_items:
            tk = lay.node_times(T[lay.index], t_start[lay.index], node)
            out, J = self._points(tc.kernel, 1, np.array([tk]), w[lay.xcols[node]][None],
                                  Ug[lay.gidx[node]][None], p, lay.system.data, want)
            f += tc.weight * float(out[0, 0])
            if want:
                np.add.at(grad, lay.node_cols[node],
                          tc.weight * self._node_local(lay, J, np.array([node]))[0, 0])
        if self.ocp.minimum_time:
            f += float(T.sum())
            if want:
                grad[self.tcols] += 1.0
        sign = self.ocp.sign
        return sign * f, (sign * grad if want else None)

    def _interval_local(self, lay: PhaseLayout, R: np.ndarray,
                        intervals: np.ndarray | None = None) -> np.ndarray:
        """d/dz blocks (n, m, nz), z = [x0 | u0 | u1 | p | h | t0], of the intervals
        ``intervals`` (default: each of the phase's, in order) on their NLP columns (n, m,
        nx + 2 nu + np + i + 1): h and t0 through the phase durations."""
        k = R.shape[2] - 2
        tc = lay.interval_tcoef if intervals is None else lay.interval_tcoef[intervals]
        return np.concatenate([R[:, :, :k], np.einsum("nmc,ncj->nmj", R[:, :, k:], tc)],
                              axis=2)

    def _node_local(self, lay: PhaseLayout, J: np.ndarray, nodes: np.ndarray) -> np.ndarray:
        """Kernel Jacobians (n, m, nx + nu + np + 1) at nodes on the NLP columns of a node."""
        return np.concatenate([J[:, :, :-1], J[:, :, -1:] * lay.node_tcoef[nodes][:, None, :]],
                              axis=2)

    def _step_constraint(self, lay: PhaseLayout, c: PathConstraint, r: Any, U: np.ndarray,
                         p: np.ndarray, want: bool, g: np.ndarray, jac: np.ndarray | None,
                         blk: Any, memo: dict | None = None) -> None:
        """A path constraint at the sampled interior steps of every interval."""
        out, R = self.step_values(lay, c, r, U[:-1], U[1:], p, want, memo=memo)
        g[blk.rows] = out.ravel()
        if want:
            jac[blk.jac] = self._interval_local(lay, R, lay.samples.interval).ravel()

    def step_values(self, lay: PhaseLayout, c: PathConstraint, r: Any, U0: np.ndarray,
                    U1: np.ndarray, p: np.ndarray, want: bool,
                    intervals: np.ndarray | None = None,
                    memo: dict | None = None) -> tuple[np.ndarray, np.ndarray | None]:
        """Path constraint c at the sampled interior steps (``lay.samples``) of n
        integrations (a result ``r`` with step sensitivities when ``want``; row i integrates
        the phase's interval ``intervals[i]``, by default row i), each with its control
        going U0 -> U1 and parameters p (np,) or (n, np): values (K, m) and their
        derivatives w.r.t. the rows' z = [x0 | u0 | u1 | p | h | t0], one per sample of
        every row, in the order of :meth:`Samples.flat`. ``memo`` (a dict, one per
        result r) shares the kernel's evaluation between constraints on the same kernel."""
        out, J, rows, idx, _, s = self.step_kernel(lay, c, r, U0, U1, p, want, intervals,
                                                   memo)
        if not want:
            return out, None
        return out, step_z(J, s, lay.nx, self.nu, r.jac_steps[rows, idx])

    def step_kernel(self, lay: PhaseLayout, c: PathConstraint, r: Any, U0: np.ndarray,
                    U1: np.ndarray, p: np.ndarray, want: bool,
                    intervals: np.ndarray | None = None,
                    memo: dict | None = None) -> tuple[np.ndarray, ...]:
        """As :meth:`step_values`, but the kernel's own Jacobian (K, m, nx + nu + np + 1)
        at the samples, not chained to z; also each sample's integration row, step index,
        position among the phase's samples and position s in its interval."""
        key = (id(c.kernel), want)
        hit = None if memo is None else memo.get(key)
        if hit is None:
            n = U0.shape[0]
            which = np.arange(n) if intervals is None else intervals
            rows, idx, pos = lay.samples.flat(which)
            s = idx / lay.steps[which[rows]]
            X = r.x_steps[rows, idx, :]
            t = r.t_steps[rows, idx]
            Uk = (1.0 - s)[:, None] * U0[rows] + s[:, None] * U1[rows]
            P = p[rows] if p.ndim == 2 else p
            out, J = self._points(c.kernel, c.n_out, t, X, Uk, np.ascontiguousarray(P),
                                  lay.system.data, want)
            hit = (out, J, rows, idx, pos, s)
            if memo is not None:
                memo[key] = hit
        out, J, rows, idx, pos, s = hit
        return out[:, c.rows], (J[:, c.rows, :] if want else None), rows, idx, pos, s

    # -- the five callbacks of cyipopt -----------------------------------------------------
    def objective(self, w: np.ndarray) -> float:
        return self.evaluate(w, derivatives=False).f

    def gradient(self, w: np.ndarray) -> np.ndarray:
        return self.evaluate(w, derivatives=True).grad

    def constraints(self, w: np.ndarray) -> np.ndarray:
        return self.evaluate(w, derivatives=False).g

    def jacobian(self, w: np.ndarray) -> np.ndarray:
        return self.evaluate(w, derivatives=True).jac

    def jacobian_structure(self) -> tuple[np.ndarray, np.ndarray]:
        return self._rows, self._cols


def step_z(J: np.ndarray, s: np.ndarray, nx: int, nu: int,
           Sx: np.ndarray | None = None) -> np.ndarray:
    """A kernel's Jacobian J (K, m, nx + nu + np + 1) at steps s (K,) of their intervals
    (control (1 - s) u0 + s u1, time t0 + s h) chained to z = [x0 | u0 | u1 | p | h | t0]
    (K, m, nz): through the step states' sensitivities Sx (K, nx, nz), or, without them,
    only the direct dependence (the x0 columns left 0)."""
    K, m, ncolk = J.shape
    npar = ncolk - nx - nu - 1
    nz = nx + 2 * nu + npar + 2
    R = np.einsum("nmx,nxz->nmz", J[:, :, :nx], Sx) if Sx is not None else \
        np.zeros((K, m, nz))
    ss = s[:, None]
    Ju = J[:, :, nx:nx + nu]
    R[:, :, nx:nx + nu] += (1.0 - ss)[:, :, None] * Ju
    R[:, :, nx + nu:nx + 2 * nu] += ss[:, :, None] * Ju
    R[:, :, nx + 2 * nu:nx + 2 * nu + npar] += J[:, :, nx + nu:nx + nu + npar]
    gt = J[:, :, -1]
    R[:, :, -2] += ss * gt
    R[:, :, -1] += gt
    return R


__all__ = ["EvaluationError", "Evaluation", "MultipleShooting", "ShootingOptions",
           "phase_step_counts"]

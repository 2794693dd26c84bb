"""Block-wise exact Hessian of the Lagrangian of a multiple-shooting NLP.

The Lagrangian ``sigma f + lambda^T g`` of :class:`~shooting.transcription.MultipleShooting`
is a sum of pieces that each depend on a few variables: per shooting interval its end
state, Lagrange integral and step constraints (functions of the interval's z = [x0 | u0 |
u1 | p | h | t0]), per node constraint its kernel (functions of [x | u | p | t]), plus the
objective's division by the total duration and the proximal term. Its Hessian is
therefore the sum of small dense blocks on each piece's variables, the same blocks as the
Jacobian's.

Each interval block is the forward finite difference of the piece's *exact* gradient
along each of its inputs, with all intervals of a phase perturbed at once (every interval
gets its own perturbed copy of its inputs, so the shared control nodes and parameters do
not mix): N (1 + nz') interval gradients per phase and Hessian, nz' the inputs that are
neither fixed variables nor the start time of an autonomous system. With fixed steps the
gradients come from the integrator's discrete adjoint (:func:`interval_gradients`: one
plain integration and one backward sweep per copy); adaptive schemes take them from the
forward sensitivities (nz columns per copy: on the default monoped problem's last stage
that route took 290 ms per Hessian, the adjoint 139 ms, measured). Node
kernels, cheap, use central differences of their exact Jacobians: the constraint
kernels and the objective's terminal (Mayer) terms alike (:class:`~shooting.ocp.TerminalCost`,
weighted by ``sigma * sign * weight``; the minimum-time term is linear and adds nothing;
``sense="maximize"`` flips the sign of every objective block, not the proximal term's).
The derivatives of the time grid (h_k = T_i (tau_k+1 - tau_k),
t0_k = start + T_i tau_k) are linear maps applied afterwards. Second derivatives come out to
~1e-7 relative; Ipopt's Newton steps need no more.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING, Any

import numpy as np

from shooting._hessian_core import interval_hessians_core, node_hessians_core
from shooting.contract import kernel_address, null_kernel
from shooting.integrate import integrate_intervals, phase_grids, resolve_scheme
from shooting.nlp import EvaluationError
from shooting.ocp import row_bound

if TYPE_CHECKING:
    from shooting.layout import PhaseLayout
    from shooting.transcription import MultipleShooting


class BlockHessian:
    """Lower-triangular COO Hessian of the Lagrangian of ``nlp`` (module docstring)."""

    def __init__(self, nlp: MultipleShooting, relative_step: float = 1e-7) -> None:
        self.nlp = nlp
        self.step = relative_step
        self._node_items = self._collect_node_items()
        blocks: list[tuple[np.ndarray, np.ndarray]] = []
        for lay in nlp.layouts:
            blocks.append(_tri_pairs(lay.interval_cols))
        for item in self._node_items:
            blocks.append(_tri_pairs(item["cols"]))
        n = nlp.n
        extra_r, extra_c = [np.arange(n)], [np.arange(n)]        # diagonal (proximal)
        if nlp.ocp.per_duration:
            for t in nlp.tcols:
                extra_r.append(np.full(t + 1, t))
                extra_c.append(np.arange(t + 1))
        rows = np.concatenate([b[0].ravel() for b in blocks] + extra_r)
        cols = np.concatenate([b[1].ravel() for b in blocks] + extra_c)
        key = rows.astype(np.int64) * n + cols
        uniq, inverse = np.unique(key, return_inverse=True)
        self.rows = (uniq // n).astype(np.int64)
        self.cols = (uniq % n).astype(np.int64)
        self.nnz = uniq.shape[0]
        sizes = [b[0].size for b in blocks]
        offs = np.concatenate([[0], np.cumsum(sizes)])
        self._block_index = [inverse[offs[j]:offs[j + 1]] for j in range(len(blocks))]
        self._tri_local = [_tri_mask(lay.interval_cols.shape[1]) for lay in nlp.layouts] + \
            [_tri_mask(it["cols"].shape[1]) for it in self._node_items]
        self._extra_index = inverse[offs[-1]:]
        self._diag = self._extra_index[:n]
        self._tpos = []
        pos = n
        for t in nlp.tcols:
            self._tpos.append(self._extra_index[pos:pos + t + 1])
            pos += t + 1
        self.stats = {"evaluations": 0, "integrations": 0}
        self._compiled = [_CompiledPhase(nlp, lay) if lay.steps is not None else None
                          for lay in nlp.layouts]
        self._threads: ThreadPoolExecutor | None = None

    def structure(self) -> tuple[np.ndarray, np.ndarray]:
        return self.rows, self.cols

    # -- node constraints ------------------------------------------------------------------
    def _collect_node_items(self) -> list[dict[str, Any]]:
        """Every kernel evaluated at nodes: its layout, nodes, rows, multiplier rows, sign."""
        nlp = self.nlp
        items: list[dict[str, Any]] = []
        for lay in nlp.layouts:
            N = lay.N
            for c, nodes, blk_n, _ in lay.path_blocks:
                if blk_n is not None:
                    items.append(dict(lay=lay, kernel=c.kernel, n_out=c.n_out, rows=c.rows,
                                      nodes=nodes, mult=blk_n.rows, sign=1.0,
                                      cols=lay.node_cols[nodes]))
            if lay.switching is not None:
                items.append(dict(lay=lay, kernel=lay.phase.guard.kernel, n_out=1, rows=(0,),
                                  nodes=np.array([N]), mult=lay.switching.rows, sign=1.0,
                                  cols=lay.node_cols[[N]]))
            if lay.index + 1 < nlp.nph and lay.phase.jump is not None:
                nxt = nlp.layouts[lay.index + 1]
                items.append(dict(lay=lay, kernel=lay.phase.jump.kernel, n_out=nxt.nx,
                                  rows=tuple(range(nxt.nx)), nodes=np.array([N]),
                                  mult=lay.linkage.rows, sign=-1.0, cols=lay.node_cols[[N]]))
        for pc, lay, node, blk in nlp.point_blocks:
            items.append(dict(lay=lay, kernel=pc.kernel, n_out=pc.n_out, rows=pc.rows,
                              nodes=np.array([node]), mult=blk.rows, sign=1.0,
                              cols=lay.node_cols[[node]]))
        # terminal costs: weighted by the objective factor, not by a multiplier (mult None)
        for tc, lay, node in nlp.terminal_items:
            items.append(dict(lay=lay, kernel=tc.kernel, n_out=1, rows=(0,),
                              nodes=np.array([node]), mult=None, sign=tc.weight,
                              cols=lay.node_cols[[node]]))
        for item in items:
            item.update(self._node_item_data(item))
        return items

    def _node_item_data(self, item: dict[str, Any]) -> dict[str, Any]:
        """What a node item's Hessian needs of w and the scales, fixed with the layout:
        the columns of w its points [x | u] read, its finite-difference steps, its time
        coefficients and the output rows its multipliers weight."""
        nlp = self.nlp
        lay: PhaseLayout = item["lay"]
        nodes = item["nodes"]
        nx, nu, npar = lay.nx, nlp.nu, nlp.np
        ucols = nlp.uoff + lay.gidx[nodes][:, None] * nu + np.arange(nu)[None, :]
        d = self._deltas(lay)
        delta = np.ascontiguousarray(np.concatenate([
            d[:nx + nu], d[nx + 2 * nu:nx + 2 * nu + npar],
            [nlp.ocp.duration_scale * self.step]]))
        return {"xucols": np.hstack([lay.xcols[nodes], ucols]), "delta": delta,
                "coef": lay.node_tcoef[nodes], "out_rows": list(item["rows"])}

    # -- values ----------------------------------------------------------------------------
    def values(self, w: np.ndarray, lam: np.ndarray, sigma: float) -> np.ndarray:
        """The Hessian of ``sigma f + lam^T g`` at w, in the order of :meth:`structure`."""
        nlp = self.nlp
        ev = nlp.evaluate(w, True)
        self.stats["evaluations"] += 1
        H = np.zeros(self.nnz)
        T = w[nlp.tcols]
        total = float(T.sum())
        wgt = nlp.ocp.objective_weight
        proximal_sigma = sigma
        if not nlp.ocp.lagrange_only:
            sigma = nlp.ocp.sign * sigma        # the objective's factor, sign * J
        omega = sigma * wgt / total if nlp.ocp.per_duration else sigma * wgt
        # block by block: one bincount over all blocks sums a shared entry in another
        # order, and that rounding alone sent the default problem's start 1 on another
        # path through limits10 (500 iterations instead of 86)
        parts = [self._interval_blocks(lay, w, lam, omega) for lay in nlp.layouts]
        parts += [self._node_blocks(item, w, lam, sigma) for item in self._node_items]
        for part, mask, index in zip(parts, self._tri_local, self._block_index, strict=True):
            H += np.bincount(index, weights=part[:, mask[0], mask[1]].ravel(),
                             minlength=self.nnz)
        if nlp.ocp.per_duration:
            a = ev.grad_lagrange
            c1 = sigma * wgt / total**2
            c2 = 2.0 * sigma * wgt * ev.lagrange / total**3
            for i, t in enumerate(nlp.tcols):
                vals = -c1 * a[:t + 1].copy()
                vals[nlp.tcols[:i + 1]] -= c1 * a[t]
                vals[nlp.tcols[:i + 1]] += c2
                np.add.at(H, self._tpos[i], vals)
        if nlp._proximal is not None:
            H[self._diag] += proximal_sigma * nlp._proximal[1]
        if not np.all(np.isfinite(H)):
            raise EvaluationError("non-finite Hessian")
        return H

    def _deltas(self, lay: PhaseLayout) -> np.ndarray:
        """Finite-difference step per z column, in units of the variables' scales."""
        nlp = self.nlp
        nx, nu = lay.nx, nlp.nu
        sc = np.concatenate([
            row_bound(lay.phase.state_scale, nx, "state_scale"),
            np.tile(row_bound(nlp.ocp.control_scale, nu, "control_scale"), 2),
            row_bound(nlp.ocp.parameter_scale, nlp.np, "parameter_scale"),
            [nlp.ocp.duration_scale / lay.N, nlp.ocp.duration_scale]])
        return self.step * sc

    def _active_z(self, lay: PhaseLayout) -> np.ndarray:
        """The z columns worth differencing: not a fixed variable (Ipopt ignores their
        Hessian rows), not t0 of an autonomous system (its derivatives are zero)."""
        nlp = self.nlp
        nx, nu, npar = lay.nx, nlp.nu, nlp.np
        fixed = nlp.lower == nlp.upper
        keep = np.ones(nx + 2 * nu + npar + 2, dtype=bool)
        keep[nx + 2 * nu:nx + 2 * nu + npar] = ~fixed[nlp.pcols]
        keep[-2] = not fixed[nlp.tcols[lay.index]]
        keep[-1] = not (lay.system.autonomous or bool(fixed[nlp.tcols[:lay.index + 1]].all()))
        return np.flatnonzero(keep)

    def interval_inputs(self, lay: PhaseLayout, w: np.ndarray) -> np.ndarray:
        """Every interval's z = [x0 | u0 | u1 | p | h | t0] at w (N, nz)."""
        nlp = self.nlp
        N, nu = lay.N, nlp.nu
        S = w[lay.xcols]
        U = w[nlp.uoff:nlp.uoff + nlp.n_controls * nu].reshape(-1, nu)[lay.gidx]
        T = w[nlp.tcols]
        H, T0 = lay.interval_times(T, np.concatenate([[0.0], np.cumsum(T)[:-1]]))
        return np.hstack([S[:-1], U[:-1], U[1:], np.tile(w[nlp.pcols], (N, 1)), H[:, None],
                          T0[:, None]])

    def _interval_blocks(self, lay: PhaseLayout, w: np.ndarray, lam: np.ndarray,
                         omega: float, route: str = "compiled") -> np.ndarray:
        """Hessian blocks (N, L, L) of the intervals' part of the Lagrangian on their NLP
        columns: matching rows, step constraints, the Lagrange integrand (weight omega).
        ``route``: the compiled core where the steps are fixed, or ``"forward"``: finite
        differences of the gradients from the forward sensitivities (any scheme; the
        reference the compiled blocks are tested against)."""
        Z = self.interval_inputs(lay, w)
        delta = self._deltas(lay)
        active = self._active_z(lay)
        compiled = self._compiled[lay.index]
        if compiled is not None and route == "compiled":
            Hz = compiled.blocks(Z, lam, omega, active, delta, self._pool())
        else:
            Hz = self._forward_blocks(lay, Z, lam, omega, active, delta)
        return _map_time(Hz, lay.interval_tcoef)

    def _pool(self) -> ThreadPoolExecutor | None:
        """The threads of ``ShootingOptions.threads`` (None: one, this one)."""
        threads = self.nlp.options.threads
        if threads <= 1:
            return None
        if self._threads is None:
            self._threads = ThreadPoolExecutor(threads, thread_name_prefix="hessian")
        return self._threads

    def _forward_blocks(self, lay: PhaseLayout, Z: np.ndarray, lam: np.ndarray,
                        omega: float, active: np.ndarray, delta: np.ndarray) -> np.ndarray:
        N, nz = Z.shape
        na = active.size
        # copies: the base point, then (interval k, active column c) -> Z[k] + delta_c e_c
        Zc = np.repeat(Z[:, None, :], na + 1, axis=1)                     # (N, na + 1, nz)
        Zc[:, 1 + np.arange(na), active] += delta[active]
        Zc = Zc.reshape(-1, nz)
        copies = na + 1
        G = self._gradients_forward(lay, Zc, lam, omega, copies).reshape(N, copies, nz)
        Hz = np.zeros((N, nz, nz))
        Hz[:, active, :] = (G[:, 1:, :] - G[:, :1, :]) / delta[active][None, :, None]
        # symmetric: a skipped (fixed or inert) direction keeps the row its partner wrote
        return np.where(np.isin(np.arange(nz), active)[None, :, None] &
                        np.isin(np.arange(nz), active)[None, None, :],
                        0.5 * (Hz + np.transpose(Hz, (0, 2, 1))),
                        Hz + np.transpose(Hz, (0, 2, 1)))

    def _integrate(self, lay: PhaseLayout, Zc: np.ndarray, copies: int,
                   sensitivities: bool, step_sensitivities: bool) -> Any:
        nlp = self.nlp
        opt = nlp.options
        nx, nu, npar = lay.nx, nlp.nu, nlp.np
        i_u0, i_u1, i_p = nx, nx + nu, nx + 2 * nu
        r = integrate_intervals(lay.system, Zc[:, :nx], Zc[:, i_u0:i_u1], Zc[:, i_u1:i_p],
                                Zc[:, i_p:i_p + npar], Zc[:, -2], Zc[:, -1], method=opt.method,
                                n_steps=None if lay.steps is None else
                                np.repeat(lay.steps, copies), rtol=opt.rtol, atol=opt.atol,
                                max_steps=opt.max_steps, sensitivities=sensitivities,
                                step_sensitivities=step_sensitivities)
        self.stats["integrations"] += 1
        if not r.success:
            raise EvaluationError(f"Hessian of phase {lay.phase.name}: {r.message}")
        return r

    def _gradients_forward(self, lay: PhaseLayout, Zc: np.ndarray, lam: np.ndarray,
                           omega: float, copies: int) -> np.ndarray:
        """The intervals' Lagrangian gradient (M, nz) at every copy, from the forward
        sensitivities (nz columns per copy; any scheme, adaptive ones included)."""
        nlp = self.nlp
        N, nx, nu, npar = lay.N, lay.nx, nlp.nu, nlp.np
        i_u0, i_u1, i_p = nx, nx + nu, nx + 2 * nu
        steps = [(c, blk_s) for c, _, _, blk_s in lay.path_blocks if blk_s is not None]
        r = self._integrate(lay, Zc, copies, True, bool(steps))
        lam_m = np.repeat(lam[lay.matching.rows].reshape(N, nx), copies, axis=0)  # (M, nx)
        G = np.einsum("mx,mxz->mz", lam_m, r.jac)
        if lay.system.nquad:
            G += omega * r.jac_q[:, 0, :]
        which = np.repeat(np.arange(N), copies)
        for c, blk_s in steps:
            _, R = nlp.step_values(lay, c, r, Zc[:, i_u0:i_u1], Zc[:, i_u1:i_p],
                                   np.ascontiguousarray(Zc[:, i_p:i_p + npar]), True,
                                   intervals=which)
            rows, _, pos = lay.samples.flat(which)
            lam_s = lam[blk_s.rows].reshape(-1, c.m)[pos]              # (K', m)
            _add_rows(G, rows, np.einsum("km,kmz->kz", lam_s, R))
        return G

    def _node_blocks(self, item: dict[str, Any], w: np.ndarray, lam: np.ndarray,
                     sigma: float = 1.0) -> np.ndarray:
        """Hessian blocks (n, L, L) of a node kernel's part of the Lagrangian (a terminal
        cost's, ``mult`` None, weighted by the objective factor ``sigma``)."""
        nlp = self.nlp
        lay: PhaseLayout = item["lay"]
        nodes = item["nodes"]
        nx, nu, npar = lay.nx, nlp.nu, nlp.np
        ncol = nx + nu + npar + 1
        n = nodes.size
        T = w[nlp.tcols]
        t = lay.node_times(T[lay.index], float(T[:lay.index].sum()), nodes)
        Y = np.empty((n, ncol))
        Y[:, :nx + nu] = w[item["xucols"]]
        Y[:, nx + nu:ncol - 1] = w[nlp.pcols]
        Y[:, -1] = t
        m = len(item["rows"])
        lam_i = item["sign"] * (lam[item["mult"]].reshape(n, m) if item["mult"] is not None
                                else np.full((n, m), sigma))
        W = np.zeros((n, item["n_out"]))
        W[:, item["out_rows"]] = lam_i
        Hy = np.empty((n, ncol, ncol))
        node_hessians_core(nlp._address(item["kernel"]), Y, lay.system.data, W,
                           item["delta"], nx, nu, Hy)
        # t = start + tau T_i: its row/column spread over the durations (node_tcoef)
        coef = item["coef"]                                                 # (n, i + 1)
        k = ncol - 1
        out = np.empty((n, k + coef.shape[1], k + coef.shape[1]))
        out[:, :k, :k] = Hy[:, :k, :k]
        out[:, :k, k:] = Hy[:, :k, k:] * coef[:, None, :]
        out[:, k:, :k] = np.transpose(out[:, :k, k:], (0, 2, 1))
        out[:, k:, k:] = Hy[:, k:, k:] * coef[:, :, None] * coef[:, None, :]
        return out


class _CompiledPhase:
    """The fixed data of one phase's compiled interval blocks
    (:func:`shooting._hessian_core.interval_hessians_core`): kernel addresses, step grids,
    and the step-constraint items with, per constraint, where its multipliers go."""

    def __init__(self, nlp: MultipleShooting, lay: PhaseLayout) -> None:
        opt = nlp.options
        self.lay = lay
        self.threads = max(1, int(opt.threads))
        sys_ = lay.system
        self.kernels = np.array([kernel_address(sys_.rhs),
                                 kernel_address(sys_.quad or null_kernel)], dtype=np.int64)
        self.tab = resolve_scheme(opt.method, 1, None).tab
        self.grid_flat, self.grid_ptr, _ = phase_grids(resolve_scheme(opt.method, 1, None),
                                                        lay.steps, None, lay.N, 0)
        steps = [(c, blk_s) for c, _, _, blk_s in lay.path_blocks if blk_s is not None]
        kernels: list = []
        for c, _ in steps:
            if not any(c.kernel is k for k in kernels):
                kernels.append(c.kernel)
        self.ckern = np.array([kernel_address(k) for k in kernels] or [0], dtype=np.int64)
        nout = [next(c.n_out for c, _ in steps if c.kernel is k) for k in kernels]
        self.cnout = np.array(nout or [1], dtype=np.int64)
        self.mo = int(max(nout, default=1))
        sm = lay.samples
        keys: dict[tuple[int, int, int], int] = {}
        per_constraint = []
        for c, blk_s in steps:
            kid = next(j for j, k in enumerate(kernels) if k is c.kernel)
            item = np.array([keys.setdefault((int(i), int(k), kid), len(keys))
                             for i, k in zip(sm.interval.tolist(), sm.step.tolist(),
                                             strict=True)], dtype=np.int64)
            per_constraint.append((blk_s.rows, (item[:, None] * self.mo +
                                                np.asarray(c.rows)[None, :]).ravel()))
        order = sorted(keys, key=lambda key: (key[0], key[1], key[2]))
        remap = np.empty(max(len(keys), 1), dtype=np.int64)
        for new, key in enumerate(order):
            remap[keys[key]] = new
        self.per_constraint = [(rows, remap[t // self.mo] * self.mo + t % self.mo)
                               for rows, t in per_constraint]
        items = np.array(order, dtype=np.int64).reshape(-1, 3)
        self.samp_step = np.ascontiguousarray(items[:, 1])
        self.samp_kern = np.ascontiguousarray(items[:, 2])
        self.samp_ptr = np.searchsorted(items[:, 0], np.arange(lay.N + 1)).astype(np.int64)
        self.n_items = items.shape[0]

    def blocks(self, Z: np.ndarray, lam: np.ndarray, omega: float, active: np.ndarray,
               delta: np.ndarray, pool: ThreadPoolExecutor | None = None) -> np.ndarray:
        """Hz (N, nz, nz) of every interval at Z (N, nz); with a ``pool``, its threads
        share the intervals (the core runs without the GIL), split by integration steps."""
        lay = self.lay
        N, nz = Z.shape
        w = np.zeros(max(self.n_items, 1) * self.mo)
        for rows, target in self.per_constraint:
            w += np.bincount(target, weights=lam[rows], minlength=w.size)
        w_q = np.zeros(lay.system.nquad)
        if w_q.size:
            w_q[0] = omega
        Hz = np.empty((N, nz, nz))
        tab = self.tab
        args = (self.kernels, self.ckern, self.cnout, tab.A, tab.B, tab.C, self.grid_flat,
                self.grid_ptr, np.ascontiguousarray(Z), lay.system.data,
                np.ascontiguousarray(lam[lay.matching.rows].reshape(N, lay.nx)), w_q,
                self.samp_ptr, self.samp_step, self.samp_kern, w.reshape(-1, self.mo),
                active.astype(np.int64), np.ascontiguousarray(delta), lay.system.nu)
        if pool is None or N < 2:
            interval_hessians_core(*args, 0, N, Hz)
            return Hz
        cuts = self.cuts(self.threads)
        jobs = [pool.submit(interval_hessians_core, *args, int(a), int(b), Hz)
                for a, b in zip(cuts[:-1], cuts[1:], strict=True) if b > a]
        for job in jobs:
            job.result()
        return Hz

    def cuts(self, parts: int) -> np.ndarray:
        """Interval indices that cut the phase into ``parts`` runs of about equal steps."""
        cum = np.concatenate([[0], np.cumsum(self.lay.steps)])
        return np.searchsorted(cum, cum[-1] * np.arange(parts + 1) / parts)


def _add_rows(out: np.ndarray, rows: np.ndarray, vals: np.ndarray) -> None:
    """``out[rows[k]] += vals[k]`` for rows in ascending runs (as :meth:`Samples.flat`
    gives them), faster than np.add.at's general path."""
    if rows.size == 0:
        return
    start = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])
    out[rows[start]] += np.add.reduceat(vals, start, axis=0)


def _map_time(Hz: np.ndarray, tcoef: np.ndarray) -> np.ndarray:
    """A^T Hz A with A = diag(I, C_k): z's (h, t0) rows/columns onto the durations."""
    n, nz, _ = Hz.shape
    k = nz - 2
    L = k + tcoef.shape[2]
    out = np.empty((n, L, L))
    out[:, :k, :k] = Hz[:, :k, :k]
    out[:, :k, k:] = np.einsum("nab,nbj->naj", Hz[:, :k, k:], tcoef)
    out[:, k:, :k] = np.transpose(out[:, :k, k:], (0, 2, 1))
    out[:, k:, k:] = np.einsum("nbi,nbc,ncj->nij", tcoef, Hz[:, k:, k:], tcoef)
    return out


def _tri_mask(L: int) -> tuple[np.ndarray, np.ndarray]:
    return np.tril_indices(L)


def _tri_pairs(item_cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower-triangle (row >= col) NLP index pairs of each item's local block."""
    a, b = _tri_mask(item_cols.shape[1])
    ra, rb = item_cols[:, a], item_cols[:, b]
    return np.maximum(ra, rb), np.minimum(ra, rb)


__all__ = ["BlockHessian"]

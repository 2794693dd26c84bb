"""An optimum converged in its shooting grid, and how far its objective is from the
continuous-time one.

A solved NLP is certified for its integration, not for its grid: continuous
piecewise-linear controls on fixed nodes cannot switch between nodes, and arcs of active
bounds whose ends fall between nodes are resolved only to the interval's length. The
objective then sits above the continuous-time optimum by an amount nothing in the NLP
reports (on the monoped, up to several percent on the starting grid).

:func:`refine` resolves it in rounds: mark the intervals that need nodes
(:func:`shooting.regrid.regrid`: switches, bound arcs, path-constraint activity, smooth
curvature), split them, carry the solution onto the new grid primal *and* dual
(:func:`shooting.transfer.onto_grid`, so a round takes tens of iterations and stays on
the coarse optimum's branch), re-solve, and measure the objective. The sequence of
measured values ``v_0, v_1, ...`` converges geometrically while the marking resolves the
same features ever finer (each trisection of a switch's ramp cuts its cost by about
three), so the distance of the last value from the limit is estimated as the geometric
tail of the last change (:func:`error_estimate`)::

    |v_k - v_inf| ~ |v_k - v_(k-1)| r / (1 - r),

with r the larger of the last two observed ratios of successive changes (a single change:
r = 1/2, the tail equal to the change), held in ``ratio``. A change below ``ratio[0]`` of
the one before is trusted only when the change before it was as small (:func:`settled`):
one round that split none of the intervals carrying the error (a stance with no marked
feature, say) also changes the value little, and the estimate then reads a sequence that
has not converged as one that has (seen on the monoped: an estimate of 1.1e-4 where three
more rounds went 1.1e-3 lower). Such a stop asks for one more round. The rounds stop when
the estimate is within ``tolerance`` (relative) and settled, not on a certificate: each
round's optimum is certified by the caller's ``measure``, and a round that fails (no convergence, no
certificate, or another branch: a phase duration or a phase's start state jumps by more
than ``branch_tolerance``) ends the refinement with the round before it kept and says why.
One exception: a round that lands on another branch *below* the kept optimum (the finer
grid resolved a motion the coarse one could not) is a better optimum of the problem, not
a failure. The sequence restarts there (``branch_restarts`` times at most): the values
of the old branch are dropped from the estimate, which is made from the new branch's
rounds alone, and the record marks the round (``restart``) and says so in its reason.

The estimate is a model of the sequence, so it is checked where the optimum is known
(tests: a minimum-time bang-bang problem, the hypersensitive problem, the
brachistochrone) and against re-solves on uniformly doubled grids (benchmarks and a
test on a coarse monoped stride): the doubled grid's optimum must not lie below
``v (1 - error)``.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from shooting.certificate import CertificateOptions, certify
from shooting.condensing import transcribe
from shooting.guess import Guess
from shooting.layout import ShootingOptions
from shooting.ocp import Ocp
from shooting.regrid import RegridOptions, on_grids, refined_steps, regrid, split_grid
from shooting.result import Result
from shooting.solve import OcpResult, SolverOptions, solve
from shooting.transcription import MultipleShooting
from shooting.transfer import onto_grid


@dataclass(frozen=True)
class RefinementOptions:
    """When :func:`refine` stops, and how it marks (module docstring).

    ``tolerance``: the relative distance of the objective from its continuous-time value
    to reach (None: one uniform bisection, for the estimate alone); ``max_rounds``;
    ``max_intervals`` over all phases (None: no limit); ``regrid``: the marking;
    ``branch_tolerance``: the change of a phase duration (relative) or of a phase's start
    state (in state scales) that says a round went to another optimum; ``ratio``: the
    bounds of the observed contraction r; ``floor``: the errors are relative to
    ``max(|v|, floor)`` (an objective near zero); ``resolution``: the least error ever
    estimated (relative), the accuracy of a solve that no refinement can go below;
    ``require_certificate``: a round whose optimum the certificate rejects ends the
    refinement (False: its value still counts, for an estimate alone);
    ``branch_restarts``: how many times a round on a lower branch may restart the
    sequence there (0: any branch change ends the refinement); ``confirm``: a stop is
    confirmed by one more round on the kept grid with every interval bisected, the
    marking deciding where the adaptive rounds look and the bisection looking everywhere:
    the error becomes the larger of the estimate and the bisection's gain, and where that
    misses the tolerance the rounds go on from the bisected grid, a new sequence."""

    tolerance: float | None = 1e-3
    max_rounds: int = 6
    max_intervals: int | None = None
    regrid: RegridOptions = field(default_factory=RegridOptions)
    branch_tolerance: float = 0.25
    ratio: tuple[float, float] = (0.2, 0.8)
    floor: float = 0.0
    resolution: float = 1e-9
    require_certificate: bool = True
    branch_restarts: int = 1
    confirm: bool = False


def _changes(values: Sequence[float]) -> list[float]:
    v = [float(x) for x in values]
    return [abs(a - b) for a, b in zip(v[:-1], v[1:], strict=True)]


def settled(values: Sequence[float], ratio: tuple[float, float] = (0.2, 0.8)) -> bool:
    """May :func:`error_estimate` of ``values`` be trusted for a stop? Not when the last
    change is below ``ratio[0]`` of the one before while that one was not below
    ``ratio[0]`` of its own predecessor (or had none): a single sharp drop is as likely a
    round that missed the error's intervals as a fast contraction (module docstring)."""
    d = _changes(values)
    lo = ratio[0]

    def sharp(j: int) -> bool:                  # the change j fell below lo of change j-1
        return d[j] < lo * d[j - 1]

    return len(d) < 2 or not sharp(len(d) - 1) or (len(d) >= 3 and sharp(len(d) - 2))


def error_estimate(values: Sequence[float], ratio: tuple[float, float] = (0.2, 0.8),
                   floor: float = 0.0, resolution: float = 0.0) -> float:
    """The relative distance of ``values[-1]`` from the limit of the sequence of refined
    optima (module docstring), at least ``resolution``; inf with fewer than two values."""
    v = [float(x) for x in values]
    if len(v) < 2 or not all(math.isfinite(x) for x in v):
        return math.inf
    d = _changes(v)
    lo, hi = ratio
    rs = [d[j] / d[j - 1] if d[j - 1] > 0.0 else hi for j in range(max(1, len(d) - 2),
                                                                    len(d))]
    r = 0.5 if len(d) == 1 else min(max(max(rs), lo), hi)
    return max(d[-1] * r / (1.0 - r) / max(abs(v[-1]), floor, 1e-300), resolution)


@dataclass
class Discretization:
    """What :func:`refine` did: ``rounds`` (per round: ``intervals``, ``value``,
    ``success``, ``certified``, ``iterations``, ``seconds``, ``split``, ``reasons``,
    ``error``, ``accepted``), the kept round's ``error`` estimate (relative; inf without
    one), whether it met the tolerance (``converged``) and ``reason`` (why it stopped);
    ``history``: the values of an earlier refinement this one went on from (coarser grids
    of the same sequence, the start's own value not among them); ``confirmation``: how
    its stop was confirmed (``RefinementOptions.confirm``): "bisected grid", or "beyond
    max_intervals" where the bisected grid would have exceeded the limit (the stop stands
    on the adaptive rounds alone); None: not asked for, or not reached."""

    rounds: list[dict[str, Any]]
    error: float
    converged: bool
    reason: str
    kept: int = 0
    history: list[float] = field(default_factory=list)
    confirmation: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"rounds": self.rounds, "error": None if not math.isfinite(self.error) else
                float(self.error), "converged": bool(self.converged), "reason": self.reason,
                "kept": int(self.kept), "history": [float(v) for v in self.history],
                "confirmation": self.confirmation}


def sequence(record: dict[str, Any]) -> list[float]:
    """The values the estimate of a refinement record (:meth:`Discretization.to_dict`)
    is made from: its history and its accepted rounds since the last restart, but a
    stop's confirming bisection (it bounds the error from below, it is no term of the
    sequence). A record whose rounds' values are missing gives the values it has."""
    values = [float(v) for v in record.get("history") or []]
    for rd in record.get("rounds") or []:
        if not rd.get("accepted") or rd.get("value") is None:
            continue
        if rd.get("restart"):
            values = []
        elif rd.get("confirm"):      # a stop's confirmation: a floor of the bar, no term
            continue
        values.append(float(rd["value"]))
    return values


def converged(record: dict[str, Any] | None, tolerance: float,
              ratio: tuple[float, float] = (0.2, 0.8), confirm: bool = False) -> bool:
    """Does a refinement record meet ``tolerance`` with a settled estimate (read again
    from its values, so a record written under an older stopping rule is judged by this
    one), and, with ``confirm``, was its stop confirmed (:class:`Discretization`)?"""
    if not record or record.get("error") is None:
        return False
    return float(record["error"]) <= tolerance and settled(sequence(record), ratio) and \
        (record.get("confirmation") is not None or not confirm)


Build = Callable[[list[np.ndarray], tuple[Any, ...]], MultipleShooting]
Resolve = Callable[[MultipleShooting, Guess], tuple[MultipleShooting, OcpResult]]
Measure = Callable[[MultipleShooting, OcpResult], tuple[float, Any]]


def _total(nlp: MultipleShooting) -> int:
    return int(sum(lay.N for lay in nlp.layouts))


def _branch_change(nlp: MultipleShooting, a: Guess, b: Guess) -> float:
    """How far the motion moved from a to b: the largest change of a phase duration
    (relative to ``max(|T|, duration scale)``) or of a state at a phase's start (in
    units of the state scale). Parameters are left out: a parameter on a flat direction
    (a spring offset with no spring) moves freely without another motion."""
    scale = 1.0 / nlp.x_scaling
    free = nlp.lower < nlp.upper
    out = 0.0
    keep = free[nlp.tcols]
    if np.any(keep):
        den = np.maximum(np.abs(a.durations), scale[nlp.tcols])
        out = float(np.max(np.abs(b.durations - a.durations)[keep] / den[keep]))
    for i, lay in enumerate(nlp.layouts):
        sc = scale[lay.xcols[0]]
        out = max(out, float(np.max(np.abs(b.states[i][0] - a.states[i][0]) / sc)))
    return out


def refine(nlp: MultipleShooting, result: OcpResult, build: Build, resolve: Resolve,
           measure: Measure, options: RefinementOptions | None = None,
           value: float | None = None, certificate: Any = None,
           history: Sequence[float] = ()
           ) -> tuple[MultipleShooting, OcpResult, Any, Discretization]:
    """Refine the grid of ``result`` (a solution of ``nlp``) until the estimated distance
    of its objective from the continuous-time value meets the tolerance (module
    docstring). ``build(grids, n_steps)`` makes the NLP of the same problem on other grids
    (per phase the node times in normalized time, and step counts); ``resolve(nlp,
    guess)`` solves it warm (it may return another NLP, e.g. on more steps);
    ``measure(nlp, result)`` gives the value to converge and a certificate (an object
    with ``success`` and ``simulation``, or None). ``value``/``certificate``: the measure
    of ``result`` when the caller has it. ``history``: the values of the refinement that
    made ``result``'s grid (its rounds before the last; ``result`` re-solves the last),
    to go on with that sequence rather than start one.

    Returns the kept round's NLP, result and certificate, and the record."""
    opt = options or RefinementOptions()
    if value is None:
        value, certificate = measure(nlp, result)
    rounds: list[dict[str, Any]] = [_round(nlp, result, value, certificate, 0.0, None,
                                           None, True)]
    # a starting optimum without a measure (its certificate failed) starts no sequence
    history = [float(v) for v in history] if math.isfinite(value) else []
    values = [*history, value] if math.isfinite(value) else []
    kept = (nlp, result, certificate)
    reason = "no refinement asked"
    uniform = opt.tolerance is None
    restarts: list[str] = []
    confirmation = None
    bar = math.nan               # a confirmed stop's error: the estimate or the bisection's gain
    for _ in range(opt.max_rounds if not uniform else 1):
        err = error_estimate(values, opt.ratio, opt.floor, opt.resolution)
        confirming = False       # this round is the stop's confirming bisection
        if not uniform and err <= opt.tolerance and settled(values, opt.ratio):
            reason = f"the estimated error {err:.2g} is within the tolerance {opt.tolerance:g}"
            if not opt.confirm:
                break
            confirming = True
        cur_nlp, cur_res, cur_cert = kept
        sim = getattr(cur_cert, "simulation", None)
        marked = None if uniform or confirming else \
            regrid(cur_nlp, cur_res.solution, opt.regrid, sim)
        if marked is None or marked.n_split == 0:
            # nothing marked (or only the estimate wanted, or a stop to confirm): a
            # uniform bisection measures
            grids = bisected(cur_nlp)
            split = sum(lay.N for lay in cur_nlp.layouts)
            reasons = {"confirm": 1} if confirming else {"uniform": 1}
        else:
            grids, split, reasons = marked.grids, marked.n_split, marked.reasons
        if opt.max_intervals is not None and \
                sum(g.shape[0] - 1 for g in grids) > opt.max_intervals:
            if confirming:
                confirmation = "beyond max_intervals"
                reason += (f", not confirmed: the bisected grid would exceed max_intervals "
                           f"= {opt.max_intervals}")
            else:
                reason = f"the next grid would exceed max_intervals = {opt.max_intervals}"
            break
        t0 = time.perf_counter()
        new_nlp, new_res = resolve_on(cur_nlp, cur_res, grids, build, resolve)
        new_value, new_cert = measure(new_nlp, new_res) if new_res.success else \
            (math.nan, None)
        certified = new_res.success and (new_cert is None or bool(new_cert.success) or
                                         not opt.require_certificate)
        jump = _branch_change(new_nlp, cur_res.solution, new_res.solution) \
            if new_res.success else math.inf
        rec = _round(new_nlp, new_res, new_value, new_cert, time.perf_counter() - t0, split,
                     reasons, False)
        rounds.append(rec)
        if not certified:
            reason = (f"round {len(rounds) - 1} failed ({new_res.status_name}, certified: "
                      f"{certified}); the round before it is kept")
            break
        if jump > opt.branch_tolerance:
            lower = bool(values) and new_value < values[-1]
            if uniform or not lower or len(restarts) >= opt.branch_restarts:
                reason = (f"round {len(rounds) - 1} moved a phase duration or start state "
                          f"by {jump:.2g} of its scale (another optimum"
                          f"{', lower' if lower else ''}); the round before it is kept")
                break
            # a lower optimum of the finer grid: the sequence starts again from it
            restarts.append(f"round {len(rounds) - 1} moved to another optimum "
                            f"{100.0 * (1.0 - new_value / values[-1]):.2g} % lower (by "
                            f"{jump:.2g} of a scale): the estimate is from its rounds on")
            rec["restart"] = True
            values, history = [], []
        rec["accepted"] = True
        kept = (new_nlp, new_res, new_cert)
        if confirming and not rec.get("restart"):
            # the bisected grid may gain what the marking's rounds never looked for: the
            # stop's error is the larger of the estimate and that gain (the kept optimum is
            # the bisected grid's, between the stopped one and the limit)
            rec["confirm"] = True
            gain = (values[-1] - new_value) / max(abs(new_value), opt.floor, 1e-300)
            bar = max(err, gain, opt.resolution)
            rec["error"] = _finite(bar)
            if bar <= opt.tolerance:
                confirmation = "bisected grid"
                reason = (f"the estimated error {bar:.2g} is within the tolerance "
                          f"{opt.tolerance:g}, confirmed by a bisected grid (gain {gain:.2g})")
                break
            # it gained more: the sequence before it was wrong, a new one starts here
            rec["restart"] = True
            values, history = [new_value], []
            continue
        values.append(new_value)
        rec["error"] = _finite(error_estimate(values, opt.ratio, opt.floor, opt.resolution))
        if uniform:
            reason = "one uniform bisection, for the estimate"
    else:
        if not uniform:
            err = error_estimate(values, opt.ratio, opt.floor, opt.resolution)
            ok = settled(values, opt.ratio)
            reason = (f"the estimated error {err:.2g} is within the tolerance "
                      f"{opt.tolerance:g}" if err <= opt.tolerance and ok else
                      f"{opt.max_rounds} rounds done" + (
                          "" if ok else f" (the last change fell below {opt.ratio[0]:g} of "
                          "the one before, unconfirmed by a further round)"))
            if err <= opt.tolerance and ok and opt.confirm:
                reason += f"; no round left to confirm it ({opt.max_rounds} rounds done)"
    error = bar if confirmation == "bisected grid" else \
        error_estimate(values, opt.ratio, opt.floor, opt.resolution)
    done = opt.tolerance is not None and error <= opt.tolerance and \
        settled(values, opt.ratio) and (confirmation is not None or not opt.confirm)
    reason = "; ".join([*restarts, reason])
    record = Discretization(rounds, error, done, reason,
                            kept=max(j for j, r in enumerate(rounds) if r["accepted"]),
                            history=history, confirmation=confirmation)
    return (*kept, record)


def bisected(nlp: MultipleShooting) -> list[np.ndarray]:
    """The grids of ``nlp`` with every interval of every phase bisected."""
    return [split_grid(lay.taus, np.arange(lay.N), 2) for lay in nlp.layouts]


def resolve_on(nlp: MultipleShooting, result: OcpResult, grids: list[np.ndarray],
               build: Build, resolve: Resolve) -> tuple[MultipleShooting, OcpResult]:
    """``result`` (a solution of ``nlp``) carried onto ``grids`` (per phase, the node
    times in normalized time; each interval's steps carried over) and solved there warm:
    one round of :func:`refine`, with its callbacks."""
    steps = tuple(None if lay.steps is None else
                  tuple(int(n) for n in refined_steps(lay.taus, lay.steps, g))
                  for lay, g in zip(nlp.layouts, grids, strict=True))
    new = build(grids, steps)
    return resolve(new, onto_grid(nlp, result.solution, new))


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _round(nlp: MultipleShooting, result: OcpResult, value: float, certificate: Any,
           seconds: float, split: int | None, reasons: dict[str, int] | None,
           accepted: bool) -> dict[str, Any]:
    return {"intervals": [int(lay.N) for lay in nlp.layouts], "value": _finite(value),
            "success": bool(result.success),
            "certified": bool(result.success and (certificate is None or
                                                  bool(getattr(certificate, "success",
                                                               True)))),
            "iterations": int(result.iterations), "seconds": float(seconds),
            "split": split, "reasons": reasons, "error": None, "accepted": accepted}


def with_steps(options: ShootingOptions, n_steps: tuple[Any, ...]) -> ShootingOptions:
    """``options`` on the step counts a refined grid carries over (None for every phase:
    error-controlled, the options as they are)."""
    if all(n is None for n in n_steps):
        return options
    return replace(options, n_steps=tuple(n for n in n_steps))


class DiscretizationWarning(UserWarning):
    """An optimum whose estimated distance from the continuous-time optimum exceeds the
    tolerance asked for: the grid, not the problem, decides its objective."""


def solve_refined(ocp: Ocp, guess: Guess, options: ShootingOptions | None = None,
                  solver: SolverOptions | None = None,
                  certificate: CertificateOptions | None = None, rounds: int = 0,
                  regrid_options: RegridOptions | None = None,
                  tolerance: float | None = 1e-3, estimate: bool = True,
                  confirm: bool = False, **certify_args: Any) -> tuple[OcpResult, Result]:
    """Transcribe, solve and certify ``ocp`` from ``guess``; then either refine its grid
    (``rounds`` > 0: :func:`refine` with ``tolerance``, relative to ``max(|J|, 1)``) or,
    with ``estimate``, re-solve once on the uniformly bisected grid, warm, to estimate
    how far the objective is from its continuous-time value (the result keeps its own
    grid). ``result.discretization_error`` is that estimate (None where none was made);
    an estimate above ``tolerance`` raises a :class:`DiscretizationWarning`.
    ``result.rounds`` and ``result.refinement`` record the re-solves (the
    :class:`Discretization` record); ``confirm``: a refinement's stop confirmed on the
    bisected grid (:class:`RefinementOptions`)."""
    opt = options or ShootingOptions()
    nlp = transcribe(ocp, opt)
    res = solve(nlp, guess, solver)
    cert = certify(nlp, res.solution, certificate, **certify_args)
    res["discretization_error"] = None
    if (not rounds and not estimate) or not res.success:
        return res, cert
    if rounds and opt.transcription != "lifted":
        raise ValueError("refining the shooting grid needs the lifted transcription (the "
                         f"condensed one assumes uniform intervals), got {opt.transcription!r}")
    # the bisected grid's NLP is lifted either way (the same optimum; a condensed NLP's
    # multipliers do not carry over, so that estimate starts from the primal alone)
    lifted = replace(opt, transcription="lifted")

    def build(grids: list[np.ndarray], steps: tuple[Any, ...]) -> MultipleShooting:
        return transcribe(on_grids(ocp, grids), with_steps(lifted, steps))

    def resolve(problem: MultipleShooting, start: Guess) -> tuple[MultipleShooting,
                                                                   OcpResult]:
        warm = solver or SolverOptions()
        if start.multipliers is not None and start.multipliers.mu is not None:
            # the same optimum on a finer grid: the barrier goes on from where it ended
            warm = replace(warm, warm_start_mu=start.multipliers.mu)
        return problem, solve(problem, start, warm)

    def measure(problem: MultipleShooting, r: OcpResult) -> tuple[float, Result]:
        return float(r.objective), certify(problem, r.solution, certificate, **certify_args)

    ropt = RefinementOptions(tolerance=tolerance if rounds else None,
                             max_rounds=max(rounds, 1),
                             regrid=regrid_options or RegridOptions(), floor=1.0,
                             require_certificate=bool(rounds), confirm=confirm)
    _, refined, refined_cert, record = refine(nlp.lifted, res, build, resolve, measure, ropt,
                                              float(res.objective), cert)
    if rounds:
        res, cert, error = refined, refined_cert, record.error
    else:
        # the coarse optimum's own distance: its change to the bisected grid's, over 1 - r
        values = [rd["value"] for rd in record.rounds if rd["accepted"]]
        error = math.inf if len(values) < 2 else \
            2.0 * abs(values[0] - values[1]) / max(abs(values[0]), 1.0)
    res["rounds"] = record.rounds
    res["refinement"] = record.reason
    res["discretization_error"] = _finite(error)
    if tolerance is not None and not error <= tolerance:
        warnings.warn(f"the objective {res.objective:.6g} is estimated to lie {error:.2g} "
                      f"(relative) from its continuous-time value, more than the tolerance "
                      f"{tolerance:g}: refine the grid (refine_intervals) or give more "
                      "intervals", DiscretizationWarning, stacklevel=3)
    return res, cert


__all__ = ["Discretization", "DiscretizationWarning", "RefinementOptions", "bisected",
           "converged", "error_estimate", "refine", "resolve_on", "sequence", "settled",
           "solve_refined", "with_steps"]

"""The paper's claims (docs/model.md section 5, the paper's section III) against one or
several studies.

``monoped-opt compare DIR [DIR ...]``: the first folder is the base study, the others its
variants (``study.variants``, sibling folders ``DIR-NAME``). For each claim C1-C7 the
table gives the paper's figure, ours in every folder and a verdict; a variant that
changes exactly one fixed parameter theta (``model.parameters.NAME``) also gets, for each
COT gap, the first-order prediction from the base study's sensitivities (result.json
``sensitivities``: dCOT*/dtheta, the exact COT's where present) beside its re-solved
value, so the table says which parameter moves which gap and whether the linear
prediction holds. Missing data reads "-" (no certified optimum) or "n/a" (no
sensitivities, or a variant that is not one parameter).

Verdicts (stated in the rendered section too):

* a gap ``a vs b`` = COT_a / COT_b - 1 at one speed: **yes** when it has the paper's sign
  and lies within half the paper's figure of it (a paper figure of 0, "roughly the same":
  within 5 %), **sign** when only the sign agrees, **tie** when it is within 0.1 % (no
  sign: the two layouts reach the same optimum) or within its error bar (both COTs'
  estimated distances from the continuous-time optimum, ``discretization_error``: the
  grid cannot tell the sign), **no** otherwise;
* "optimal over most speeds": the configuration has the lowest certified COT at more
  than half the speeds where any configuration is certified (one alone counts: the
  paper's Fig. 2 shows PEA/SEA alone at the top speeds; a speed where the runner-up is
  within the two error bars is a tie, no configuration's);
  C6's "nearly the same": the median absolute gap over the high speeds within 5 %;
* the reach (C4): **yes** when PEA/SEA's highest certified speed is 1.825, no other
  configuration's is as high, and each other configuration the paper names reaches
  within one grid step (0.1) of the paper's speed; **partly** when only the first two
  hold; **no** otherwise; "-" for a study that did not run PEA/SEA with that cost. C3's
  and C5's gaps are also read at the chain's own highest certified speed, where the
  paper took them ("the last solution found"), since a longer reach moves that point;
* the losses: damping is the largest of damping, negative motor work and collision at
  most positive-work points, and the collision's median share is below 20 %.

:func:`gap_figure` draws the gaps against the variants (a numeric axis when every variant
moves the same parameter), with the base study's tangents where sensitivities exist.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from monoped.commit import Unsettled, check_settled, replace_file
from monoped.config import Config, ConfigError, config_to_dict
from monoped.figures import CONFIG_ORDER, COST_LABEL, save_figure
from monoped.parameters import FixedParameters
from monoped.readers import read_motion, read_resolved, read_result, read_text, sensitivity
from monoped.studyfolder import StudyFolder
from monoped.studyindex import read_index

PMW, EL, PEW = "positive_motor_work", "electrical_losses", "positive_electrical_work"
SECTION = "## Claims"
LOW_SPEED = 0.625           # C6 "low velocities": below this
HIGH_SPEED = 1.225          # C6 "high velocities": from this
SAME = 5.0                  # a paper figure of 0 % ("roughly the same"): within this, %
TIE = 0.1                   # a gap within this (%) has no sign: two layouts at one optimum
COLLISION_SMALL = 0.2       # C7: the collision's median share of the losses below this


def _number(text: Any) -> float:
    try:
        return float(text) if text not in (None, "") else math.nan
    except (TypeError, ValueError):
        return math.nan


def _flatten(data: Any, prefix: str = "") -> dict[str, Any]:
    if not isinstance(data, dict):
        return {prefix: data}
    out: dict[str, Any] = {}
    for key, value in data.items():
        out.update(_flatten(value, f"{prefix}.{key}" if prefix else str(key)))
    return out


MODEL_DEFAULTS = _flatten({"model": config_to_dict(Config())["model"]})


@dataclass
class Study:
    """One study folder: its certified COTs, resolved model settings and point files."""

    folder: Path
    label: str
    rows: dict[tuple[str, str, float], dict[str, str]] = field(default_factory=dict)
    model: dict[str, Any] = field(default_factory=dict)    # flattened resolved model.*
    # the point files that could not be read (their error), left out of what is shown
    unsound: dict[Path, str] = field(default_factory=dict)

    @classmethod
    def read(cls, folder: Path, base: Path | None = None) -> Study:
        """The study of ``folder`` (its index and resolved config checked: a damaged one
        is a `ConfigError`)."""
        folder = Path(folder)
        label = folder.name
        if base is not None and folder.name.startswith(base.name + "-"):
            label = folder.name[len(base.name) + 1:]
        rows = {(r["configuration"], r["cost"], round(_number(r["velocity"]), 9)): r
                for r in read_index(folder)}
        model: dict[str, Any] = {}
        resolved = StudyFolder(folder).resolved_config
        if resolved.exists():
            model = _flatten({"model": read_resolved(resolved)["model"]})
        return cls(folder, label, rows, model)

    def cot(self, conf: str, cost: str, v: float) -> float:
        row = self.rows.get((conf, cost, round(v, 9)))
        return _number(row["cot"]) if row and row.get("certified") == "1" else math.nan

    def error(self, conf: str, cost: str, v: float) -> float:
        """The COT's estimated relative distance from the continuous-time optimum
        (index.csv ``discretization_error``); nan where the study has no estimate."""
        row = self.rows.get((conf, cost, round(v, 9)))
        return _number(row.get("discretization_error")) if row and \
            row.get("certified") == "1" else math.nan

    def speeds(self, cost: str) -> list[float]:
        return sorted({v for (_, k, v) in self.rows if k == cost})

    def ran(self, conf: str, cost: str) -> bool:
        """Does the study have this configuration and cost at all (certified or not)?"""
        return any(c == conf and k == cost for (c, k, _) in self.rows)

    def reach(self, conf: str, cost: str) -> float:
        vs = [v for v in self.speeds(cost) if not math.isnan(self.cot(conf, cost, v))]
        return max(vs) if vs else math.nan

    def settings(self) -> dict[str, Any]:
        """The model settings that differ from docs/model.md's (configuration keys aside)."""
        skip = ("model.hip", "model.leg")
        return {k: v for k, v in self.model.items()
                if k not in skip and MODEL_DEFAULTS.get(k) != v and v != {}}

    def parameter(self, name: str) -> float:
        return float(self.model.get(f"model.parameters.{name}",
                                    getattr(FixedParameters(), name)))

    def sensitivity(self, conf: str, cost: str, v: float, name: str) -> float:
        """dCOT*/d(name) at a point (the exact COT's if given), nan when not stored or
        when the point's files cannot be read (named in ``unsound``)."""
        point = StudyFolder(self.folder).point(conf, cost, v)
        for path, read in ((point.result, read_result), (point.motion, read_motion)):
            if not path.exists() or path in self.unsound:
                continue
            try:
                check_settled(point.path)
                value = sensitivity(read(path, (conf, cost, v)), name)
            except (ConfigError, Unsettled) as err:
                self.unsound[path] = str(err)
                continue
            if not math.isnan(value):
                return value
        return math.nan


def one_parameter(base: Study, variant: Study) -> tuple[str, float] | None:
    """(name, change) when the variant differs from the base in one fixed parameter only."""
    mine, theirs = base.settings(), variant.settings()
    keys = {k for k in set(mine) | set(theirs) if mine.get(k) != theirs.get(k)}
    if len(keys) != 1:
        return None
    (key,) = keys
    if not key.startswith("model.parameters."):
        return None
    name = key.removeprefix("model.parameters.")
    return name, variant.parameter(name) - base.parameter(name)


# -- the claims -------------------------------------------------------------------------


@dataclass(frozen=True)
class Gap:
    """COT_a / COT_b - 1 at one speed and cost, in %."""

    cost: str
    v: float
    a: str
    b: str

    def value(self, s: Study) -> float:
        return 100.0 * (s.cot(self.a, self.cost, self.v) / s.cot(self.b, self.cost, self.v) - 1)

    def error(self, s: Study) -> float:
        """The gap's error bar (%): both COTs' discretization errors, to first order
        (1 + gap) (e_a + e_b); nan where either has no estimate."""
        ea = s.error(self.a, self.cost, self.v)
        eb = s.error(self.b, self.cost, self.v)
        return 100.0 * (1.0 + self.value(s) / 100.0) * (ea + eb)

    def predicted(self, base: Study, name: str, change: float) -> float:
        cot = []
        for conf in (self.a, self.b):
            c0 = base.cot(conf, self.cost, self.v)
            cot.append(c0 + base.sensitivity(conf, self.cost, self.v, name) * change)
        return 100.0 * (cot[0] / cot[1] - 1)

    def label(self) -> str:
        return f"{self.a} vs {self.b}, {COST_LABEL[self.cost]}, v = {self.v:g}"


def gap_verdict(ours: float, paper: float, sign_only: bool = False,
                error: float = math.nan) -> str:
    """yes / sign / no (module docstring); ``sign_only``: the paper gives the sign alone;
    ``error``: the gap's error bar (%), within which it has no sign (a tie)."""
    if math.isnan(ours):
        return "-"
    if paper == 0.0:
        return "yes" if abs(ours) <= SAME else "no"
    if abs(ours) < TIE or abs(ours) <= error:
        return "tie"
    if math.copysign(1.0, ours) != math.copysign(1.0, paper):
        return "no"
    return "yes" if sign_only or abs(ours - paper) <= 0.5 * abs(paper) else "sign"


def _percent(x: float, error: float = math.nan) -> str:
    if math.isnan(x):
        return "-"
    return f"{x:+.1f} %" if math.isnan(error) else f"{x:+.1f} % ± {error:.2f}"


@dataclass(frozen=True)
class Claim:
    """One row: ``measure(study) -> (shown value, verdict)``; ``gap`` for predictions."""

    key: str
    statement: str
    paper: str
    measure: Callable[[Study], tuple[str, str]]
    gap: Gap | None = None


def _gap_claim(key: str, gap: Gap, paper: float, paper_text: str | None = None,
               sign_only: bool = False) -> Claim:
    def measure(s: Study) -> tuple[str, str]:
        ours, err = gap.value(s), gap.error(s)
        return _percent(ours, err), gap_verdict(ours, paper, sign_only, err)
    return Claim(key, gap.label(), paper_text or f"{paper:+.2f} %", measure, gap)


def _optimal(conf: str, cost: str, speeds: Callable[[float], bool] = lambda v: True
             ) -> Callable[[Study], tuple[str, str]]:
    def measure(s: Study) -> tuple[str, str]:
        wins: dict[str, int] = {}
        for v in (v for v in s.speeds(cost) if speeds(v)):
            vals = {c: s.cot(c, cost, v) for c in CONFIG_ORDER}
            vals = {c: x for c, x in vals.items() if not math.isnan(x)}
            if vals:
                best = min(vals, key=vals.__getitem__)
                # a speed where the runner-up lies within the two COTs' error bars is a tie
                rest = [c for c in vals if c != best]
                if rest:
                    second = min(rest, key=vals.__getitem__)
                    bar = _nan0(s.error(best, cost, v)) + _nan0(s.error(second, cost, v))
                    if vals[second] - vals[best] <= bar * vals[best]:
                        best = "tie"
                wins[best] = wins.get(best, 0) + 1
        total = sum(wins.values())
        if not total:
            return "-", "-"
        others = ", ".join(f"{c} {n}" for c, n in sorted(wins.items(), key=lambda i: -i[1])
                           if c != conf)
        text = f"{wins.get(conf, 0)}/{total} speeds" + (f" ({others})" if others else "")
        return text, "yes" if 2 * wins.get(conf, 0) > total else "no"
    return measure


# C4: each configuration's highest certified speed in the paper, per cost
PAPER_REACH = {PMW: {"PEA/SEA": 1.825, "PEA/PEA": 1.525, "SEA/SEA": 1.425},
               EL: {"PEA/SEA": 1.825, "SEA/SEA": 1.425, "PEA/PEA": 0.825}}
REACH_STEP = 0.1 + 1e-9     # a reach "as the paper's": within one step of the speed grid


def _reach(cost: str) -> Callable[[Study], tuple[str, str]]:
    """C4 (module docstring): the configurations the study ran, highest reach first."""
    def measure(s: Study) -> tuple[str, str]:
        ran = [c for c in CONFIG_ORDER if s.ran(c, cost)]
        if "PEA/SEA" not in ran:
            return "-", "-"
        reach = {c: s.reach(c, cost) for c in ran}
        shown = ", ".join(f"{c} {'-' if math.isnan(r) else f'{r:g}'}"
                          for c, r in sorted(reach.items(), key=lambda i: -_nan_low(i[1])))
        top = reach["PEA/SEA"]
        if not (top == 1.825 and all(not r >= top for c, r in reach.items()
                                     if c != "PEA/SEA")):
            return shown, "no"
        named = {c: r for c, r in PAPER_REACH[cost].items() if c in reach and c != "PEA/SEA"}
        same = all(abs(_nan_low(reach[c]) - r) <= REACH_STEP for c, r in named.items())
        return shown, "yes" if same else "partly"
    return measure


def _nan0(x: float) -> float:
    return 0.0 if math.isnan(x) else x


def _nan_low(x: float) -> float:
    return -math.inf if math.isnan(x) else x


def _near_same(a: str, b: str, cost: str) -> Callable[[Study], tuple[str, str]]:
    def measure(s: Study) -> tuple[str, str]:
        gaps = [abs(Gap(cost, v, a, b).value(s)) for v in s.speeds(cost) if v >= HIGH_SPEED]
        gaps = [g for g in gaps if not math.isnan(g)]
        if not gaps:
            return "-", "-"
        med = statistics.median(gaps)
        return f"median abs. gap {med:.1f} % ({len(gaps)} speeds)", \
            "yes" if med <= SAME else "no"
    return measure


def _losses(s: Study) -> tuple[str, str]:
    shares, largest = [], 0
    for row in s.rows.values():
        if row.get("cost") != PMW or row.get("certified") != "1":
            continue
        parts = [_number(row.get(k)) for k in ("damping_hip", "damping_leg",
                                                "negative_work_hip", "negative_work_leg",
                                                "collision")]
        if any(math.isnan(x) for x in parts) or sum(parts) <= 0:
            continue
        damping, negative, collision = parts[0] + parts[1], parts[2] + parts[3], parts[4]
        total = sum(parts)
        shares.append((damping / total, negative / total, collision / total))
        largest += damping >= max(negative, collision)
    if not shares:
        return "-", "-"
    med = [statistics.median(x[i] for x in shares) for i in range(3)]
    text = (f"damping {100 * med[0]:.0f} %, negative work {100 * med[1]:.0f} %, collision "
            f"{100 * med[2]:.0f} % (medians); damping largest at {largest}/{len(shares)}")
    ok = 2 * largest > len(shares) and med[2] < COLLISION_SMALL
    return text, "yes" if ok else "no"


def _gap_at_reach(a: str, b: str, cost: str, paper: float
                  ) -> Callable[[Study], tuple[str, str]]:
    """The gap a vs b at a's highest certified speed: the paper's C3 and C5 figures are
    taken at "the last solution found" for a, where a chain runs into its limits."""
    def measure(s: Study) -> tuple[str, str]:
        top = s.reach(a, cost)
        gap = Gap(cost, top, a, b)
        ours = gap.value(s) if not math.isnan(top) else math.nan
        if math.isnan(ours):
            return "-", "-"
        err = gap.error(s)
        return f"{_percent(ours, err)} at {top:g}", gap_verdict(ours, paper, error=err)
    return measure


def _cot(conf: str, cost: str, v: float, paper: float) -> Callable[[Study], tuple[str, str]]:
    def measure(s: Study) -> tuple[str, str]:
        ours = s.cot(conf, cost, v)
        if math.isnan(ours):
            return "-", "-"
        return f"{ours:.4g}", gap_verdict(100 * (ours / paper - 1), 0.0)
    return measure


CLAIMS: tuple[Claim, ...] = (
    Claim("C1", "PEA/SEA optimal, positive motor work, over most speeds",
          "most speeds (Fig. 2a)", _optimal("PEA/SEA", PMW)),
    _gap_claim("C1", Gap(PMW, 0.625, "SEA/SEA", "PEA/SEA"), 1.0, "above 0 (Fig. 2a)", True),
    _gap_claim("C1", Gap(PMW, 0.925, "SEA/SEA", "PEA/SEA"), 1.0, "above 0 (Fig. 2a)", True),
    Claim("C2", "PEA/SEA COT, positive motor work, v = 1.025", "0.197",
          _cot("PEA/SEA", PMW, 1.025, 0.197)),
    _gap_claim("C2", Gap(PMW, 1.025, "SEA/SEA", "PEA/SEA"), 0.0, "roughly 0 (both 0.197)"),
    _gap_claim("C2", Gap(PMW, 1.025, "SEA/PEA", "PEA/SEA"), 13.86),
    _gap_claim("C2", Gap(PMW, 1.025, "PEA/PEA", "PEA/SEA"), 31.68),
    _gap_claim("C3", Gap(PMW, 1.425, "SEA/SEA", "PEA/SEA"), 38.72),
    Claim("C3", f"SEA/SEA vs PEA/SEA, {COST_LABEL[PMW]}, at SEA/SEA's highest certified speed",
          "+38.72 % at 1.425 (its last)", _gap_at_reach("SEA/SEA", "PEA/SEA", PMW, 38.72)),
    Claim("C4", f"highest certified speed, {COST_LABEL[PMW]}",
          "PEA/SEA 1.825, PEA/PEA 1.525, SEA/SEA 1.425", _reach(PMW)),
    Claim("C4", f"highest certified speed, {COST_LABEL[EL]}",
          "PEA/SEA 1.825, SEA/SEA 1.425, PEA/PEA 0.825", _reach(EL)),
    Claim("C5", "PEA/SEA optimal, electrical losses, over most speeds", "most speeds (Fig. 2b)",
          _optimal("PEA/SEA", EL)),
    _gap_claim("C5", Gap(EL, 0.825, "PEA/PEA", "PEA/SEA"), 153.0, "+153 %"),
    Claim("C5", f"PEA/PEA vs PEA/SEA, {COST_LABEL[EL]}, at PEA/PEA's highest certified speed",
          "+153 % at 0.825 (its last)", _gap_at_reach("PEA/PEA", "PEA/SEA", EL, 153.0)),
    Claim("C6", f"SEA/PEA optimal, positive electrical work, v < {LOW_SPEED:g}",
          "at low speeds (Fig. 2c)", _optimal("SEA/PEA", PEW, lambda v: v < LOW_SPEED)),
    Claim("C6", f"SEA/SEA vs PEA/SEA, positive electrical work, v >= {HIGH_SPEED:g}",
          "nearly the same", _near_same("SEA/SEA", "PEA/SEA", PEW)),
    Claim("C7", "losses of the positive-work optima: mostly damping, collisions small",
          "damping primarily, collisions small (Fig. 3)", _losses),
)


# -- the table --------------------------------------------------------------------------


def study_label(folder: Path) -> str:
    """Whose results a study's figures show: the folder and, for a variant, the model
    settings that differ from docs/model.md's (from its config.resolved.json)."""
    return f"ours: {Path(folder).name} ({describe_settings(Study.read(folder).settings())})"


def describe_settings(settings: dict[str, Any], code: bool = False) -> str:
    """A study's model settings that differ from docs/model.md's, in words."""
    if not settings:
        return "the model of docs/model.md"
    q = "`" if code else ""
    return ", ".join(f"{q}{k.removeprefix('model.')}: {v}{q}"
                     for k, v in sorted(settings.items()))


def _describe(settings: dict[str, Any]) -> str:
    return describe_settings(settings, code=True)


BASE_LABEL = "ours (base)"
# the base study's verdicts, grouped for the lead of the section: what is not reproduced
# first, then what is in part, then what is
LEAD = (("Not reproduced", ("no",)), ("In part", ("sign", "partly", "tie")),
        ("Reproduced", ("yes",)))


def _lead(base: Study) -> list[str]:
    """The section's lead: the base study's claims grouped by verdict, what is not
    reproduced first."""
    rows = [(claim, *claim.measure(base)) for claim in CLAIMS]
    lines = []
    for title, verdicts in LEAD:
        hits = [f"{c.key} ({c.statement}: {shown}, **{v}**)" for c, shown, v in rows
                if v in verdicts]
        if hits:
            lines.append(f"* **{title}** in the base study: " + "; ".join(hits) + ".")
    missing = [c.key for c, _, v in rows if v == "-"]
    if missing:
        lines.append("* Without data in the base study: " + ", ".join(dict.fromkeys(missing))
                     + ".")
    return lines


def claims_table(folders: Sequence[Path], studies: Sequence[Study] | None = None) -> str:
    """The claims section (Markdown, starting with ``## Claims``) for these studies: the
    lead (:func:`_lead`), the studies' settings, then one row per claim (``studies``:
    them read already, :func:`read_studies`)."""
    studies = list(studies) if studies is not None else read_studies(folders)
    base, variants = studies[0], studies[1:]
    moved = {v.label: one_parameter(base, v) for v in variants}
    names = " ".join(f"{Path(f)}" for f in folders)

    def label(s: Study) -> str:
        return BASE_LABEL if s is base else s.label

    lines = [SECTION, "",
             f"Generated by `monoped-opt compare {names}` (monoped/claims.py): each claim "
             "of the paper (docs/model.md section 5) in each study. A gap a vs b is COT_a / "
             "COT_b - 1 at one speed, certified optima only; **yes**: the paper's sign and "
             "within half its figure (a figure of 0: within 5 %), **sign**: the sign only, "
             f"**tie**: within {TIE:g} % (no sign), **no**: neither. \"Most speeds\": lowest "
             "certified COT at more than half of the speeds where any configuration is "
             "certified. The reach: **yes** when PEA/SEA alone reaches 1.825 and the "
             "other configurations reach the paper's speeds within 0.1, **partly** when "
             "only PEA/SEA's does. \"-\": no certified optimum, or a configuration or cost "
             "the study did not run. For a variant of one fixed parameter, *lin.* is the "
             "first-order prediction from the base study's sensitivities dCOT*/dtheta "
             "(n/a: none stored).", "", *_lead(base), "",
             "| study | folder | model settings |", "|---|---|---|"]
    for s in studies:
        lines.append(f"| {label(s)} | `{s.folder}` | {_describe(s.settings())} |")
    lines += ["", "| claim | quantity | the paper | " + " | ".join(label(s) for s in studies)
              + " |",
              "|---|---|---|" + "---|" * len(studies)]
    for claim in CLAIMS:
        cells = []
        for s in studies:
            shown, verdict = claim.measure(s)
            cell = shown if verdict == "-" else f"{shown} **{verdict}**"
            one = moved.get(s.label) if s is not base else None
            if claim.gap is not None and one is not None:
                pred = claim.gap.predicted(base, *one)
                cell += f"; lin. {'n/a' if math.isnan(pred) else _percent(pred)}"
            cells.append(cell)
        lines.append(f"| {claim.key} | {claim.statement} | {claim.paper} | "
                     + " | ".join(cells) + " |")
    return "\n".join(lines)


def update_section(readme: Path, section: str) -> None:
    """Replace the ``## Claims`` section of ``readme`` (up to the next heading of level
    1 or 2) by ``section``, or append it; the rest of the file is kept as it is."""
    text = read_text(readme, "a README (its claims section is replaced)") \
        if readme.exists() else ""
    lines = text.splitlines()
    start = next((i for i, line in enumerate(lines) if line.strip() == SECTION), None)
    if start is None:
        new = text.rstrip("\n") + ("\n\n" if text.strip() else "") + section + "\n"
    else:
        end = next((i for i in range(start + 1, len(lines))
                    if lines[i].startswith(("# ", "## "))), len(lines))
        tail = lines[end:]
        new = "\n".join(lines[:start] + section.splitlines() + ([""] + tail if tail else []))
        new += "\n"
    replace_file(readme, new)


# -- the figure -------------------------------------------------------------------------

# (cost, a, b, speeds): C1 and C3; C5
FIGURE_GAPS = ((PMW, "SEA/SEA", "PEA/SEA", (0.325, 0.625, 1.025, 1.425)),
               (EL, "PEA/PEA", "PEA/SEA", (0.325, 0.625, 0.825, 1.025)))


def variant_groups(base: Study, variants: Sequence[Study]
                   ) -> list[tuple[str | None, list[Study], list[float]]]:
    """The variants grouped for the gap figure: one group per fixed parameter moved alone
    (name, the base and those variants in the parameter's order, their values), then one
    of every other variant with the base (None, studies, 0, 1, 2, ...)."""
    by: dict[str, list[tuple[float, Study]]] = {}
    other: list[Study] = []
    for s in variants:
        moved = one_parameter(base, s)
        if moved is None:
            other.append(s)
        else:
            by.setdefault(moved[0], []).append((base.parameter(moved[0]) + moved[1], s))
    groups: list[tuple[str | None, list[Study], list[float]]] = []
    for name, pts in by.items():
        pts = sorted([(base.parameter(name), base), *pts], key=lambda t: t[0])
        groups.append((name, [s for _, s in pts], [x for x, _ in pts]))
    if other:
        groups.append((None, [base, *other], [float(i) for i in range(len(other) + 1)]))
    return groups


SPEED_COLORS = ("#0072B2", "#E69F00", "#CC79A7", "#000000")   # Okabe and Ito's palette
# the paper's gap figures, in %, per (cost, a, b, v): where a panel marks its target
PAPER_TARGETS = {(PMW, "SEA/SEA", "PEA/SEA", 1.025): 0.0,       # C2, "roughly the same"
                 (PMW, "SEA/SEA", "PEA/SEA", 1.425): 38.72,     # C3
                 (EL, "PEA/PEA", "PEA/SEA", 0.825): 153.0}      # C5


def _style_key() -> list[Any]:
    """The figure's key to its line styles and marks."""
    from matplotlib.lines import Line2D

    grey = "0.3"
    return [Line2D([], [], color=grey, marker="o", label="ours: re-solved (the base "
                   "study, then its variants)"),
            Line2D([], [], color=grey, ls="--", label="ours: first-order prediction from "
                   "the base study's dCOT*/dtheta"),
            Line2D([], [], color=grey, ls=":", marker="o", label="ours: studies of other "
                   "model changes, in order"),
            Line2D([], [], color=grey, ls="none", marker="*", ms=11, mfc="none",
                   label="the paper's gap (its value, dotted across)")]


def gap_figure(folders: Sequence[Path], out: Path,
               studies: Sequence[Study] | None = None) -> list[Path]:
    """``claims_gaps.{png,pdf}`` in ``out``: the gaps a vs b (%) of FIGURE_GAPS at their
    speeds, one row of panels per group of variants (:func:`variant_groups`): against the
    parameter for the variants of one fixed parameter, the base study's first-order
    prediction dashed where sensitivities exist; the studies in order for the others
    (the base labelled as ours). The paper's gap, where it gives one, is a star at the
    panel's right edge with a dotted line across; a key to the styles on top, one to the
    speeds' colours above each column. A panel where no variant of its row has both
    configurations says so in its title. No figure (empty list) without variants."""
    if len(folders) < 2:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = gap_plot(plt, folders, studies)
    paths = save_figure(fig, Path(out), "claims_gaps")
    plt.close(fig)
    return paths


def gap_plot(plt: Any, folders: Sequence[Path], studies: Sequence[Study] | None = None
             ) -> Any:
    """The figure of :func:`gap_figure` (base study first, then its variants)."""
    from matplotlib.lines import Line2D

    studies = list(studies) if studies is not None else read_studies(folders)
    base = studies[0]
    groups = variant_groups(base, studies[1:])
    fig, axes = plt.subplots(len(groups), len(FIGURE_GAPS),
                             figsize=(4.6 * len(FIGURE_GAPS), 3.3 * len(groups) + 1.6),
                             squeeze=False, layout="constrained")
    for r, (row, (name, studies, xs)) in enumerate(zip(axes, groups, strict=True)):
        for ax, (cost, a, b, speeds) in zip(row, FIGURE_GAPS, strict=True):
            shown = False
            right = max(xs) + 0.08 * (max(xs) - min(xs) or 1.0)
            for v, color in zip(speeds, SPEED_COLORS, strict=False):
                gap = Gap(cost, v, a, b)
                ys = [gap.value(s) for s in studies]
                shown |= any(not math.isnan(y) for s, y in zip(studies, ys, strict=True)
                             if s is not base)
                ax.plot(xs, ys, "o-" if name else "o:", color=color)
                if name is not None:
                    span = [min(xs), max(xs)]
                    pred = [gap.predicted(base, name, x - base.parameter(name)) for x in span]
                    if not any(math.isnan(p) for p in pred):
                        ax.plot(span, pred, "--", color=color, lw=0.9)
                target = PAPER_TARGETS.get((cost, a, b, v))
                if target is not None:
                    ax.axhline(target, ls=":", color=color, lw=0.9)
                    ax.plot(right, target, "*", ms=12, mfc="none", mec=color, mew=1.3,
                            clip_on=False)
            ax.axhline(0.0, color="k", lw=0.6)
            title = f"{a} vs {b}, {COST_LABEL[cost]}"
            ax.set_title(title + ("" if shown else "\n(no variant of this row solved both)"),
                         fontsize=9)
            ax.set_ylabel("COT gap [%]")
            if name is not None:
                ax.set_xlabel(f"{name} (ours: base {base.parameter(name):g}, then variants)")
            else:
                labels = ["ours, base study" if s is base else s.label for s in studies]
                ax.set_xticks(xs, labels, rotation=20, ha="right", fontsize=8)
            ax.set_xlim(min(xs) - 0.05 * (right - min(xs)), right + 0.05 * (right - min(xs)))
            ax.grid(alpha=0.3)
            if r == 0:
                ax.legend(handles=[Line2D([], [], color=c, marker="o", label=f"v = {v:g}")
                                   for v, c in zip(speeds, SPEED_COLORS, strict=False)],
                          loc="lower center", bbox_to_anchor=(0.5, 1.12), ncol=len(speeds),
                          fontsize=8, frameon=False)
    fig.legend(handles=_style_key(), loc="outside upper center", ncol=2, fontsize=8)
    return fig


def compare_claims(folders: Sequence[Path]) -> tuple[str, list[Path], list[str]]:
    """The claims section, written into ``<first folder>/README.md`` (only that section
    replaced), and the gap figure beside it; returns (section, written paths, the point
    files left out because they cannot be read, each with its error)."""
    first = Path(folders[0])
    studies = read_studies(folders)
    paths = gap_figure(folders, first, studies)
    section = claims_table(folders, studies)
    if paths:
        section += f"\n\n![COT gaps per study]({paths[0].name})"
    update_section(first / "README.md", section)
    unsound = [err for s in studies for err in s.unsound.values()]
    return section, [first / "README.md", *paths], unsound


def read_studies(folders: Sequence[Path]) -> list[Study]:
    """The base study, then its variants (labelled by their folders' suffixes)."""
    base = Study.read(Path(folders[0]))
    return [base, *(Study.read(Path(f), base.folder) for f in folders[1:])]


__all__ = ["CLAIMS", "Claim", "Gap", "Study", "claims_table", "compare_claims", "gap_figure",
           "gap_plot", "describe_settings", "study_label", "read_studies",
           "gap_verdict", "one_parameter", "update_section", "variant_groups"]

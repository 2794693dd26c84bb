"""The claims table (monoped/claims.py, `monoped-opt compare DIR [DIR ...]`) on small fake
study folders: index.csv rows written here, config.resolved.json with a variant's model
settings, result.json with sensitivities where a test needs them."""

from __future__ import annotations

import csv
import json
import re

import pytest

from monoped import cli
from monoped.claims import (
    CLAIMS,
    Study,
    claims_table,
    gap_figure,
    gap_verdict,
    one_parameter,
    update_section,
    variant_groups,
)
from monoped.config import Config, config_from_dict, config_to_dict
from monoped.study import point_dir
from monoped.studyindex import INDEX_FIELDS

PMW, EL, PEW = "positive_motor_work", "electrical_losses", "positive_electrical_work"
SPEEDS = [0.625, 0.825, 0.925, 1.025, 1.425, 1.825]
# the paper's figures (docs/model.md section 5) as COTs: PEA/SEA 0.197 at 1.025, the
# others by the quoted gaps; PEA/SEA lowest everywhere; PEA/PEA's reach the paper's 1.525
PAPER_LIKE = {
    (PMW, 1.025): {"PEA/SEA": 0.197, "SEA/SEA": 0.197, "SEA/PEA": 0.197 * 1.1386,
                   "PEA/PEA": 0.197 * 1.3168},
    (PMW, 1.525): {"PEA/PEA": 0.3},
    (PMW, 1.425): {"PEA/SEA": 0.25, "SEA/SEA": 0.25 * 1.3872},
    (EL, 0.825): {"PEA/SEA": 0.02, "PEA/PEA": 0.02 * 2.53},
}


def write_study(folder, cots, settings=None, sensitivities=None, errors=None):
    """A study folder: one certified index row per (configuration, cost, v) of ``cots``
    (losses: damping 70 %, negative work 20 %, collision 10 % of the COT), the resolved
    config with ``settings`` (dotted keys) and, per point, result.json sensitivities."""
    folder.mkdir(parents=True)
    with (folder / "index.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, INDEX_FIELDS, extrasaction="ignore")
        writer.writeheader()
        for (conf, cost, v), cot in cots.items():
            writer.writerow({"configuration": conf, "cost": cost, "velocity": v,
                             "status": "Solve_Succeeded", "certified": 1, "cot": cot,
                             "damping_hip": 0.3 * cot, "damping_leg": 0.4 * cot,
                             "negative_work_hip": 0.1 * cot, "negative_work_leg": 0.1 * cot,
                             "collision": 0.1 * cot,
                             "discretization_error": (errors or {}).get((conf, cost, v))})
    raw = config_to_dict(Config())
    for key, value in (settings or {}).items():
        node = raw
        *path, last = key.split(".")
        for part in path:
            node = node[part]
        node[last] = value
    (folder / "config.resolved.json").write_text(json.dumps(raw))
    for (conf, cost, v), sens in (sensitivities or {}).items():
        point = point_dir(folder, conf, cost, v)
        point.mkdir(parents=True)
        hip, leg = conf.split("/")
        (point / "result.json").write_text(json.dumps({
            "configuration": {"hip": hip, "leg": leg}, "cost": cost, "velocity": v,
            "status": "Solve_Succeeded", "certified": True, "cot": cots[(conf, cost, v)],
            "sensitivities": sens}))
    return folder


def paper_like():
    cots = {}
    for (cost, v), row in PAPER_LIKE.items():
        for conf, cot in row.items():
            cots[(conf, cost, v)] = cot
    for cost in (PMW, EL, PEW):      # PEA/SEA alone at the top speed, lowest at the others
        for v in SPEEDS:
            cots.setdefault(("PEA/SEA", cost, v), 0.2)
            if v < 1.825:
                cots.setdefault(("SEA/SEA", cost, v), 0.3)
    return cots


def cells(table, claim_text):
    """The cells of the row whose quantity column is ``claim_text``."""
    for line in table.splitlines():
        parts = [p.strip() for p in line.strip("|").split("|")]
        if len(parts) > 2 and parts[1] == claim_text:
            return parts
    raise AssertionError(f"no row {claim_text!r} in\n{table}")


def test_gap_verdict_sign_and_size():
    """yes: the paper's sign within half its figure; sign: the sign only; tie: within
    0.1 %, no sign; no: neither; a paper figure of 0 wants |gap| <= 5 %; no data: '-'."""
    assert gap_verdict(38.72, 38.72) == "yes"
    assert gap_verdict(20.0, 38.72) == "yes" and gap_verdict(11.0, 38.72) == "sign"
    assert gap_verdict(-15.0, 153.0) == "no" and gap_verdict(0.0, 153.0) == "tie"
    assert gap_verdict(-2.9, 0.0) == "yes" and gap_verdict(7.0, 0.0) == "no"
    assert gap_verdict(0.3, 1.0, sign_only=True) == "yes"
    assert gap_verdict(0.002, 1.0, sign_only=True) == "tie"    # one optimum, two layouts
    assert gap_verdict(-0.05, 38.72) == "tie"
    assert gap_verdict(float("nan"), 1.0) == "-"


def test_the_papers_own_figures_reproduce_the_quoted_gaps(tmp_path):
    """A study holding the paper's quoted COTs reads yes on every gap the paper quotes."""
    table = claims_table([write_study(tmp_path / "paper", paper_like())])
    for claim in CLAIMS:
        if claim.gap is not None:
            row = cells(table, claim.statement)
            assert row[3].endswith("**yes**"), row
    assert cells(table, "SEA/SEA vs PEA/SEA, positive motor work, v = 1.425")[3] \
        .startswith("+38.7 %")
    assert cells(table, "PEA/PEA vs PEA/SEA, electrical losses, v = 0.825")[3] \
        .startswith("+153.0 %")
    # C3 and C5 at the chain's last certified speed, as the paper takes them
    assert cells(table, "SEA/SEA vs PEA/SEA, positive motor work, at SEA/SEA's highest "
                 "certified speed")[3] == "+38.7 % at 1.425 **yes**"
    assert cells(table, "PEA/PEA vs PEA/SEA, electrical losses, at PEA/PEA's highest "
                 "certified speed")[3] == "+153.0 % at 0.825 **yes**"
    assert cells(table, "PEA/SEA optimal, positive motor work, over most speeds")[3] \
        .endswith("**yes**")
    reach = cells(table, "highest certified speed, positive motor work")[3]
    assert reach.startswith("PEA/SEA 1.825") and reach.endswith("**yes**")
    losses = cells(table, "losses of the positive-work optima: mostly damping, collisions "
                          "small")[3]
    assert "damping 70 %" in losses and "collision 10 %" in losses and "**yes**" in losses


def test_a_flipped_ranking_is_not_reproduced(tmp_path):
    """SEA/SEA below PEA/SEA at every speed but the top one: C1 and C3 read no, and the
    missing configurations' gaps read '-'."""
    cots = {(c, PMW, v): (0.18 if c == "SEA/SEA" else 0.2) for c in ("PEA/SEA", "SEA/SEA")
            for v in SPEEDS}
    table = claims_table([write_study(tmp_path / "s", cots)])
    assert cells(table, "PEA/SEA optimal, positive motor work, over most speeds")[3] == \
        "0/6 speeds (SEA/SEA 6) **no**"
    assert cells(table, "SEA/SEA vs PEA/SEA, positive motor work, v = 1.425")[3] == \
        "-10.0 % **no**"
    assert cells(table, "PEA/PEA vs PEA/SEA, electrical losses, v = 0.825")[3] == "-"
    assert cells(table, "SEA/SEA vs PEA/SEA, positive motor work, at SEA/SEA's highest "
                 "certified speed")[3] == "-10.0 % at 1.825 **no**"
    assert cells(table, "PEA/PEA vs PEA/SEA, electrical losses, at PEA/PEA's highest "
                 "certified speed")[3] == "-"


def test_variant_columns_and_first_order_predictions(tmp_path):
    """A variant of one fixed parameter (zeta_alpha 0.2 -> 0.0) gets, beside each re-solved
    gap, COT_a + dCOT_a/dtheta dtheta over COT_b + dCOT_b/dtheta dtheta - 1 from the base
    study's sensitivities (exact ones preferred); a point without them reads n/a; a
    variant of a model choice (damping.hip) gets no prediction."""
    base_cots = paper_like()
    sens = {("SEA/SEA", PMW, 1.425): {"parameters": {"zeta_alpha": 0.9},
                                      "exact": {"parameters": {"zeta_alpha": 0.5}}},
            ("PEA/SEA", PMW, 1.425): {"parameters": {"zeta_alpha": 0.1}}}
    base = write_study(tmp_path / "paper", base_cots, sensitivities=sens)
    flipped = {**base_cots, ("SEA/SEA", PMW, 1.425): 0.2, ("PEA/SEA", PMW, 1.425): 0.22}
    zeta0 = write_study(tmp_path / "paper-zeta0", flipped,
                        {"model.parameters": {"zeta_alpha": 0.0}})
    rotor = write_study(tmp_path / "paper-rotor", flipped, {"model.damping.hip": "rotor_inertia"})
    table = claims_table([base, zeta0, rotor])
    assert "| zeta0 | " in table and "`parameters.zeta_alpha: 0.0`" in table
    assert "`damping.hip: rotor_inertia`" in table
    row = cells(table, "SEA/SEA vs PEA/SEA, positive motor work, v = 1.425")
    a = 0.25 * 1.3872 + 0.5 * -0.2
    b = 0.25 + 0.1 * -0.2
    assert row[4] == f"-9.1 % **no**; lin. {100 * (a / b - 1):+.1f} %"
    assert row[5] == "-9.1 % **no**"
    assert cells(table, "SEA/SEA vs PEA/SEA, positive motor work, v = 1.025")[4] \
        .endswith("lin. n/a")
    assert one_parameter(Study.read(base), Study.read(zeta0, base)) == ("zeta_alpha", -0.2)
    assert one_parameter(Study.read(base), Study.read(rotor, base)) is None


def test_update_section_replaces_only_the_claims_section(tmp_path):
    """Text before and the sections after "## Claims" are kept byte for byte; a second
    update replaces the first; a file without the section gets it appended."""
    readme = tmp_path / "README.md"
    before = "# Study\n\nintro\n"
    after = "## Findings\n\nkept as written\n"
    readme.write_text(before + "\n## Claims\n\nold table\n\n" + after)
    update_section(readme, "## Claims\n\nnew table")
    text = readme.read_text()
    assert text.startswith(before) and text.endswith(after)
    assert "new table" in text and "old table" not in text
    update_section(readme, "## Claims\n\nnewer")
    assert readme.read_text().count("## Claims") == 1 and readme.read_text().endswith(after)
    other = tmp_path / "other.md"
    other.write_text("# Notes\n")
    update_section(other, "## Claims\n\nt")
    assert other.read_text() == "# Notes\n\n## Claims\n\nt\n"


def test_gap_figure_only_with_variants(tmp_path):
    """claims_gaps.png/pdf on a numeric axis for one-parameter variants; none for a lone
    study."""
    base = write_study(tmp_path / "paper", paper_like())
    assert gap_figure([base], base) == []
    v1 = write_study(tmp_path / "paper-z0", paper_like(), {"model.parameters": {"zeta_alpha": 0.0}})
    v2 = write_study(tmp_path / "paper-z1", paper_like(), {"model.parameters": {"zeta_alpha": 0.1}})
    paths = gap_figure([base, v1, v2], base)
    assert [p.name for p in paths] == ["claims_gaps.png", "claims_gaps.pdf"]
    assert all(p.stat().st_size > 1000 for p in paths)


def test_the_gap_figure_keys_its_styles_marks_the_paper_and_calls_the_base_ours(tmp_path):
    """The gap figure: a key to its line styles (re-solved, prediction, other changes,
    the paper's gap), the paper's gaps as stars at their values, the base study's tick
    "ours, base study" (never the folder's name "paper"), and no two texts overlapping
    (a panel's "no variant solved both" is in its title, not across its lines)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from figure_checks import overlapping_texts

    from monoped.claims import PAPER_TARGETS, gap_plot

    base = write_study(tmp_path / "paper", paper_like())
    z0 = write_study(tmp_path / "paper-z0", paper_like(), {"model.parameters": {"zeta_alpha": 0.0}})
    rotor = write_study(tmp_path / "paper-rotor", {("PEA/SEA", PMW, 1.025): 0.2},
                        {"model.damping.hip": "rotor_inertia"})
    fig = gap_plot(plt, [base, z0, rotor])
    try:
        key = [t.get_text() for t in fig.legends[0].get_texts()]
        assert len(key) == 4 and key[0].startswith("ours: re-solved")
        assert "prediction" in key[1] and key[3].startswith("the paper's gap")
        stars = sorted(round(float(line.get_ydata()[0]), 6) for ax in fig.axes
                       for line in ax.get_lines() if line.get_marker() == "*")
        per_row = sorted(PAPER_TARGETS.values())
        assert stars == sorted(per_row * 2)            # two rows of panels
        ticks = [t.get_text() for ax in fig.axes for t in ax.get_xticklabels()]
        assert "ours, base study" in ticks and "paper" not in ticks
        titles = [ax.get_title() for ax in fig.axes]
        assert any("no variant of this row solved both" in t for t in titles)
        assert not any(t.get_text() for ax in fig.axes for t in ax.texts)
        assert overlapping_texts(fig) == []
    finally:
        plt.close(fig)


def test_variants_group_by_the_parameter_they_move(tmp_path):
    """The gap figure's rows: one per fixed parameter moved alone (the base among its
    variants, in the parameter's order), then the other variants with the base."""
    base = write_study(tmp_path / "paper", paper_like())
    z1 = write_study(tmp_path / "paper-z1", paper_like(), {"model.parameters": {"zeta_alpha": 0.1}})
    z0 = write_study(tmp_path / "paper-z0", paper_like(), {"model.parameters": {"zeta_alpha": 0.0}})
    rotor = write_study(tmp_path / "paper-rotor", paper_like(),
                        {"model.damping.hip": "rotor_inertia"})
    both = write_study(tmp_path / "paper-both", paper_like(),
                       {"model.parameters": {"zeta_alpha": 0.0, "zeta_l": 0.4}})
    b = Study.read(base)
    studies = [Study.read(f, base) for f in (z1, rotor, z0, both)]
    groups = variant_groups(b, studies)
    assert [(name, [s.label for s in ss], xs) for name, ss, xs in groups] == [
        ("zeta_alpha", ["z0", "z1", "paper"], [0.0, 0.1, 0.2]),
        (None, ["paper", "rotor", "both"], [0.0, 1.0, 2.0])]
    assert len(gap_figure([base, z1, rotor, z0, both], base)) == 2


def test_compare_command_writes_the_claims_section(tmp_path, capsys):
    """`monoped-opt compare BASE VARIANT` prints the section and writes it into
    BASE/README.md beside what was there; a folder without index.csv is a usage error."""
    base = write_study(tmp_path / "paper", paper_like())
    variant = write_study(tmp_path / "paper-rotor", paper_like(),
                          {"model.damping.hip": "rotor_inertia"})
    (base / "README.md").write_text("# The study\n\n## Findings\n\nours\n")
    assert cli.main(["compare", str(base), str(variant)]) == 0
    out = capsys.readouterr().out
    assert "## Claims" in out and "| rotor |" in out
    text = (base / "README.md").read_text()
    assert text.startswith("# The study\n\n## Findings\n\nours\n")
    assert re.search(r"\| C3 \| SEA/SEA vs PEA/SEA.*\| \+38\.7 % \*\*yes\*\* \|", text)
    assert (base / "claims_gaps.png").exists()
    assert cli.main(["compare", str(base), str(tmp_path / "nothing")]) == cli.EXIT_USAGE


def test_settings_read_back_from_a_resolved_variant_config(tmp_path):
    """The variant settings shown are the model keys its resolved config holds apart from
    MODEL.md's defaults (the configuration keys aside)."""
    config = config_from_dict({"model": {"hip": "SEA", "damping": {"leg": "total_mass"},
                                         "parameters": {"zeta_l": 0.1}}})
    folder = tmp_path / "s"
    write_study(folder, {("PEA/SEA", PMW, 1.025): 0.2})
    (folder / "config.resolved.json").write_text(json.dumps(config_to_dict(config)))
    assert Study.read(folder).settings() == {"model.damping.leg": "total_mass",
                                             "model.parameters.zeta_l": 0.1}


@pytest.mark.parametrize("claim", [c for c in CLAIMS if c.gap is None])
def test_claims_without_data_read_dash(tmp_path, claim):
    """A study with nothing certified for a claim says '-', not a verdict."""
    folder = write_study(tmp_path / "s", {("PEA/PEA", "positive_electrical_work", 1.825): 0.5})
    shown, verdict = claim.measure(Study.read(folder))
    assert verdict == "-"


def test_the_reach_reads_partly_where_a_configuration_stops_early(tmp_path):
    """C4: PEA/SEA alone at 1.825 but PEA/PEA stopping at 1.225 (the paper: 1.525) is
    **partly**, not yes; a variant that never ran the cost reads '-' (not no), and one
    that ran it without PEA/SEA at 1.825 reads no."""
    cots = paper_like()
    del cots[("PEA/PEA", PMW, 1.525)]
    cots[("PEA/PEA", PMW, 1.225)] = 0.3
    base = write_study(tmp_path / "paper", cots)
    short = write_study(tmp_path / "paper-short", {("PEA/SEA", PMW, 1.425): 0.2,
                                                   ("SEA/SEA", PMW, 1.425): 0.3})
    table = claims_table([base, short])
    row = cells(table, "highest certified speed, positive motor work")
    assert row[3] == "PEA/SEA 1.825, SEA/SEA 1.425, PEA/PEA 1.225, SEA/PEA 1.025 **partly**"
    assert row[4].endswith("**no**")
    assert cells(table, "highest certified speed, electrical losses")[4] == "-"


def test_the_section_leads_with_what_is_not_reproduced(tmp_path):
    """The section's lead lists the base study's claims that are not reproduced first,
    then those reproduced in part, then the rest; the base column is labelled ours."""
    cots = {(c, PMW, v): (0.18 if c == "SEA/SEA" else 0.2) for c in ("PEA/SEA", "SEA/SEA")
            for v in SPEEDS}
    table = claims_table([write_study(tmp_path / "paper", cots)])
    lead = [line for line in table.splitlines() if line.startswith("* **")]
    assert lead[0].startswith("* **Not reproduced** in the base study: C1 (")
    assert [line.split("**")[1] for line in lead] == sorted(
        (line.split("**")[1] for line in lead),
        key=["Not reproduced", "In part", "Reproduced"].index)
    assert "| claim | quantity | the paper | ours (base) |" in table


def test_a_gap_within_the_points_error_bars_is_a_tie(tmp_path):
    """Gaps carry error bars (the two COTs' discretization_error, to first order
    (1 + gap) (e_a + e_b)): SEA/PEA 0.4 % above PEA/SEA at 1.025 is a tie when each COT
    is uncertain by 0.3 %, a sign without error bars; the ranking "optimal over most
    speeds" counts a speed whose runner-up is within the bars as a tie, not a win."""
    cots = {("PEA/SEA", PMW, 1.025): 0.2, ("SEA/PEA", PMW, 1.025): 0.2008,
            ("PEA/SEA", PMW, 0.925): 0.19, ("SEA/PEA", PMW, 0.925): 0.25}
    errors = {k: 3e-3 for k in cots}
    write_study(tmp_path / "bars", cots, errors=errors)
    write_study(tmp_path / "none", cots)
    bars, none = Study.read(tmp_path / "bars"), Study.read(tmp_path / "none")
    from monoped.claims import Gap

    gap = Gap(PMW, 1.025, "SEA/PEA", "PEA/SEA")
    assert gap.value(bars) == pytest.approx(0.4)
    assert gap.error(bars) == pytest.approx(100 * 1.004 * 6e-3)
    assert gap_verdict(gap.value(bars), 13.86, error=gap.error(bars)) == "tie"
    assert gap_verdict(gap.value(none), 13.86, error=gap.error(none)) == "sign"
    most = CLAIMS[0].measure
    assert most(bars) == ("1/2 speeds (tie 1)", "no")
    assert most(none) == ("2/2 speeds", "yes")

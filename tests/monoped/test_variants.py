"""Study variants (monoped/variants.py, `study.variants`): one study per named model
choice, each the base config with its dotted keys set, in the sibling folder
<output>-<name>; every key and value validated like the file's."""

from __future__ import annotations

import dataclasses

import pytest

from monoped import cli
from monoped.config import ConfigError, config_from_dict, config_to_dict
from monoped.variants import study_configs, variant_config, variant_output

VARIANTS = {"zeta0": {"model.parameters.zeta_alpha": 0.0},
            "rotor": {"model.damping.hip": "rotor_inertia", "study.costs": ["electrical_losses"]}}


def base(variants=VARIANTS, output="results/paper"):
    return config_from_dict({"study": {"output": output, "variants": variants},
                             "model": {"parameters": {"m3": 0.12}}}, source="s.yaml")


def test_variants_expand_into_sibling_folders_in_order():
    """The base study first (unchanged), then one config per variant, output <out>-<name>."""
    config = base()
    runs = study_configs(config)
    assert [name for name, _ in runs] == [None, "zeta0", "rotor"]
    assert runs[0][1] is config
    outputs = [c.study.output for _, c in runs]
    assert outputs == ["results/paper", "results/paper-zeta0", "results/paper-rotor"]
    assert variant_output("results/paper/", "x") == "results/paper-x"


def test_a_variant_changes_exactly_its_keys():
    """Everything but the variant's keys, its output and its (empty) variants is the base's:
    the base's own overrides (m3) are kept."""
    config = base()
    plain = config_to_dict(config)
    for name, variant in study_configs(config)[1:]:
        got = config_to_dict(variant)
        assert variant.study.variants == {}
        assert got["model"]["parameters"]["m3"] == 0.12
        changed = {(section, key) for section in plain for key in plain[section]
                   if plain[section][key] != got[section][key]}
        expected = {tuple(k.split(".")[:2]) for k in VARIANTS[name]} | {
            ("study", "output"), ("study", "variants"), ("study", "basin_from")}
        assert changed == expected
        # the base study's optima are starts of the variant's basin passes
        assert variant.study.basin_from == ["results/paper"]
    zeta0, rotor = (c for _, c in study_configs(config)[1:])
    assert zeta0.model.parameters == {"m3": 0.12, "zeta_alpha": 0.0}
    assert rotor.model.damping.hip == "rotor_inertia"
    assert rotor.study.costs == ["electrical_losses"]
    own = variant_config(config, "own", {"study.basin_from": []})
    assert own.study.basin_from == []


@pytest.mark.parametrize(("variants", "path"), [
    ({"z": {"model.parameters.zeta_alpha": -1.0}}, "study.variants.z.model.parameters.zeta_alpha"),
    ({"z": {"model.damping.hip": "rotor"}}, "study.variants.z.model.damping.hip"),
    ({"z": {"model.dampng.hip": "rotor_inertia"}}, "study.variants.z.model.dampng"),
    ({"z": {"problem.velocity.x": 1}}, "study.variants.z.problem.velocity.x"),
    ({"z": {"study.output": "elsewhere"}}, "study.variants.z.study.output"),
    ({"z": {"study.variants.y": {}}}, "study.variants.z.study.variants.y"),
    ({"z": {"study.variants_only": True}}, "study.variants.z.study.variants_only"),
    ({"z": {}}, "study.variants.z"),
    ({"z": "model.hip=SEA"}, "study.variants.z"),
    ({"../up": {"model.hip": "SEA"}}, "study.variants.../up"),
    ({"z": {"model..hip": "SEA"}}, "study.variants.z.model..hip"),
])
def test_a_bad_variant_is_a_config_error_naming_its_key(variants, path):
    """A bad study variant is a ConfigError naming its file and key path, raised when the
    launch expands the variants (`study_configs`, before any study runs)."""
    with pytest.raises(ConfigError) as err:
        study_configs(base(variants))
    assert err.value.file == "s.yaml" and err.value.path == path


def test_study_command_runs_the_base_then_each_variant(tmp_path, monkeypatch):
    """`monoped-opt study` launches the base study and then each variant into its folder;
    the exit status is 4 when any of them has an uncertified problem."""
    launched = []

    def fake_run_study(config, progress=None, executor=None):
        launched.append(config.study.output)
        return {"problems": 2, "certified": 1 if config.study.output.endswith("rotor") else 2}

    monkeypatch.setattr("monoped.study.run_study", fake_run_study)
    path = tmp_path / "s.yaml"
    out = tmp_path / "out"
    path.write_text(f"study:\n  output: {out}\n  variants:\n"
                    "    zeta0: {model.parameters.zeta_alpha: 0.0}\n"
                    "    rotor: {model.damping.hip: rotor_inertia}\n")
    assert cli.main(["study", str(path)]) == cli.EXIT_NOT_CERTIFIED
    assert launched == [str(out), f"{out}-zeta0", f"{out}-rotor"]
    launched.clear()
    assert cli.main(["study", str(path), "--set", "study.variants={}"]) == 0
    assert launched == [str(out)]
    launched.clear()
    # the variants of a study made before: without its folder nothing is launched
    assert cli.main(["study", str(path), "--set", "study.variants_only=true"]) == \
        cli.EXIT_USAGE
    assert launched == []
    out.mkdir()
    assert cli.main(["study", str(path), "--set", "study.variants_only=true"]) == \
        cli.EXIT_NOT_CERTIFIED
    assert launched == [f"{out}-zeta0", f"{out}-rotor"]     # the base study left alone


def test_a_bad_basin_from_stops_the_launch_before_its_first_study(tmp_path, monkeypatch,
                                                                 capsys):
    """A variant's ``study.basin_from`` may name an earlier variant's folder, made later
    in the same launch; a folder that neither exists nor is made earlier exits 2 before
    any study runs, naming the variant's key."""
    launched = []
    monkeypatch.setattr("monoped.study.run_study", lambda config, progress=None:
                        launched.append(config.study.output) or {"problems": 1,
                                                                 "certified": 1})
    out = tmp_path / "out"
    for folder, status, runs in ((f"{out}-a", 0, [str(out), f"{out}-a", f"{out}-b"]),
                                 (f"{out}-typo", cli.EXIT_USAGE, [])):
        path = tmp_path / "s.yaml"
        path.write_text(f"study:\n  output: {out}\n  variants:\n"
                        "    a: {model.parameters.zeta_alpha: 0.0}\n"
                        "    b: {model.parameters.zeta_alpha: 0.1, "
                        f"study.basin_from: [{folder}]}}\n")
        launched.clear()
        assert cli.main(["study", str(path)]) == status
        assert launched == runs
    err = capsys.readouterr().err
    assert "study.variants.b.study.basin_from[0]" in err and "typo" in err, err


def test_variants_only_without_variants_is_a_config_error():
    """Nothing to run is a mistake in the file, not an empty launch."""
    with pytest.raises(ConfigError) as err:
        config_from_dict({"study": {"variants_only": True}}, source="s.yaml")
    assert err.value.file == "s.yaml" and err.value.path == "study.variants_only"


def test_variants_round_trip_through_the_resolved_config():
    """A study's config.resolved.json (config_to_dict) reads back with the same variants."""
    config = base()
    again = config_from_dict(config_to_dict(config), source="s.yaml")
    assert dataclasses.replace(again, source="") == dataclasses.replace(config, source="")

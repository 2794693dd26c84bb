"""The YAML schema (monoped/config.py): defaults, shipped configs and bad-input errors."""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path

import pytest
import yaml

from monoped.config import (
    CONFIGURATIONS,
    COSTS,
    Config,
    ConfigError,
    config_from_dict,
    config_to_dict,
    load_config,
)

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def test_default_yaml_states_exactly_the_schema_defaults():
    """configs/default.yaml lists every key with the value the dataclasses default to."""
    shipped = load_config(CONFIGS / "default.yaml")
    assert dataclasses.replace(shipped, source="") == dataclasses.replace(Config(), source="")
    raw = yaml.safe_load((CONFIGS / "default.yaml").read_text())
    assert raw == config_to_dict(Config())


def test_a_stage_or_start_entry_left_out_takes_the_librarys_default():
    """One definition of each knob's default (monoped.knobs): a YAML stage or start that
    omits a key gets what `Stage` / `HopGuess` give a library user, and the config turns
    into exactly those objects."""
    from monoped.knobs import HopGuess, Stage
    from monoped.solve import stages_of

    cfg = config_from_dict({"solver": {"homotopy": [{"name": "only"}], "starts": [{}]}})
    assert stages_of(cfg) == (Stage("only"),)
    start = {f.name: getattr(cfg.solver.starts[0], f.name)
             for f in dataclasses.fields(HopGuess)}
    assert HopGuess(**start) == HopGuess()
    shipped = stages_of(load_config(CONFIGS / "default.yaml"))
    assert [s.integration_tolerance for s in shipped][-3:] == [1e-3, 1e-6, 1e-7]


def test_default_run_is_the_papers_headline_case():
    """Issue 2: the default config is PEA hip, SEA leg, positive motor work, v = 1.025."""
    c = load_config(CONFIGS / "default.yaml")
    assert (c.model.hip, c.model.leg, c.problem.cost, c.problem.velocity) == (
        "PEA", "SEA", "positive_motor_work", 1.025)


def test_one_shipped_config_per_configuration_and_cost():
    """Each of the 4 x 3 study cells has its own valid config file."""
    seen = set()
    for path in CONFIGS.glob("*.yaml"):
        c = load_config(path)
        if path.name != "default.yaml":
            seen.add((f"{c.model.hip}/{c.model.leg}", c.problem.cost))
    assert seen == set(itertools.product(CONFIGURATIONS, COSTS))


def test_study_default_is_the_19_velocities_of_model_md():
    """MODEL.md section 5: v = 0.025, 0.125, ..., 1.825."""
    v = Config().study.velocity_values()
    assert len(v) == 19 and v[0] == 0.025 and v[-1] == 1.825
    assert all(abs(b - a - 0.1) < 1e-12 for a, b in itertools.pairwise(v))


def test_round_trip_through_yaml(tmp_path):
    """A written resolved config reads back to the same Config."""
    c = config_from_dict({"model": {"hip": "SEA", "free_parameters": {"k_l": {"initial": 30}}},
                          "study": {"velocities": [0.5, 1.0]}})
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(config_to_dict(c)))
    back = load_config(path)
    assert dataclasses.replace(back, source="") == dataclasses.replace(c, source="")


BAD = [
    # (yaml text, key path, words that must appear in "expected", given)
    ("modle: {}", "modle", "did you mean 'model'", "<unknown key>"),
    ("problem: {velocty: 1.0}", "problem.velocty", "did you mean 'velocity'", "<unknown key>"),
    ("problem: {velocity: fast}", "problem.velocity", "a number", "'fast'"),
    ("problem: {velocity: -0.5}", "problem.velocity", "(0.0, 10.0]", "-0.5"),
    ("problem: {velocity: .nan}", "problem.velocity", "a number", "nan"),
    ("problem: {intervals: {stance: 2.5}}", "problem.intervals.stance", "an integer", "2.5"),
    ("problem: {intervals: {stance: 0}}", "problem.intervals.stance", "[1, 1000]", "0"),
    ("problem: {intervals: {stance: true}}", "problem.intervals.stance", "an integer", "True"),
    ("problem: {cost: energy}", "problem.cost", "'positive_motor_work'", "'energy'"),
    ("model: {hip: XEA}", "model.hip", "'PEA', 'SEA'", "'XEA'"),
    ("model: {leg: [SEA]}", "model.leg", "'PEA', 'SEA'", "['SEA']"),
    ("model: {parameters: {m1: -1}}", "model.parameters.m1", "positive", "-1.0"),
    ("model: {parameters: {mass: 1}}", "model.parameters.mass", "Table I", "<unknown key>"),
    ("model: {parameters: {l_min: 1.2}}", "model.parameters.l_min", "below l_max", "1.2"),
    ("model: {free_parameters: {k_l: {initial: 2000}}}", "model.free_parameters.k_l.initial",
     "[0.0001, 1000.0]", "2000.0"),
    ("model: {free_parameters: {u_off_l: {upper: 0.2}}}", "model.free_parameters.u_off_l.upper",
     "[-0.15, 0.15]", "0.2"),
    ("model: {free_parameters: {k_x: {initial: 1}}}", "model.free_parameters.k_x",
     "k_alpha", "<unknown key>"),
    ("model: {free_parameters: {k_l: {lower: 50, upper: 10}}}",
     "model.free_parameters.k_l.lower", "at most upper", "50.0"),
    ("solver: {hessian_approximation: bfgs}", "solver.hessian_approximation", "'exact'",
     "'bfgs'"),
    ("solver: {tolerance: 0}", "solver.tolerance", "(0.0, 1.0]", "0.0"),
    ("solver: {options: {mu_strategy: [a]}}", "solver.options.mu_strategy", "a string",
     "['a']"),
    ("study: {configurations: [PEA/XEA]}", "study.configurations[0]", "'PEA/SEA'",
     "'PEA/XEA'"),
    ("study: {configurations: []}", "study.configurations", "non-empty", "[]"),
    ("study: {costs: [positive_work]}", "study.costs[0]", "'electrical_losses'",
     "'positive_work'"),
    ("study: {velocities: [0.1, -1]}", "study.velocities[1]", "(0.0, 10.0]", "-1.0"),
    ("study: {velocities: {start: 1, stop: 0.5, step: 0.1}}", "study.velocities.stop",
     "at least start", "0.5"),
    ("study: {velocities: {begin: 1}}", "study.velocities.begin", "start", "<unknown key>"),
    ("study: {workers: 0}", "study.workers", "[1, 256]", "0"),
    ("problem: {constraints: {friction_cone: yes please}}", "problem.constraints.friction_cone",
     "true or false", "'yes please'"),
    ("output: {plots: true}", "output.plots", "directory", "<unknown key>"),
    ("- a\n- b", "<top level>", "a mapping", "['a', 'b']"),
]


@pytest.mark.parametrize(("text", "path", "expected", "got"), BAD)
def test_bad_config_names_file_key_expected_and_got(tmp_path, text, path, expected, got):
    """Every user error names the file, the key path, what was expected, what was given."""
    file = tmp_path / "bad.yaml"
    file.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_config(file)
    message = str(info.value)
    assert message.startswith(f"{file}: {path}: expected ")
    assert expected in message
    assert message.endswith(f", got {got}")


def test_yaml_syntax_error_names_the_line(tmp_path):
    """A YAML syntax error is a ConfigError naming the file and the line."""
    file = tmp_path / "broken.yaml"
    file.write_text("model:\n  hip: PEA\n   leg: SEA\n")
    pattern = r"broken\.yaml: <top level>: expected valid YAML.*line 3"
    with pytest.raises(ConfigError, match=pattern):
        load_config(file)


def test_missing_file_is_a_config_error(tmp_path):
    """A config file that does not exist is a ConfigError, not an OSError."""
    with pytest.raises(ConfigError, match="no such file"):
        load_config(tmp_path / "absent.yaml")


def test_empty_file_means_all_defaults(tmp_path):
    """An empty YAML file is the default Config."""
    file = tmp_path / "empty.yaml"
    file.write_text("")
    assert dataclasses.replace(load_config(file), source="") == dataclasses.replace(
        Config(), source="")

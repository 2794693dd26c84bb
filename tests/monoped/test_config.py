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

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def test_default_yaml_states_exactly_the_schema_defaults():
    """configs/default.yaml lists every key with the value the dataclasses default to."""
    shipped = load_config(CONFIGS / "default.yaml")
    assert dataclasses.replace(shipped, source="") == dataclasses.replace(Config(), source="")
    raw = yaml.safe_load((CONFIGS / "default.yaml").read_text())
    assert raw == config_to_dict(Config())


def test_a_stage_or_start_entry_is_the_librarys_own_object():
    """Each knob is defined once (monoped.knobs): a YAML stage or start that omits a key
    gets what `Stage` / `HopGuess` give a library user, because the config's entries are
    those objects, not copies converted field by field."""
    from monoped.knobs import HopGuess, PhaseIntervals, Stage, Start
    from monoped.solve import stages_of

    cfg = config_from_dict({"solver": {"homotopy": [{"name": "only"},
                                                    {"intervals": {"stance": 20}}],
                                       "starts": [{}, {"k_l": 40.0, "fallback": True}]}})
    assert stages_of(cfg) == (Stage("only"), Stage(intervals=PhaseIntervals(stance=20)))
    assert tuple(cfg.solver.homotopy[1].intervals) == (8, 20, 8)
    assert all(type(s) is Start for s in cfg.solver.starts)
    assert cfg.solver.starts[0] == Start() and isinstance(Start(), HopGuess)
    base = {f: getattr(cfg.solver.starts[1], f) for f in HopGuess.__dataclass_fields__}
    assert HopGuess(**base) == HopGuess(k_l=40.0)
    shipped = stages_of(load_config(CONFIGS / "default.yaml"))
    assert [s.integration_tolerance for s in shipped][-3:] == [1e-3, 1e-6, 1e-7]


def test_knob_bounds_are_the_schemas():
    """The bounds a knob carries are what the YAML reader enforces."""
    with pytest.raises(ConfigError, match=r"solver.homotopy\[0\].limit_scale"):
        config_from_dict({"solver": {"homotopy": [{"limit_scale": 0.5}]}})
    with pytest.raises(ConfigError, match=r"solver.starts\[0\].k_l"):
        config_from_dict({"solver": {"starts": [{"k_l": -1.0}]}})
    with pytest.raises(ConfigError, match=r"solver.homotopy\[0\].intervals.stance"):
        config_from_dict({"solver": {"homotopy": [{"intervals": {"stance": 0}}]}})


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


# -- what YAML and the schema let through, and what the code can use (issue 33) -----------


def test_numbers_in_exponent_notation_are_numbers(tmp_path):
    """YAML 1.1 reads 1e3 (no dot, no exponent sign) as a string; a user means a number."""
    path = tmp_path / "c.yaml"
    path.write_text("problem: {velocity: 1e0, smoothing: 1.5e-3}\nsolver: {tolerance: 1E-7}\n")
    c = load_config(path)
    assert (c.problem.velocity, c.problem.smoothing, c.solver.tolerance) == (1.0, 1.5e-3, 1e-7)
    with pytest.raises(ConfigError, match="expected an integer"):
        load_config(path, ["solver.max_iterations=1e2"])   # a float, where an integer goes


@pytest.mark.parametrize(("text", "said"), [
    ("solver: {starts: &a [*a]}\n", "alias inside its own anchor"),
    ("a0: &a0 [1, 2, 3, 4, 5, 6, 7, 8, 9]\n" + "".join(
        f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]\n" for i in range(1, 8)),
     "at most 100000 values"),
    ("problem: {cost: \"\x01\"}\n", "printable characters"),
    ("? [a, b]\n: 1\n", "plain keys"),
])
def test_what_yaml_aliases_and_characters_can_do_is_one_error(tmp_path, text, said):
    path = tmp_path / "c.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=said) as err:
        load_config(path)
    assert err.value.file == str(path)


def test_merge_keys_and_plain_aliases_still_work(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("solver:\n  homotopy:\n    - &s {name: a, smoothing: 0.1}\n"
                    "    - {<<: *s, name: b}\n    - *s\n")
    c = load_config(path)
    assert [(s.name, s.smoothing) for s in c.solver.homotopy] == [("a", 0.1), ("b", 0.1),
                                                                ("a", 0.1)]


@pytest.mark.parametrize(("sets", "blamed", "key"), [
    (["study.velocities.start=5"], "--set study.velocities.start=5", "study.velocities.stop"),
    (["problem.velocity=0.8", "study.velocities={start: 2, stop: 1}"],
     "--set study.velocities={start: 2, stop: 1}", "study.velocities.stop"),
    (["problem.cost=\x01"], "--set problem.cost=\x01", "problem.cost"),
])
def test_an_error_a_set_causes_is_blamed_on_that_set(tmp_path, sets, blamed, key):
    """An error the file alone does not have names the --set behind it (a cross-field
    check too); the file's own error names the file."""
    path = tmp_path / "c.yaml"
    path.write_text("problem: {velocity: 1.0}\n")
    with pytest.raises(ConfigError) as err:
        load_config(path, sets)
    assert err.value.file == blamed and err.value.path == key
    path.write_text("study: {velocities: {start: 1.5, stop: 1.0}}\n")
    with pytest.raises(ConfigError) as err:
        load_config(path, ["problem.velocity=0.8"])
    assert err.value.file == str(path)


@pytest.mark.parametrize(("raw", "key"), [
    ({"solver": {"homotopy": []}}, "solver.homotopy"),
    ({"solver": {"starts": []}}, "solver.starts"),
    ({"study": {"output": ""}}, "study.output"),
    ({"output": {"directory": " "}}, "output.directory"),
    ({"study": {"scheduler": "not an address"}}, "study.scheduler"),
    ({"study": {"scheduler": "tcp://host:port"}}, "study.scheduler"),
    ({"study": {"costs": ["electrical_losses", "electrical_losses"]}}, "study.costs[1]"),
    ({"study": {"velocities": [0.5, 0.6, 0.5]}}, "study.velocities[2]"),
])
def test_values_the_types_let_through_but_the_code_cannot_use_are_refused(raw, key):
    with pytest.raises(ConfigError) as err:
        config_from_dict(raw)
    assert err.value.path == key
    for fine in ("tcp://10.0.0.2:8786", "scheduler.local:8786", "tls://[::1]:8786"):
        assert config_from_dict({"study": {"scheduler": fine}}).study.scheduler == fine


def test_ipopt_options_are_checked_against_ipopt_before_the_first_solve():
    """An option name Ipopt does not know, a value of the wrong type, a setting outside
    the option's and a linear solver this build cannot load: each names the option."""
    from monoped.ipoptcheck import check_options

    check_options({"mu_strategy": "adaptive", "tol": 1e-7}, "c.yaml")
    for options, expected in (({"tol_typo": 1.0}, "the name of an Ipopt option"),
                              ({"tol": 1}, "a number with a decimal point"),
                              ({"mu_strategy": "bogus"}, "one of monotone, adaptive"),
                              ({"linear_solver": "ma57"}, "a linear solver this Ipopt")):
        with pytest.raises(ConfigError) as err:
            check_options(options, "c.yaml")
        assert err.value.path == f"solver.options.{next(iter(options))}"
        assert expected in err.value.expected


def test_a_stages_ipopt_options_are_checked_at_their_own_key():
    """A homotopy stage's ``options`` are checked against Ipopt like ``solver.options``
    (an unknown name was a traceback from cyipopt mid-run), the error at the stage's key."""
    from monoped.ipoptcheck import check_solver_options

    config = config_from_dict({"solver": {"options": {"mu_strategy": "adaptive"},
                                          "homotopy": [{"name": "a"},
                                                       {"options": {"tol_typo": 1.0}}]}})
    with pytest.raises(ConfigError) as err:
        check_solver_options(config.solver, "c.yaml")
    assert err.value.path == "solver.homotopy[1].options.tol_typo"
    assert "the name of an Ipopt option" in err.value.expected
    check_solver_options(Config().solver, "c.yaml")


def test_solver_threads_reach_the_shooting_options():
    """solver.threads is the Hessian's thread count (ShootingOptions.threads), 1 unless
    set; a count below 1 is a config error naming the key."""
    from monoped.solve import shooting_options

    assert shooting_options(config_from_dict({})).threads == 1
    assert shooting_options(config_from_dict({"solver": {"threads": 2}})).threads == 2
    with pytest.raises(ConfigError, match="solver.threads"):
        config_from_dict({"solver": {"threads": 0}})


def test_a_stages_ipopt_tolerances_and_options_reach_ipopt(monkeypatch):
    """A stage's ``tolerance``, ``constraint_tolerance`` and ``options`` are what its Ipopt
    solve gets (over the solver's), and a stage without them gets the solver's."""
    from types import SimpleNamespace

    import monoped.homotopy as hm
    from monoped.knobs import Stage
    from shooting.solve import SolverOptions

    seen: list[SolverOptions] = []

    class Nlp:
        def set_proximal(self, *args: object, **kwargs: object) -> None:
            pass

    def solve(nlp: object, guess: object, opts: SolverOptions) -> SimpleNamespace:
        seen.append(opts)
        return SimpleNamespace(success=False, iterations=1,
                               timing={"first_evaluation": 0.0, "evaluation": 0.0,
                                       "ipopt": 0.0})

    monkeypatch.setattr(hm, "stride_ocp", lambda model, spec: None)
    monkeypatch.setattr(hm, "transcribe", lambda ocp, shoot: Nlp())
    monkeypatch.setattr(hm, "solve", solve)
    solver = SolverOptions(tolerance=1e-6, constraint_tolerance=1e-8,
                           options={"mu_strategy": "adaptive", "bound_push": 0.1})
    loose = Stage("way", tolerance=1e-2, constraint_tolerance=1e-3,
                  options={"bound_push": 0.01, "compl_inf_tol": 1e-3})
    for stage in (loose, Stage("strict")):
        hm.solve_stage(None, None, stage, SimpleNamespace(multipliers=None), solver, None,
                       0, "warm")
    assert (seen[0].tolerance, seen[0].constraint_tolerance) == (1e-2, 1e-3)
    assert seen[0].options == {"mu_strategy": "adaptive", "bound_push": 0.01,
                               "compl_inf_tol": 1e-3}
    assert (seen[1].tolerance, seen[1].constraint_tolerance) == (1e-6, 1e-8)
    assert seen[1].options == solver.options

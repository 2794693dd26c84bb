"""Run configuration: the YAML schema, its defaults and its validation.

The schema *is* the dataclasses below: field names are the YAML keys, field types are
the accepted types, field defaults are the defaults (the only place they live), and
`metadata` carries bounds and help text. `load_config` reads a YAML file, rejects unknown
keys, wrong types and out-of-range values with a `ConfigError` naming the file, the key
path, what was expected and what was given, and returns a typed `Config`.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import math
import re
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

from monoped.knobs import PhaseIntervals, Stage, Start, bounds
from monoped.parameters import (
    FIXED_BOUNDS,
    FREE_PARAMETER_NAMES,
    FREE_PARAMETERS,
    DampingReference,
    FixedParameters,
)

Actuator = Literal["PEA", "SEA"]
Cost = Literal["positive_motor_work", "electrical_losses", "positive_electrical_work"]
Configuration = Literal["PEA/PEA", "PEA/SEA", "SEA/PEA", "SEA/SEA"]  # hip/leg
Scheme = Literal["rk4", "rk8", "rkf45", "dopri5"]
Hessian = Literal["limited-memory", "exact"]
Transcription = Literal["lifted", "condensed"]

ACTUATORS: tuple[str, ...] = typing.get_args(Actuator)
COSTS: tuple[str, ...] = typing.get_args(Cost)
CONFIGURATIONS: tuple[str, ...] = typing.get_args(Configuration)
PHASES: tuple[str, ...] = ("descent", "stance", "ascent")

_FREE_BOUNDS = {fp.name: (fp.lower, fp.upper) for fp in FREE_PARAMETERS}


class ConfigError(ValueError):
    """A user error in a configuration file: where it is, what was expected, what came."""

    def __init__(self, file: str, path: str | None, expected: str, got: Any) -> None:
        """``path`` is the key path ('' the top level), None for a fault of the whole file
        (not a mapping: a result, an index)."""
        self.file, self.path, self.expected, self.got = file, path or "", expected, got
        shown = got if isinstance(got, str) and got.startswith("<") else repr(got)
        where = "" if path is None else f" {printable(path) or '<top level>'}:"
        super().__init__(f"{printable(file)}:{where} expected {expected}, got "
                         f"{printable(shown)}")


def printable(text: str) -> str:
    """``text`` with control characters escaped (an error line stays one line, and a
    terminal shows what was typed)."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(text))


@dataclass(frozen=True)
class FreeParameterConfig:
    """Initial guess and bounds of one free parameter; lower == upper fixes it."""

    initial: float | None = None
    lower: float | None = None
    upper: float | None = None


@dataclass(frozen=True)
class ModelConfig:
    hip: Actuator = "PEA"
    leg: Actuator = "SEA"
    # Overrides of the fixed parameters of Table I (names: monoped.parameters).
    parameters: dict[str, float] = field(default_factory=dict)
    # Initial guesses and tighter bounds of the free parameters (MODEL.md section 4).
    free_parameters: dict[str, FreeParameterConfig] = field(default_factory=dict)
    # What each damping ratio refers to (monoped.parameters.DampingReference).
    damping: DampingReference = field(default_factory=DampingReference)


@dataclass(frozen=True)
class ConstraintsConfig:
    """Switches of the path constraints of MODEL.md section 4."""

    leg_length: bool = True
    motor_position: bool = True  # SEA |u_l| <= 0.15, |u_alpha| <= pi/4
    motor_force: bool = True  # |F| <= c_lim P_max / ubar
    motor_velocity: bool = True  # |w| <= ubar (1 - c_lim)
    swing_clearance: float = field(default=0.01, metadata=bounds(0.0, 1.0))
    # the foot's downward speed at touchdown, at least (section 4: "foot descending"; a
    # margin makes touchdown an event the re-simulation can locate, README: Departures)
    touchdown_speed: float = field(default=0.05, metadata=bounds(0.0, 10.0))
    friction_cone: bool = False
    friction_coefficient: float = field(default=1.0, metadata=bounds(0.0, open_lo=True))
    # Interior integrator steps per interval where the bounds, clearance and lambda_y >= 0
    # hold between nodes: at least samples_per_interval (null: every step) and at least
    # one every sample_stride steps (null: no such floor).
    samples_per_interval: int | None = field(default=3, metadata=bounds(1, 10000))
    sample_stride: int | None = field(default=2, metadata=bounds(1, 10000))


@dataclass(frozen=True)
class IntegratorConfig:
    # RK8 at 2 steps: at the last stage's integration tolerance the stiff swing phases need
    # far fewer steps of a high-order scheme, and the exact Hessian pays for every step
    # (docs/design.md, Accuracy control)
    scheme: Scheme = "rk8"
    steps_per_interval: int = field(default=2, metadata=bounds(1, 10000))  # fixed-step schemes
    # raised where the integration error exceeds a stage's tolerance: per interval, or the
    # same for every interval of a phase
    refine: Literal["interval", "phase"] = "phase"
    rtol: float = field(default=1e-8, metadata=bounds(0.0, 1.0, open_lo=True))
    atol: float = field(default=1e-10, metadata=bounds(0.0, 1.0, open_lo=True))


@dataclass(frozen=True)
class DiscretizationConfig:
    """How fine the shooting grid gets (shooting.refinement): from ``intervals``, rounds of
    refinement (each warm from the last optimum) until the COT's estimated distance from
    the continuous-time optimum is within ``tolerance``."""

    # relative; null: the grid of `intervals` as it is, and no estimate
    tolerance: float | None = field(default=1e-3, metadata=bounds(0.0, 1.0, open_lo=True))
    max_rounds: int = field(default=6, metadata=bounds(1, 50))
    # all phases together: a round that would exceed it is not made
    max_intervals: int = field(default=600, metadata=bounds(3, 100_000))
    # a stop confirmed by a re-solve on the grid bisected everywhere: the error is then
    # at least what that grid gains (the marking looks where it expects error; the
    # bisection looks everywhere: docs/design.md, "Converged grids")
    confirm: bool = True


@dataclass(frozen=True)
class ProblemConfig:
    cost: Cost = "positive_motor_work"
    velocity: float = field(default=1.025, metadata=bounds(0.0, 10.0, open_lo=True))
    intervals: PhaseIntervals = field(default_factory=PhaseIntervals)
    discretization: DiscretizationConfig = field(default_factory=DiscretizationConfig)
    constraints: ConstraintsConfig = field(default_factory=ConstraintsConfig)
    # Width of the smooth max(., 0) used by the solver; reported COTs use the exact max.
    smoothing: float = field(default=1e-3, metadata=bounds(0.0, 1.0, open_lo=True))
    integrator: IntegratorConfig = field(default_factory=IntegratorConfig)
    # lifted: every node state an NLP variable (block-sparse); condensed: the node states
    # inside a phase eliminated by forward simulation (README: Solving)
    transcription: Transcription = "lifted"


def _default_starts() -> list[Start]:
    # A weak hip spring (k_alpha 0.01) is the better basin for most configurations; with
    # a series hip it can leave the first stage infeasible (the motor holds still, so the
    # swing must come from the spring): then the spring tuned to the flight time, with a
    # soft and a stiff leg (SEA/SEA with electrical losses at v = 1.025: the soft one
    # ended infeasible in limits5, the stiff one was certified).
    return [Start(flight_time=0.6, k_alpha=0.01),
            Start(flight_time=0.9, k_l=50.0, k_alpha=0.01),
            Start(flight_time=0.6, fallback=True),
            Start(flight_time=0.6, k_l=100.0, fallback=True)]


# the Ipopt tolerances of a stage that only finds the way
_FINDS_THE_WAY: dict[str, Any] = {"tolerance": 1e-2, "constraint_tolerance": 1e-3}


def _default_homotopy() -> list[Stage]:
    """The built-in stages (why these: docs/design.md, Homotopy)."""
    way = 1e-3     # the integration error of a stage that only finds the way
    stages = [Stage("settle", objective="effort", parameters="fixed", motor_limits=False,
                    proximal_durations=10.0, integration_tolerance=way)]
    # limits10 frees the morphology: a weak proximal term on the durations keeps Ipopt
    # from wandering through restoration phases on the way to the same optimum. Each
    # limits stage stops once close (_FINDS_THE_WAY): polishing an optimum the next stage
    # moves away from costs iterations, and on the default problem limits10 walked away
    # from a point feasible to 1e-4 and spent 445 more iterations at violations of 0.01-0.4
    stages += [Stage(f"limits{r:g}", smoothing=1.0, limit_scale=r,
                     proximal_durations=0.1 if r == 10.0 else 0.0,
                     integration_tolerance=way, **_FINDS_THE_WAY)
               for r in (10.0, 5.0, 3.0, 2.0, 1.5, 1.2, 1.0)]
    stages += [Stage("cost0.1", smoothing=0.1, integration_tolerance=way),
               Stage("cost0.01", smoothing=0.01, integration_tolerance=1e-6),
               # warm from eps = 0.01, Ipopt stays in the basin it was in; afresh it can
               # reach a lower one (on the default problem the stiff-leg optimum the CasADi
               # peer finds), elsewhere a worse one: both, the better kept
               Stage("cost", smoothing=None, integration_tolerance=1e-7, restart=True)]
    return stages


@dataclass(frozen=True)
class SolverConfig:
    tolerance: float = field(default=1e-6, metadata=bounds(0.0, 1.0, open_lo=True))
    # Ipopt's constr_viol_tol: the matching conditions hold far below the certificate's
    constraint_tolerance: float = field(default=1e-8, metadata=bounds(0.0, 1.0, open_lo=True))
    max_iterations: int = field(default=500, metadata=bounds(0, 1_000_000))  # per stage
    hessian_approximation: Hessian = "exact"
    print_level: int = field(default=0, metadata=bounds(0, 12))
    # Ipopt's mu_init when a stage starts warm from the previous stage's primal-dual
    # solution (docs/design.md, Homotopy)
    warm_start_mu: float = field(default=1e-6, metadata=bounds(0.0, 1.0, open_lo=True))
    # Further Ipopt options, passed as they are (Ipopt rejects unknown names at solve time).
    options: dict[str, int | float | str] = field(default_factory=dict)
    # Multi-start: the built-in guess with each of these knobs; the best certified optimum
    # is kept.
    starts: list[Start] = field(default_factory=_default_starts)
    homotopy: list[Stage] = field(default_factory=_default_homotopy)
    # A stage before the last that runs out of iterations hands its last iterate on
    # (monoped.homotopy); false: it ends the start.
    continue_on_iteration_limit: bool = True
    # Threads that share the exact Hessian's shooting intervals (its compiled core runs
    # without the GIL). 1: on the 2-core machine two threads made no iteration faster
    # (docs/performance.md, iteration), and a study's workers use the cores already.
    threads: int = field(default=1, metadata=bounds(1, 1024))
    # `run`: processes solving the multi-start's starts that are not fallbacks side by
    # side (null: one per core; 1: one after another). A study's workers solve their
    # starts one after another: the workers use the cores.
    processes: int | None = field(default=None, metadata=bounds(1, 256))


@dataclass(frozen=True)
class CertificateConfig:
    """Tolerances of the re-simulation certificate (shooting.certificate)."""

    state_tolerance: float = field(default=1e-6, metadata=bounds(0.0, 1.0, open_lo=True))
    time_tolerance: float = field(default=1e-6, metadata=bounds(0.0, 1.0, open_lo=True))
    # path constraints and state bounds along the re-simulation, between the NLP's samples
    constraint_tolerance: float = field(default=1e-4, metadata=bounds(0.0, 1.0,
                                                                       open_lo=True))
    # energy balance residual relative to the positive motor work
    energy_tolerance: float = field(default=1e-5, metadata=bounds(0.0, 1.0, open_lo=True))
    # re-solves of the last stage with doubled steps where the certificate failed on the
    # discretization (node states, switching times, constraints between samples)
    refinements: int = field(default=2, metadata=bounds(0, 10))


@dataclass(frozen=True)
class VelocityRange:
    """Velocities start, start + step, ... up to stop (inclusive within step / 1e6)."""

    start: float = field(default=0.025, metadata=bounds(0.0, 10.0, open_lo=True))
    stop: float = field(default=1.825, metadata=bounds(0.0, 10.0, open_lo=True))
    step: float = field(default=0.1, metadata=bounds(0.0, 10.0, open_lo=True))

    def values(self) -> list[float]:
        count = math.floor((self.stop - self.start) / self.step + 1e-6) + 1
        return [round(self.start + i * self.step, 12) for i in range(max(count, 0))]


@dataclass(frozen=True)
class StudyConfig:
    velocities: list[float] | VelocityRange = field(default_factory=VelocityRange)
    configurations: list[Configuration] = field(default_factory=lambda: list(CONFIGURATIONS))
    costs: list[Cost] = field(default_factory=lambda: list(COSTS))
    output: str = "results/study"
    # parallel chains on a local process pool; null: the number of cores
    workers: int | None = field(default=None, metadata=bounds(1, 256))
    # Dask distributed scheduler address (tcp://HOST:PORT) instead of the local pool
    scheduler: str | None = None
    # the upward sweep stops after this many failed speeds in a row (the rest are reported
    # as not attempted, and still get the downward and cross-cost attempts); null: never
    give_up_after: int | None = field(default=3, metadata=bounds(1, 1000))
    # each chain starts at the grid speed nearest this one, sweeps up, then down from it
    # (null: from the lowest speed up)
    start_velocity: float | None = field(default=1.025, metadata=bounds(0.0, 10.0))
    # on a resume, solve again every point whose result is not certified (after a change
    # of code or config; its attempts are kept and the better result wins)
    retry_failed: bool = False
    # on a resume, refine again every certified point whose grid did not converge (no
    # error estimate, or one above problem.discretization.tolerance), from its optimum
    # (after a change of the refinement; the better result is kept)
    refine_unconverged: bool = False
    # after the sweeps, warm starts of every point from each certified neighbour optimum
    # it was not tried from, up then down the grid, repeated while one improves, at most
    # this many times (0: only points still failing or spiking, once)
    neighbour_passes: int = field(default=3, metadata=bounds(0, 100))
    # more speeds where every chain is also started from the built-in guess (segments
    # reconciled by the neighbour passes: parallel work and other basins); [] none
    seed_velocities: list[float] = field(default_factory=list)
    # the next speed's start: the last optimum moved along its tangent (d optimum / dv
    # from its KKT system) where the tangent is trusted for the step (second-order
    # conditions, no active-set change over it; else as it is) | the last optimum as it is
    predictor: Literal["tangent", "previous"] = "tangent"
    # Ipopt's iteration cap of a warm (predictor-corrector) attempt: at 50 the paper
    # study's steps failed where they would have converged, and each then cost a cold
    # solve (120-400 s)
    warm_iterations: int = field(default=150, metadata=bounds(1, 10000))
    # a failed speed step is halved this many times (the midpoint solved first)
    step_halvings: int = field(default=1, metadata=bounds(0, 10))
    # basin passes start a certified point from another cost's optimum at its speed only
    # where that motion, costed with the point's cost, is within this fraction of its COT
    # (null: always; failing and spiking points: always)
    cross_cost_within: float | None = field(default=0.1, metadata=bounds(0.0, 100.0))
    # the same study under named model choices, {name: {dotted key: value}}, each in the
    # sibling folder <output>-<name> (monoped.variants)
    variants: dict[str, dict[str, Any]] = field(default_factory=dict)
    # other study folders whose certified optimum at a point is one more start of that
    # point in the basin passes (another model's optimum: a variant of the base study,
    # whose folders a variant gets here unless it sets this; [] none)
    basin_from: list[str] = field(default_factory=list)
    # run the variants only: the base study (study.output) is one made before (the
    # paper's), whose folder and record a launch of the variants must not touch
    variants_only: bool = False

    def velocity_values(self) -> list[float]:
        if isinstance(self.velocities, VelocityRange):
            return self.velocities.values()
        return list(self.velocities)


@dataclass(frozen=True)
class OutputConfig:
    directory: str = "results/run"


@dataclass(frozen=True)
class Config:
    model: ModelConfig = field(default_factory=ModelConfig)
    problem: ProblemConfig = field(default_factory=ProblemConfig)
    solver: SolverConfig = field(default_factory=SolverConfig)
    certificate: CertificateConfig = field(default_factory=CertificateConfig)
    study: StudyConfig = field(default_factory=StudyConfig)
    output: OutputConfig = field(default_factory=OutputConfig)
    source: str = field(default="<defaults>", metadata={"internal": True})


def load_config(path: str | Path, overrides: list[str] | None = None) -> Config:
    """Read and validate a YAML configuration file; ``overrides`` are ``KEY=VALUE``
    strings (dotted key paths, YAML values) applied before validation. An error in an
    override's value names ``--set KEY=VALUE``, not the file."""
    path = Path(path)
    name = str(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ConfigError(name, "", "an existing YAML file", "<no such file>") from None
    except IsADirectoryError:
        raise ConfigError(name, "", "a YAML file", "<a directory>") from None
    except OSError as err:
        raise ConfigError(name, "", "a readable YAML file", f"<{err.strerror}>") from None
    except UnicodeDecodeError as err:
        raise ConfigError(name, "", "a UTF-8 text file",
                          f"<byte 0x{err.object[err.start]:02x} at offset {err.start}>") from None
    raw = parse_yaml(text, name)
    raw = {} if raw is None else raw
    if not overrides:
        return config_from_dict(raw, source=name)
    alone = copy.deepcopy(raw)
    for item in overrides:
        raw = apply_override(raw, item)
    try:
        return config_from_dict(raw, source=name)
    except ConfigError as err:
        culprit = _culprit(overrides, err.path)
        if not _sets(culprit, err.path):
            try:
                config_from_dict(alone, source=name)
            except ConfigError as own:
                if (own.path, own.expected) == (err.path, err.expected):
                    raise err from None          # the file's own error
        raise ConfigError(f"--set {culprit}", err.path, err.expected, err.got) from None


def _sets(item: str, path: str) -> bool:
    """Does ``--set item`` set the key ``path`` or one around it?"""
    key = item.partition("=")[0]
    return path == key or path.startswith((key + ".", key + "[")) or \
        key.startswith((path + ".", path + "[")) and bool(path)


def _culprit(overrides: list[str], path: str) -> str:
    """The ``--set`` behind an error at ``path`` the file alone does not have: the one
    setting that key or one around it, else the one sharing most of its dotted path
    (a cross-field check: ``study.velocities.start`` set above the file's ``stop``)."""
    def shared(item: str) -> int:
        key = item.partition("=")[0]
        if _sets(item, path):
            return 10_000 + len(key)
        a, b = key.split("."), path.replace("[", ".[").split(".")
        return next((i for i, (x, y) in enumerate(zip(a, b, strict=False)) if x != y),
                    min(len(a), len(b)))
    return max(reversed(overrides), key=shared)


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader, reading numbers as YAML 1.2 does: ``1e3`` and ``1.5e-3`` are
    floats (YAML 1.1 wants a dot and a signed exponent: ``1.0e+3``; a user means a
    number)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+.0123456789"))

MAX_VALUES = 100_000   # values of a config, YAML aliases expanded (an alias bomb: far more)


def parse_yaml(text: str, name: str) -> Any:
    """The YAML document of ``text``; a syntax error, a character YAML does not allow, a
    key given twice in one mapping (YAML would keep the last one silently), an alias
    inside its own anchor or aliases expanding past ``MAX_VALUES`` values is a
    `ConfigError` naming where."""
    loader = None
    try:
        loader = _Loader(text)
        node = loader.get_single_node()
        if node is not None:
            _check_nodes(node, name, "", [MAX_VALUES], set())
        return None if node is None else loader.construct_document(node)
    except yaml.reader.ReaderError as err:
        raise ConfigError(name, "", "valid YAML (printable characters)",
                          f"<character {chr(err.character)!r} at offset {err.position}>"
                          ) from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(err, "problem", None) or str(err)
        raise ConfigError(name, "", "valid YAML", f"<{problem}{where}>") from None
    finally:
        if loader is not None:
            loader.dispose()


def _check_nodes(node: yaml.Node, name: str, path: str, budget: list[int],
                 open_nodes: set[int]) -> None:
    """Reject duplicate keys, recursive aliases and alias bombs (``parse_yaml``)."""
    budget[0] -= 1
    if budget[0] < 0:
        raise ConfigError(name, path, f"a config of at most {MAX_VALUES} values (YAML "
                          "aliases expanded)", "<more: aliases of aliases?>")
    if id(node) in open_nodes:
        raise ConfigError(name, path, "a YAML alias outside the value it names",
                          "<an alias inside its own anchor (a recursive value)>")
    if isinstance(node, yaml.MappingNode):
        open_nodes.add(id(node))
        seen: dict[str, int] = {}
        for key_node, value_node in node.value:
            line = key_node.start_mark.line + 1
            if not isinstance(key_node, yaml.ScalarNode):
                raise ConfigError(name, path, "plain keys", f"<a {key_node.id} as a key "
                                  f"on line {line}>")
            key = str(key_node.value)
            here = _join(path, key)
            if key in seen:
                raise ConfigError(name, here, f"each key once in a mapping (first on line "
                                  f"{seen[key]})", f"<a second {key!r} on line {line}>")
            seen[key] = line
            _check_nodes(value_node, name, here, budget, open_nodes)
        open_nodes.discard(id(node))
    elif isinstance(node, yaml.SequenceNode):
        open_nodes.add(id(node))
        for i, item in enumerate(node.value):
            _check_nodes(item, name, _join(path, i), budget, open_nodes)
        open_nodes.discard(id(node))


def apply_override(raw: Any, item: str, file: str | None = None) -> Any:
    """``raw`` with ``KEY=VALUE`` set (KEY a dotted path, VALUE parsed as YAML); errors
    name ``file`` (default: ``--set KEY=VALUE``)."""
    file = file or f"--set {item}"
    key, sep, value = item.partition("=")
    if not sep or not key:
        raise ConfigError(file, "--set", "KEY=VALUE, e.g. problem.velocity=0.825", item)
    if not isinstance(raw, dict):
        raise ConfigError(file, "", "a mapping at the top level", raw)
    try:
        parsed = parse_yaml(value, file)
    except ConfigError as err:
        if not err.path:                # a syntax error
            raise ConfigError(file, key, "a YAML value", value) from None
        inner = err.path if err.path.startswith("[") else "." + err.path
        raise ConfigError(file, key + inner, err.expected, err.got) from None
    node = raw
    parts = key.split(".")
    for part in parts[:-1]:
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            raise ConfigError(file, key, f"{part} to be a mapping", child)
        node = child
    node[parts[-1]] = parsed
    return raw


def config_from_dict(raw: Any, source: str = "<dict>") -> Config:
    """Validate a plain mapping (as parsed from YAML) into a `Config`."""
    config = _build(Config, raw, source, "")
    _check_cross_fields(config, source)
    return dataclasses.replace(config, source=source)


def config_to_dict(config: Config) -> dict[str, Any]:
    """The plain-data form of a configuration, as it would be written in YAML."""
    data = dataclasses.asdict(config)
    data.pop("source")
    return data


# --- validation engine -----------------------------------------------------------------


def _describe(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if tp is bool:
        return "true or false"
    if tp is int:
        return "an integer"
    if tp is float:
        return "a number"
    if tp is str:
        return "a string"
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if origin is list:
        return f"a list of {_describe(typing.get_args(tp)[0]).removeprefix('a ')}"
    if origin is dict:
        return "a mapping"
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_describe(a) for a in typing.get_args(tp) if a is not type(None))
    if dataclasses.is_dataclass(tp):
        return "a mapping with keys " + ", ".join(_public_fields(tp))
    return str(tp)


def _public_fields(cls: type) -> list[str]:
    return [f.name for f in dataclasses.fields(cls) if not f.metadata.get("internal")]


def _join(path: str, key: str | int) -> str:
    return f"{path}[{key}]" if isinstance(key, int) else (f"{path}.{key}" if path else key)


def _build(tp: Any, value: Any, file: str, path: str, meta: Any = None) -> Any:
    if tp is Any:            # validated by its owner (study.variants: monoped.variants)
        return value
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        return _build_dataclass(tp, value, file, path)
    if origin in (typing.Union, types.UnionType):
        return _build_union(tp, value, file, path, meta)
    if origin is Literal:
        choices = typing.get_args(tp)
        if value not in choices:
            raise ConfigError(file, path, _describe(tp), value)
        return value
    if origin is list:
        if not isinstance(value, list):
            raise ConfigError(file, path, _describe(tp), value)
        (item,) = typing.get_args(tp)
        return [_build(item, v, file, _join(path, i)) for i, v in enumerate(value)]
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(file, path, _describe(tp), value)
        _, item = typing.get_args(tp)
        return {str(k): _build(item, v, file, _join(path, str(k))) for k, v in value.items()}
    return _build_scalar(tp, value, file, path, meta)


def _build_scalar(tp: type, value: Any, file: str, path: str, meta: Any) -> Any:
    if tp is bool:
        ok = isinstance(value, bool)
    elif tp is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif tp is float:
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        if ok:
            value = float(value)
            if not math.isfinite(value):
                raise ConfigError(file, path, "a number (finite)", value)
    elif tp is str:
        ok = isinstance(value, str)
    else:  # pragma: no cover - a schema error, not a user error
        raise TypeError(f"unsupported schema type {tp!r} at {path}")
    if not ok:
        raise ConfigError(file, path, _describe(tp), value)
    if meta and "bounds" in meta:
        lo, hi, open_lo = meta["bounds"]
        if value < lo or value > hi or (open_lo and value == lo):
            left = "(" if open_lo else "["
            raise ConfigError(file, path, f"{_describe(tp)} in {left}{lo}, {hi}]", value)
    return value


def _build_union(tp: Any, value: Any, file: str, path: str, meta: Any) -> Any:
    options = [a for a in typing.get_args(tp) if a is not type(None)]
    if value is None and len(options) < len(typing.get_args(tp)):
        return None
    # Pick the member by the YAML shape (mapping, list or scalar), so that the error
    # reported is the one inside the member the user evidently meant.
    for option in options:
        shape = typing.get_origin(option) or option
        if dataclasses.is_dataclass(option) and isinstance(value, dict):
            return _build(option, value, file, path)
        if shape is list and isinstance(value, list):
            return _build(option, value, file, path)
    scalars = [o for o in options if o in (bool, int, float, str)]
    if len(scalars) == 1:
        return _build(scalars[0], value, file, path, meta)  # its own error (bounds, type)
    for option in scalars:
        try:
            return _build(option, value, file, path, meta)
        except ConfigError:
            continue
    raise ConfigError(file, path, _describe(tp), value)


def _build_dataclass(cls: type, value: Any, file: str, path: str) -> Any:
    if not isinstance(value, dict):
        raise ConfigError(file, path, _describe(cls), value)
    hints = typing.get_type_hints(cls)
    known = _public_fields(cls)
    kwargs = {}
    for key, item in value.items():
        if key not in known:
            close = difflib.get_close_matches(str(key), known, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            expected = "one of the keys " + ", ".join(known) + hint
            raise ConfigError(file, _join(path, str(key)), expected, "<unknown key>")
        f = next(f for f in dataclasses.fields(cls) if f.name == key)
        kwargs[key] = _build(hints[key], item, file, _join(path, key), f.metadata)
    return cls(**kwargs)


def _range_text(lo: float, hi: float) -> str:
    if hi == math.inf:
        return "a positive number" if 0.0 < lo < 1e-9 else f"a number >= {lo}"
    return f"a number in [{lo}, {hi}]"


def _check_cross_fields(config: Config, file: str) -> None:
    """Checks that need more than one field or the model's parameter tables."""
    for name, value in config.model.parameters.items():
        key = f"model.parameters.{name}"
        if name not in FIXED_BOUNDS:
            close = difflib.get_close_matches(name, list(FIXED_BOUNDS), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(file, key, "a fixed parameter of Table I" + hint, "<unknown key>")
        lo, hi = FIXED_BOUNDS[name]
        if not lo <= value <= hi:
            raise ConfigError(file, key, _range_text(lo, hi), value)
    damping = config.model.damping.problems()
    if damping:
        name, expected, got = damping[0]
        raise ConfigError(file, f"model.damping.{name}", expected, got)
    fixed = FixedParameters(**config.model.parameters)
    if not fixed.l_min < fixed.l_max:
        raise ConfigError(file, "model.parameters.l_min", f"below l_max={fixed.l_max}",
                          fixed.l_min)
    for name, fp in config.model.free_parameters.items():
        key = f"model.free_parameters.{name}"
        if name not in _FREE_BOUNDS:
            close = difflib.get_close_matches(name, FREE_PARAMETER_NAMES, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(file, key, "one of " + ", ".join(FREE_PARAMETER_NAMES) + hint,
                              "<unknown key>")
        lo, hi = _FREE_BOUNDS[name]
        for attr in ("initial", "lower", "upper"):
            v = getattr(fp, attr)
            if v is not None and not lo <= v <= hi:
                raise ConfigError(file, f"{key}.{attr}", f"a number in [{lo}, {hi}] (MODEL.md)",
                                  v)
        lower = lo if fp.lower is None else fp.lower
        upper = hi if fp.upper is None else fp.upper
        if lower > upper:
            raise ConfigError(file, f"{key}.lower", f"at most upper={upper}", lower)
        if fp.initial is not None and not lower <= fp.initial <= upper:
            raise ConfigError(file, f"{key}.initial", f"a number in [{lower}, {upper}]",
                              fp.initial)
    rng = config.study.velocities
    if isinstance(rng, VelocityRange) and rng.stop < rng.start:
        raise ConfigError(file, "study.velocities.stop", f"at least start={rng.start}", rng.stop)
    if isinstance(rng, list):
        if not rng:
            raise ConfigError(file, "study.velocities", "a non-empty list of speeds (or a "
                              "mapping start, stop, step)", rng)
        for i, v in enumerate(rng):
            if not 0.0 < v <= 10.0:
                raise ConfigError(file, f"study.velocities[{i}]", "a number in (0.0, 10.0]", v)
    for key in ("configurations", "costs"):
        items = getattr(config.study, key)
        if not items:
            raise ConfigError(file, f"study.{key}", "a non-empty list", items)
    _check_usable(config, file)
    if config.study.variants_only and not config.study.variants:
        raise ConfigError(file, "study.variants_only", "study.variants to name at least one "
                          "variant (there is nothing else to run)", True)
    # each variant's own settings are checked where the study is launched
    # (monoped.variants.study_configs, before any study runs)


# a Dask scheduler's address: [protocol://]host[:port] (inproc:// takes anything after it)
SCHEDULER = re.compile(r"^(?:(?:tcp|tls|ucx|ws|wss)://)?(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+)"
                       r"(?::[0-9]{1,5})?/?$|^inproc://\S+$")


def ipopt_option_sets(solver: SolverConfig) -> list[tuple[str, dict[str, Any]]]:
    """Every set of further Ipopt options a config gives, with its key path:
    ``solver.options`` and each homotopy stage's ``options``."""
    return [("solver.options", solver.options)] + [
        (f"solver.homotopy[{i}].options", stage.options)
        for i, stage in enumerate(solver.homotopy)]


def _check_usable(config: Config, file: str) -> None:
    """Values the types and bounds let through but the code cannot use: an empty
    homotopy or multi-start, a folder path that is empty or holds control characters, a
    Dask scheduler that is no address, a speed, configuration or cost given twice."""
    s = config.solver
    for key, items in (("solver.homotopy", s.homotopy), ("solver.starts", s.starts)):
        if not items:
            raise ConfigError(file, key, "at least one entry", items)
    for key, path in (("study.output", config.study.output),
                      ("output.directory", config.output.directory),
                      *((f"study.basin_from[{i}]", p)
                        for i, p in enumerate(config.study.basin_from))):
        if not path.strip() or not path.isprintable():
            raise ConfigError(file, key, "a folder path (printable, not empty)", path)
    scheduler = config.study.scheduler
    if scheduler is not None and not SCHEDULER.match(scheduler):
        raise ConfigError(file, "study.scheduler", "a Dask scheduler address, e.g. "
                          "tcp://HOST:8786 (or null: the local pool)", scheduler)
    study = config.study
    lists = [("study.configurations", study.configurations), ("study.costs", study.costs),
             ("study.seed_velocities", study.seed_velocities)]
    if isinstance(study.velocities, list):
        lists.append(("study.velocities", study.velocities))
    for key, items in lists:
        seen = [round(x, 9) if isinstance(x, float) else x for x in items]
        twice = next((i for i, x in enumerate(seen) if x in seen[:i]), None)
        if twice is not None:
            raise ConfigError(file, f"{key}[{twice}]", "each value once", items[twice])
    for where, options in ipopt_option_sets(s):
        for key, value in options.items():
            if not key or not key.isprintable() or (isinstance(value, str) and
                                                    not value.isprintable()):
                raise ConfigError(file, f"{where}.{key}", "an Ipopt option name and "
                                  "value (printable)", value)

"""Study variants: the same study under named model choices, each in a sibling folder.

``study.variants`` maps a name to settings ``{dotted key: value}``, the keys as for
``--set`` (``model.damping.hip: rotor_inertia``, ``model.parameters.zeta_alpha: 0.0``), the
values as YAML gives them. Variant NAME of a study whose output is OUT is written to the
sibling folder ``OUT-NAME`` (``results/paper`` -> ``results/paper-zeta0``), so the base
study and its variants sit side by side and ``monoped-opt compare OUT OUT-NAME ...`` reads
them together. Each variant is a study of its own (resumable in its folder as any study):
the base configuration with those keys set, validated like a file, without variants of
its own. Its basin passes also start every point from the base study's certified
optimum there (``study.basin_from``: the base folder, unless the variant sets it), so a
variant's optimum is never only the basin its own sweep followed. ``study.output``,
``study.variants`` and ``study.variants_only`` cannot be set by a variant. With
``study.variants_only`` the base study is not run: its folder holds a study made before
(``configs/claims.yaml``: the paper's), whose record a launch of its variants leaves alone.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

from monoped.config import Config, ConfigError, config_from_dict, config_to_dict

NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+=-]*")
RESERVED = ("study.output", "study.variants", "study.variants_only")


def variant_output(output: str, name: str) -> str:
    """The folder of variant ``name`` of a study written to ``output``: ``output-name``."""
    return f"{output.rstrip('/')}-{name}"


def _set(raw: dict[str, Any], key: str, value: Any, file: str, where: str) -> None:
    node = raw
    parts = key.split(".")
    for part in parts[:-1]:
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ConfigError(file, where, f"{part} to be a mapping", child)
        node = child
    node[parts[-1]] = value


def variant_config(config: Config, name: str, settings: Mapping[str, Any]) -> Config:
    """``config`` with variant ``name``'s settings applied and its own output folder.

    Errors name the variant's key: ``study.variants.NAME.<key>``."""
    file = config.source
    prefix = f"study.variants.{name}"
    if not isinstance(name, str) or not NAME.fullmatch(name):
        raise ConfigError(file, prefix, "a variant name of letters, digits and _ . + = - "
                          "(it names a folder)", name)
    if not isinstance(settings, Mapping) or not settings:
        raise ConfigError(file, prefix, "a non-empty mapping {dotted key: value}", settings)
    raw = config_to_dict(config)
    # the base study's optima are starts of the variant's basin passes (another model's
    # optimum at the same point: a basin the variant's own sweep may have missed)
    raw["study"]["basin_from"] = [*config.study.basin_from, config.study.output]
    for key, value in settings.items():
        where = f"{prefix}.{key}"
        if not isinstance(key, str) or not key or "" in key.split("."):
            raise ConfigError(file, where, "a dotted key, e.g. model.damping.hip", key)
        if key in RESERVED or key.startswith(tuple(r + "." for r in RESERVED)):
            raise ConfigError(file, where, "a key other than " + ", ".join(RESERVED)
                              + " (a variant's output is its sibling folder)", "<reserved>")
        _set(raw, key, value, file, where)
    raw["study"]["variants"], raw["study"]["variants_only"] = {}, False
    raw["study"]["output"] = variant_output(config.study.output, name)
    try:
        return config_from_dict(raw, source=file)
    except ConfigError as err:
        raise ConfigError(file, f"{prefix}.{err.path}", err.expected, err.got) from None


def study_configs(config: Config) -> list[tuple[str | None, Config]]:
    """The studies one launch runs: (None, the base study) unless ``study.variants_only``,
    then (name, config) of each variant in the order given."""
    base: list[tuple[str | None, Config]] = [] if config.study.variants_only else \
        [(None, config)]
    return base + [(name, variant_config(config, name, settings))
                   for name, settings in config.study.variants.items()]


__all__ = ["study_configs", "variant_config", "variant_output"]

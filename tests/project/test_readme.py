"""The README keeps its promises: its Python examples run as printed, every command in it
parses (make targets exist, `monoped-opt` lines pass the CLI's own argparse, scripts
answer --help, install extras exist), every config key it names is in the schema and
every file it names exists. Documentation that cannot rot silently."""

import argparse
import dataclasses
import re
import shlex
import subprocess
import sys
import tomllib
import typing
from pathlib import Path

import pytest

from monoped import config as cfg
from monoped.cli import _parser
from monoped.parameters import FIXED_PARAMETER_NAMES, FREE_PARAMETER_NAMES

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
TEXT = README.read_text()
SECTIONS = ("model", "problem", "solver", "certificate", "study", "output")
# what a run writes where the README names it (not in a clean clone): its default folder
OUTPUTS = ("results/run", "results/v0825", "results/warm")


def fences():
    """(language, body) of every fenced block, and the text outside them."""
    blocks, outside, lang, body = [], [], None, []
    for line in TEXT.splitlines():
        if line.startswith("```"):
            if lang is None:
                lang, body = line[3:].strip(), []
            else:
                blocks.append((lang, "\n".join(body)))
                lang = None
        elif lang is None:
            outside.append(line)
        else:
            body.append(line)
    return blocks, "\n".join(outside)


def code_blocks(lang):
    return [body for kind, body in fences()[0] if kind == lang]


def prose():
    """The README without its fenced blocks."""
    return fences()[1]


def commands():
    """Every command line of the README's sh blocks, comments stripped, split at &&."""
    out = []
    for block in code_blocks("sh"):
        for line in block.splitlines():
            line = line.split(" #")[0].strip()
            out += [part.strip() for part in line.split("&&") if part.strip()]
    return out


def test_readme_python_examples_run():
    """Each ```python block of the README runs to its end (its asserts included)."""
    blocks = code_blocks("python")
    assert blocks, "the README has no python example"
    for code in blocks:
        exec(compile(code, str(README), "exec"), {})


def _make_targets():
    return set(re.findall(r"^([a-z][\w-]*):", (ROOT / "Makefile").read_text(), flags=re.M))


def _extras():
    return set(tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
               ["optional-dependencies"])


def test_every_readme_command_parses():
    """make targets exist; monoped-opt lines parse with the CLI's argparse; python
    scripts answer --help; pytest paths exist; pip extras are in pyproject.toml."""
    cmds = commands()
    assert any(c.startswith("make ") for c in cmds)
    for command in cmds:
        argv = shlex.split(command)
        tool = Path(argv[0]).name
        if tool == "make":
            assert set(argv[1:]) <= _make_targets(), command
        elif tool == "monoped-opt":
            _parser().parse_args(argv[1:])
        elif tool.startswith("python") and argv[1:3] == ["-m", "pytest"]:
            assert all((ROOT / a).exists() for a in argv[3:] if not a.startswith("-")), command
        elif tool.startswith("python"):
            script = ROOT / argv[1]
            assert script.exists(), command
            done = subprocess.run([sys.executable, str(script), "--help"], cwd=ROOT,
                                  capture_output=True, text=True, timeout=120)
            assert done.returncode == 0, (command, done.stderr)
        elif tool in ("pip", "conda"):
            # installs are not run here; the extras they name must exist
            for extra in re.findall(r"\.\[(\w+)\]", command):
                assert extra in _extras(), command
        else:
            pytest.fail(f"the README runs a command this test does not know: {command}")


def test_cli_synopsis_names_real_subcommands_and_options():
    """The command-line synopsis lists exactly the CLI's subcommands, and each line, with
    its placeholders as values, parses with that subcommand's argparse."""
    parser = _parser()
    subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    synopsis = [line for block in code_blocks("") for line in block.splitlines()
                if line.startswith("monoped-opt ")]
    assert sorted(line.split()[1] for line in synopsis) == sorted(subs.choices)
    for line in synopsis:
        argv = [w.strip("[]") for w in line.split()[1:]]
        parser.parse_args([w for w in argv if w and w != "..."])


def _fields(tp):
    """The dataclass behind a field's type (through lists, Optional and unions), if any."""
    for arg in (tp, *typing.get_args(tp), *(a for t in typing.get_args(tp)
                                            for a in typing.get_args(t))):
        if dataclasses.is_dataclass(arg):
            return arg
    return None


def _names_and_values(cls, seen=None):
    """Every field name under a schema dataclass and every Literal value its fields take."""
    seen = set() if seen is None else seen
    names = set()
    for name, tp in typing.get_type_hints(cls).items():
        names.add(name)
        for arg in (tp, *typing.get_args(tp)):
            if typing.get_origin(arg) is typing.Literal:
                names |= {str(v) for v in typing.get_args(arg)}
        inner = _fields(tp)
        if inner is not None and inner not in seen:
            seen.add(inner)
            names |= _names_and_values(inner, seen)
    return names


def resolve(path):
    """True if a dotted config path (``problem.integrator.scheme``) is in the schema."""
    cls = cfg.Config
    for key in path.split("."):
        hints = typing.get_type_hints(cls) if cls is not None else None
        if hints is None:
            return True          # below a free-form mapping (parameters, options)
        if key not in hints:
            return False
        cls = _fields(hints[key])
    return True


def test_config_keys_named_exist_in_the_schema():
    """Every key of the configuration table is a field (or a value) of its section's
    schema, and every dotted config path in the prose resolves."""
    rows = [line for line in TEXT.splitlines()
            if re.match(r"\| `({})` \|".format("|".join(SECTIONS)), line)]
    assert {re.match(r"\| `(\w+)`", r).group(1) for r in rows} == set(SECTIONS)
    params = set(FIXED_PARAMETER_NAMES) | set(FREE_PARAMETER_NAMES)
    for row in rows:
        section = re.match(r"\| `(\w+)`", row).group(1)
        known = _names_and_values(typing.get_type_hints(cfg.Config)[section]) | params
        known |= set(cfg.CONFIGURATIONS)
        for name in re.findall(r"`([^`]+)`", row.split("|", 2)[2]):
            if _path_like(name):
                continue         # a file, checked by test_files_named_exist
            assert name in known, f"configuration table, {section}: {name}"
    pattern = r"(?<![\w/.-])((?:{})\.[a-z_]+(?:\.[a-z_]+)*)(?![\w(])".format("|".join(SECTIONS))
    for block in [prose(), *code_blocks("sh"), *code_blocks("")]:
        for path in re.findall(pattern, block):
            if path.endswith((".py", ".md", ".json")):
                continue         # a module (`study.py`) or a file (`study.json`), not a key
            assert resolve(path), f"config key {path} is not in the schema"


def _path_like(token):
    if " " in token or token.startswith(("-", "http")) or "<" in token or "*" in token:
        return False
    if re.fullmatch(r"(PEA|SEA)/(PEA|SEA)", token):
        return False
    return "/" in token          # a bare name (`comparison.md`) is a file inside a folder


def test_files_named_exist():
    """Every file or folder the README names (in backticks, links or commands) exists,
    except the outputs a command writes and placeholders (DIR/...)."""
    tokens = []
    for span in re.findall(r"`([^`\n]+)`", prose()):
        tokens += span.split()
    tokens += re.findall(r"\]\(([^)#]+)\)", TEXT)
    for command in commands():
        tokens += shlex.split(command)[1:]
    checked = 0
    for token in tokens:
        token = token.strip("(),;'")
        if not _path_like(token) or token.split("/")[0].isupper() or \
                token.startswith(OUTPUTS):
            continue
        checked += 1
        assert (ROOT / token).exists(), f"the README names {token}, which does not exist"
    assert checked > 10


def test_readme_stays_a_users_page():
    """The README stays short (about 250 lines); history goes to CHANGELOG.md, reasoning
    to docs/design.md, measurements to docs/performance.md."""
    assert len(TEXT.splitlines()) <= 260
    assert "Exit status" in TEXT and "## Install" in TEXT and "## Configuration" in TEXT

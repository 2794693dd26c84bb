"""monoped.studyfolder is the one owner of an output folder's file names and of the point
layout: its paths are those the study has always written, it finds the point folders
that exist, and no other module of monoped spells a file name itself."""

from __future__ import annotations

import ast
from pathlib import Path

from monoped import studyfolder
from monoped.studyfolder import PointFolder, StudyFolder

ROOT = Path(__file__).resolve().parents[2]
OWNER = ROOT / "monoped" / "studyfolder.py"
# every file a study or a run writes (the owner's constants must name these and no more)
FILE_NAMES = {"result.json", "motion.json", "attempts.json", "trajectory.npz", "index.csv",
              "summary.json", "timing.json", "study.json", "config.resolved.json",
              "config.resolved.yaml"}


def _docstrings(tree: ast.AST) -> set[int]:
    """The ids of the string constants that are documentation: every string standing
    alone as a statement (a module's, class's or function's docstring, or one after an
    attribute)."""
    return {id(node.value) for node in ast.walk(tree) if isinstance(node, ast.Expr)
            and isinstance(node.value, ast.Constant) and isinstance(node.value.value, str)}


def _names_a_file(text: str) -> bool:
    """Is ``text`` one of the file names, alone or as a path's last part ("*/v*/x")?"""
    return any(text == name or text.endswith("/" + name) for name in FILE_NAMES)


def spelled_file_names(source: str) -> list[tuple[int, str]]:
    """(line, text) of every string constant of ``source`` outside its docstrings that
    names one of the files (a prose message mentioning one, "(index.csv)", does not)."""
    tree = ast.parse(source)
    docs = _docstrings(tree)
    return [(node.lineno, node.value) for node in ast.walk(tree)
            if isinstance(node, ast.Constant) and isinstance(node.value, str)
            and id(node) not in docs and _names_a_file(node.value)]


def test_the_owner_names_every_file():
    constants = {v for k, v in vars(studyfolder).items() if k.endswith("_FILE")}
    assert constants == FILE_NAMES


def test_the_scan_finds_a_spelled_name_and_passes_docstrings_and_prose():
    source = ('"""Writes result.json."""\n'
              'def f(folder):\n'
              '    """Reads "index.csv"."""\n'
              '    msg = "a study folder (index.csv)"\n'
              '    return folder / "index.csv", f"{folder}/motion.json", msg\n')
    assert spelled_file_names(source) == [(5, "index.csv"), (5, "/motion.json")]


def test_no_module_but_the_owner_spells_a_file_name():
    hits = [f"{file.relative_to(ROOT)}:{line}: {text!r}"
            for file in sorted((ROOT / "monoped").rglob("*.py")) if file != OWNER
            for line, text in spelled_file_names(file.read_text())]
    assert hits == []


def test_a_point_folder_is_where_the_study_has_always_put_it(tmp_path):
    from monoped.study import point_dir

    point = StudyFolder(tmp_path).point("PEA/SEA", "positive_motor_work", 1.025)
    assert point.path == tmp_path / "pea_sea_positive_motor_work" / "v1.025"
    assert point_dir(tmp_path, "PEA/SEA", "positive_motor_work", 1.025) == point.path
    assert (point.result, point.motion, point.attempts, point.trajectory) == tuple(
        point.path / n for n in ("result.json", "motion.json", "attempts.json",
                                 "trajectory.npz"))
    assert point.point == ("PEA/SEA", "positive_motor_work", 1.025)
    assert StudyFolder.of_point(point.path) == StudyFolder(tmp_path)
    study = StudyFolder(tmp_path)
    assert (study.index, study.summary, study.timing, study.identity,
            study.resolved_config) == tuple(tmp_path / n for n in (
                "index.csv", "summary.json", "timing.json", "study.json",
                "config.resolved.json"))


def test_points_are_the_point_folders_that_exist(tmp_path):
    study = StudyFolder(tmp_path)
    made = [study.point("PEA/SEA", "positive_motor_work", 0.3),
            study.point("SEA/SEA", "electrical_losses", 1.825)]
    for point in made:
        point.path.mkdir(parents=True)
    chain = made[0].path.parent
    (chain / "v0.30").mkdir()                    # not a speed as the study writes one
    (chain / "vfast").mkdir()                    # not a speed
    (chain / "v0.400").write_text("")            # a file, not a folder
    (tmp_path / "pea_sea_no_such_cost" / "v0.300").mkdir(parents=True)
    found = sorted(study.points(), key=lambda p: p.point)
    assert found == sorted(made, key=lambda p: p.point)
    assert all(isinstance(p, PointFolder) for p in found)

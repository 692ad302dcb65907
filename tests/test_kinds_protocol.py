"""Every kind a kind like the others: the same recipe, the core's hooks only, named nowhere else.

The 3-RRR, the 3-RPR and the five-bar are :class:`planar_pm.robots._kind.Kind`
classes; what a kind overrides of :class:`planar_pm.ParallelRobot` is one of
the hooks of :mod:`planar_pm.core.hooks` (or its constructor and records, or
for the paper's 3-RRR one of its paper-form methods); and no module outside
:mod:`planar_pm.robots` compares anything with a kind's name.
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

import planar_pm as pp
from planar_pm.core.hooks import HOOK_NAMES, Hooks
from planar_pm.core.robot import ParallelRobot
from planar_pm.robots import KIND_CLASSES, kind_class, kind_file_name
from planar_pm.robots._kind import Kind, KindModule
from planar_pm.robots.rrr3.robot import PAPER_FORM

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "planar_pm"
#: What a kind defines besides hooks: construction and its record.
RECORDS = {"__init__", "__repr__", "__doc__", "__module__", "kind", "spec", "from_urdf"}


@pytest.mark.parametrize("name", list(KIND_CLASSES))
def test_every_kind_follows_the_same_recipe(name):
    cls = kind_class(name)
    assert issubclass(cls, ParallelRobot) and isinstance(cls, Kind)
    assert cls.kind == name
    assert isinstance(cls.module, KindModule)
    assert cls.module.URDF_PATH.name == kind_file_name(name)
    assert cls.default_preset in ("paper", "demo") and isinstance(cls.start_label, str)
    robot = cls.default()
    assert isinstance(robot, Hooks) and isinstance(robot.params, cls.params_type)
    again = cls.from_params(cls.params_type.default())  # the 3-RRR's default: its file
    assert type(again) is cls and again.nq == robot.nq and again.params == cls.params_type.default()


def test_only_the_paper_kind_has_the_paper_presets():
    assert [k for k in KIND_CLASSES if kind_class(k).default_preset == "paper"] == ["3-RRR"]
    assert kind_class("3-RRR").start_label == "A0"


@pytest.mark.parametrize("name", list(KIND_CLASSES))
def test_a_kind_overrides_hooks_only(name):
    """What a kind's classes define that the generic robot has too: hooks, records,
    and for the 3-RRR its paper-form methods (planar_pm.robots.rrr3.robot.PAPER_FORM)."""
    cls = kind_class(name)
    own = set()
    for base in cls.__mro__:
        if base is ParallelRobot or not issubclass(base, ParallelRobot):
            continue
        own |= {n for n in vars(base) if n in vars(ParallelRobot)}
    allowed = HOOK_NAMES | RECORDS | (set(PAPER_FORM) if name == "3-RRR" else set())
    assert own - allowed == set(), f"{name} overrides more than the hooks"
    assert own & HOOK_NAMES, name  # and it does use some


def test_every_hook_has_a_generic_implementation():
    assert HOOK_NAMES <= set(dir(ParallelRobot))
    stem = ROOT / "urdf" / "five_bar"
    generic = ParallelRobot.from_urdf(f"{stem}.urdf", f"{stem}.yaml")
    assert isinstance(generic, Hooks)
    q = generic.home_configuration
    assert np.array_equal(generic.to_pinocchio(q), q) and generic.to_pinocchio(q) is not q
    assert generic._configuration_at(q[generic.active_index], generic.home_pose) is None
    assert generic._modes((1, -1)) == (1, -1)


def test_a_kinds_own_files_load_as_that_kind_only_for_the_3rrr():
    for name in KIND_CLASSES:
        stem = ROOT / "urdf" / kind_file_name(name)
        robot = pp.load_robot(stem)
        assert type(robot) is (kind_class(name) if name == "3-RRR" else ParallelRobot)


def _kind_constants(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [
        (node.lineno, node.value)
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant) and node.value in KIND_CLASSES
    ]


def test_no_module_outside_the_robots_names_a_kind():
    """No string constant equal to a kind's name outside planar_pm/robots (prose in
    docstrings and help texts may mention them), and no isinstance of a kind class:
    the code asks the kind's attributes and the core's hooks instead."""
    found = []
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE)
        if rel.parts[0] == "robots" or rel == Path("__init__.py"):
            continue
        found += [(str(rel), line, value) for line, value in _kind_constants(path)]
        text = path.read_text(encoding="utf-8")
        for cls in ("RRR3Robot", "RPR3Robot", "FiveBarRobot"):
            assert f"isinstance(robot, {cls})" not in text and f", {cls})" not in text, rel
    assert found == []


def test_the_check_would_see_a_kind_named():
    """The test above can fail: it finds the name in a comparison."""
    src = ROOT / "tests" / "_tmp_kind_named.py"
    try:
        src.write_text('def f(robot):\n    return robot.kind == "3-RRR"\n', encoding="utf-8")
        assert _kind_constants(src) == [(2, "3-RRR")]
    finally:
        src.unlink()


def test_one_singularity_record_with_the_papers_measures_in_it():
    """The 3-RRR's margins are the generic record; its paper measures ride in ``kind``."""
    r = pp.load_robot("3-RRR")
    q = r.start_configuration(r.defaults.start)
    m = r.singularity_margins(q)
    generic = ParallelRobot.singularity_margins(r, q)
    assert (m.parallel, m.serial) == (generic.parallel, generic.serial)
    paper = r.singularity_measures(r.from_pinocchio(q))
    assert np.array_equal(m.kind.serial, paper.serial) and m.kind.parallel == paper.parallel
    other = pp.load_robot("five-bar")
    assert other.singularity_margins(other.home_configuration).kind is None

"""The checked-in generated files are the same on every CPU (issue 20).

Every file ``make urdf`` writes is regenerated here and compared with the
checked-in one number by number, to one unit of the last digit written
(:func:`planar_pm._generated.generated_text_differences`), and everything
else as text; no computed float is written with more than
:data:`planar_pm._generated.FILE_DIGITS` significant digits. ``make
test-dispatch`` (run by ``.ci/run``) runs this module, and every other test
marked ``generated_numbers``, once more with numpy's CPU-specific kernels
disabled.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import planar_pm as pp
from planar_pm._generated import (
    FILE_DIGITS,
    digits_beyond,
    format_float,
    generated_text_differences,
    round_float_tokens,
)

pytestmark = pytest.mark.generated_numbers

URDF_DIR = Path(__file__).resolve().parent.parent / "urdf"
#: A robot loaded from its rounded files closes its loops to this [m] at the
#: kind's closed-form poses.
ROUND_TRIP_TOL = 1e-12


def _regenerated(tmp_path: Path) -> dict[str, str]:
    """Every kind's files as ``make urdf`` writes them: path under urdf/ -> text."""
    out = {}
    for name in pp.robots.KINDS:
        for path in pp.robots.write_kind_files(name, tmp_path / pp.robots.kind_file_name(name)):
            out[path.relative_to(tmp_path).as_posix()] = path.read_text(encoding="utf-8")
    return out


def test_every_checked_in_generated_file_equals_its_regeneration(tmp_path):
    regenerated = _regenerated(tmp_path)
    checked_in = {
        p.relative_to(URDF_DIR).as_posix()
        for p in URDF_DIR.rglob("*")
        if p.is_file() and p.suffix in {".urdf", ".yaml", ".stl"}
    }
    assert checked_in == set(regenerated), (
        "urdf/ holds files make urdf does not write, or lacks some"
    )
    for rel, text in regenerated.items():
        diffs = generated_text_differences((URDF_DIR / rel).read_text(encoding="utf-8"), text)
        assert not diffs, f"urdf/{rel} is stale (regenerate with make urdf): {diffs}"


def test_no_computed_float_is_written_with_more_than_the_stated_digits(tmp_path):
    for rel, text in _regenerated(tmp_path).items():
        assert not digits_beyond(text), f"{rel}: {digits_beyond(text)[:5]}"
        checked_in = (URDF_DIR / rel).read_text(encoding="utf-8")
        assert not digits_beyond(checked_in), f"urdf/{rel}: {digits_beyond(checked_in)[:5]}"


@pytest.mark.parametrize("name", list(pp.robots.KINDS))
def test_the_rounded_files_still_close_the_loops(name, tmp_path):
    """Write, read, use: the robot from its files closes its loops at the kind's poses."""
    path = pp.robots.write_kind_files(name, tmp_path / pp.robots.kind_file_name(name))[0]
    from_files = pp.load_robot(path)
    kind = pp.load_robot(name)
    rng = np.random.default_rng(20)
    for _ in range(10):
        X = kind.home_pose + 0.02 * rng.standard_normal(kind.task_dim)
        q = kind.pose_configuration(X)  # the kind's closed forms, from its parameters
        residual = np.abs(from_files.loop_residual(q)).max()
        assert residual <= ROUND_TRIP_TOL, f"{name} at {X}: {residual:.2e}"


def test_format_float_rounds_and_reads_back():
    assert FILE_DIGITS == 14
    assert format_float(-1.7753447316754487) == "-1.7753447316754"
    assert format_float(-1.7753447316754478) == "-1.7753447316754"  # the other CPU's bits
    assert format_float(0.2 * np.cos(np.pi / 2)) == "0.0"  # 1.2e-17, a zero's noise
    assert format_float(-0.0) == "0.0"
    assert format_float(-0.9999999999999999) == "-1.0"
    assert format_float(1e-5) == "1.0e-05"  # YAML 1.1 reads 1e-05 as a string
    assert format_float(0.125) == "0.125"  # data stays exact
    for x in np.random.default_rng(3).standard_normal(200) * 10.0 ** np.arange(-6, 14).repeat(10):
        assert float(format_float(x)) == pytest.approx(x, rel=10.0 ** (1 - FILE_DIGITS))


def test_round_float_tokens_leaves_names_integers_and_versions():
    text = 'leg1_tip xyz="0.17320508075688779 -0.09999999999999995 0" v0.2.0 1e3 12'
    assert round_float_tokens(text) == 'leg1_tip xyz="0.17320508075689 -0.1 0" v0.2.0 1000.0 12'


def test_the_comparison_allows_one_last_digit_and_nothing_else():
    assert generated_text_differences("a 0.123456789012 b\n", "a 0.123456789013 b\n") == []
    assert generated_text_differences("a 0.123456789012\n", "a 0.123456789014\n")
    assert generated_text_differences("leg1 0.5\n", "leg2 0.5\n")
    assert generated_text_differences("1.5e-07\n", "1.6e-07\n") == []
    assert generated_text_differences("1.5e-07\n", "1.7e-07\n")
    assert generated_text_differences("x\n", "x\ny\n") == ["1 lines, expected 2"]

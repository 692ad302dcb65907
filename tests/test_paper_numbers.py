"""The paper's published numbers, pinned before the generic core: 3 s of every preset.

``tests/data/paper_metrics_3s.json`` was recorded from the code before the
generic-core refactor (``studies/paper_numbers.py --record --duration 3``);
every later change must reproduce each metric to 1e-9 relative. The 20 s
record (the README's tables) is checked by ``studies/paper_numbers.py --check``.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

#: Computed numbers against a record: run again with numpy's kernels disabled.
pytestmark = pytest.mark.generated_numbers

ROOT = Path(__file__).resolve().parent.parent


def _module():
    spec = importlib.util.spec_from_file_location(
        "paper_numbers", ROOT / "studies" / "paper_numbers.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_paper_numbers_3s_unchanged():
    mod = _module()
    expected = json.loads(mod.record_path(3.0).read_text())
    assert set(expected) == {"paper", "authors", "model_error"}
    found = mod.compute(3.0)
    bad = mod.compare(found, expected)
    assert not bad, "\n".join(bad[:20])


def test_compare_detects_a_change():
    mod = _module()
    expected = {"p": {"ctc/all": {"joint_rms": [1.0, 2.0]}}}
    found = {"p": {"ctc/all": {"joint_rms": [1.0, 2.0 * (1 + 1e-8)]}}}
    assert mod.compare(found, expected) and not mod.compare(expected, expected)

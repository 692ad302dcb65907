"""Friction of eq. 63: values, smoothing, validation."""

from __future__ import annotations

import numpy as np
import pytest

import planar_pm as pp


def test_paper_values():
    f = pp.Friction.paper()
    np.testing.assert_allclose(f.torque([1.0, -2.0, 0.0]), [0.9, -1.3, 0.0])


def test_authors_smoothed_sign():
    f = pp.Friction.authors()
    assert (f.coulomb, f.viscous, f.smoothing) == (0.4, 0.5, 0.01)
    np.testing.assert_allclose(f.torque([0.005, -1.0, 0.0]), [0.2 + 0.0025, -0.9, 0.0])


def test_open_chain_vector_and_power():
    f = pp.Friction.paper()
    F_o = f.open_chain([1.0, 0.0, -1.0])
    np.testing.assert_allclose(F_o, [0.9, 0, -0.9, 0, 0, 0, 0, 0, 0])
    rng = np.random.default_rng(0)
    for _ in range(100):
        assert f.power(rng.normal(size=3)) >= 0.0
    assert pp.Friction.none().power([1.0, 2.0, 3.0]) == 0.0


@pytest.mark.parametrize("kw", [{"coulomb": -0.1}, {"viscous": float("nan")}, {"smoothing": "x"}])
def test_validation(kw):
    match = "must be >= 0 and finite|expected a number"
    with pytest.raises(pp.InvalidParametersError, match=match):
        pp.Friction(**kw)

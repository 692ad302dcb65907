"""RRR3Params: Table 1, validation, copies."""

from __future__ import annotations

import math

import pytest

import planar_pm as pp


def test_paper_values_are_table_1():
    p = pp.RRR3Params.paper()
    assert p.l1 == (0.4,) * 3 and p.l2 == (0.6,) * 3 and p.l3 == (0.2,) * 3
    assert p.lc1 == (0.2,) * 3 and p.lc2 == (0.3,) * 3
    assert p.m1 == (5.12,) * 3 and p.m2 == (7.39,) * 3 and p.mp == 3.84
    assert p.I1 == (0.091,) * 3 and p.I2 == (0.267,) * 3 and p.Ip == 0.065
    assert p.base == ((0.0, 0.0), (1.0, 0.0), (0.5, math.sqrt(3) / 2))
    assert p.psi == pytest.approx((7 * math.pi / 6, 11 * math.pi / 6, math.pi / 2))
    assert p.is_symmetric()


def test_scalars_broadcast_to_three_legs():
    p = pp.RRR3Params.paper().replace(l1=0.45)
    assert p.l1 == (0.45, 0.45, 0.45)
    q = p.replace(m1=(5.0, 5.1, 5.2))
    assert q.m1 == (5.0, 5.1, 5.2)
    assert not q.is_symmetric()


@pytest.mark.parametrize(
    ("change", "pattern"),
    [
        (
            {"l1": -0.4},
            r"invalid parameter 'l1' .* must be positive and finite \(leg 1\), got -0.4",
        ),
        ({"m2": (7.0, 0.0, 7.0)}, r"'m2' .* \(leg 2\), got 0.0"),
        ({"mp": float("nan")}, r"'mp' .* must be positive and finite, got nan"),
        ({"Ip": -1.0}, r"'Ip' .* got -1.0"),
        ({"lc1": 0.5}, r"'lc1' .* 0 <= lc1 <= l1 \(leg 1: lc1 = 0.5, l1 = 0.4\)"),
        ({"lc2": -0.1}, r"'lc2' .* 0 <= lc2 <= l2"),
        ({"l2": (0.6, 0.6)}, r"'l2' .* expected three values, one per leg, got 2"),
        ({"psi": "abc"}, r"'psi' .* expected a number or three numbers"),
        ({"psi": (0.0, float("inf"), 1.0)}, r"'psi' .* must be finite \(leg 2\)"),
        ({"base": ((0, 0), (1, 0))}, r"'base' .* expected three \(x, y\) base points"),
        ({"base": ((0, 0), (1, 0), (float("nan"), 1))}, r"'base' .* must be finite"),
        ({"mp": "heavy"}, r"'mp' = 'heavy': expected a number"),
    ],
)
def test_validation(change, pattern):
    with pytest.raises(pp.InvalidParametersError, match=pattern) as info:
        pp.RRR3Params.paper().replace(**change)
    assert info.value.field == next(iter(change))


def test_replace_unknown_field_lists_the_choices():
    with pytest.raises(pp.InvalidParametersError, match=r"unexpected keyword.*Available: base, l1"):
        pp.RRR3Params.paper().replace(length=1.0)


def test_with_payload():
    p = pp.RRR3Params.paper().with_payload(1.5, 0.01)
    assert p.mp == pytest.approx(5.34) and p.Ip == pytest.approx(0.075)
    with pytest.raises(pp.InvalidParametersError, match="'mass' = -1.0: payload must be >= 0"):
        pp.RRR3Params.paper().with_payload(-1.0)


def test_frozen():
    p = pp.RRR3Params.paper()
    with pytest.raises(AttributeError):
        p.l1 = (1.0, 1.0, 1.0)  # type: ignore[misc]


def test_table_rows():
    rows = pp.RRR3Params.paper().table()
    assert ("m1", "mass of link 1", "5.12", "kg") in rows
    assert len(rows) == 13


def test_array_rejects_unknown_name():
    with pytest.raises(pp.InvalidParametersError, match="not a per-leg parameter. Available: l1"):
        pp.RRR3Params.paper().array("mass")


def test_with_scaled_masses():
    p = pp.RRR3Params.paper().with_scaled_masses(1.5)
    assert p.m1[0] == pytest.approx(7.68) and p.I2[2] == pytest.approx(0.4005)
    assert p.mp == 3.84
    with pytest.raises(pp.InvalidParametersError, match="'factor' = 0.0: must be > 0"):
        pp.RRR3Params.paper().with_scaled_masses(0.0)

import math

import pytest

from ftlog.core.units import factor, parse_quantity, parse_unit_map, quantity_of_unit
from ftlog.errors import SchemaError


@pytest.mark.parametrize(
    ("quantity", "unit", "expected"),
    [
        ("length", "mm", 1e-3),
        ("length", " MM ", 1e-3),
        ("torque", "N m", 1.0),
        ("torque", "N·m", 1.0),
        ("torque", "N*mm", 1e-3),
        ("angle", "deg", math.pi / 180),
        ("time", "µs", 1e-6),
        ("force", "kN", 1e3),
    ],
)
def test_factor_spellings(quantity, unit, expected):
    assert factor(quantity, unit) == pytest.approx(expected)


def test_unknown_unit_names_the_known_ones():
    with pytest.raises(SchemaError, match=r"unknown length unit 'furlong'; known: .*mm"):
        factor("length", "furlong")
    with pytest.raises(SchemaError, match="unknown force unit"):
        parse_unit_map("F=parsec")


def test_parse_unit_map_accepts_channel_letters():
    assert parse_unit_map("P=mm, A=deg,t=ms,M=Nmm") == {
        "length": "mm",
        "angle": "deg",
        "time": "ms",
        "torque": "Nmm",
    }
    with pytest.raises(SchemaError, match="not quantity=unit"):
        parse_unit_map("mm")


def test_parse_quantity_with_suffix():
    assert parse_quantity("1.5mm", "length") == pytest.approx(0.0015)
    assert parse_quantity("-5 deg", "angle") == pytest.approx(-math.radians(5))
    assert parse_quantity("0.002", "length") == 0.002
    with pytest.raises(SchemaError, match="not a number"):
        parse_quantity("left", "length")


def test_quantity_of_unit():
    assert quantity_of_unit("radian") == "angle"
    assert quantity_of_unit("N m") == "torque"
    assert quantity_of_unit("counts") is None

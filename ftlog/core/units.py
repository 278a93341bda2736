"""Unit names and factors to SI: the one place where a source's units become N, N·m, m, rad, s."""

from __future__ import annotations

import math
import re

from ftlog.errors import SchemaError

# Quantity -> {unit spelling (normalized) -> factor to the SI unit}.
FACTORS: dict[str, dict[str, float]] = {
    "force": {"n": 1.0, "kn": 1e3, "mn": 1e-3, "lbf": 4.4482216152605, "kgf": 9.80665},
    "torque": {
        "nm": 1.0,
        "nmm": 1e-3,
        "mnm": 1e-3,
        "kncm": 10.0,
        "ncm": 1e-2,
        "lbfin": 0.1129848290276167,
        "lbfft": 1.3558179483314004,
    },
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "in": 0.0254, "ft": 0.3048},
    "angle": {
        "rad": 1.0,
        "radian": 1.0,
        "radians": 1.0,
        "deg": math.pi / 180.0,
        "degree": math.pi / 180.0,
        "degrees": math.pi / 180.0,
    },
    "time": {"s": 1.0, "sec": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9},
}
SI_NAMES = {"force": "N", "torque": "N·m", "length": "m", "angle": "rad", "time": "s"}
# Channel letters a user may write instead of the quantity: --units P=mm,A=deg.
ALIASES = {
    "f": "force",
    "m": "torque",
    "t": "time",
    "p": "length",
    "a": "angle",
    "position": "length",
    "moment": "torque",
    "rotation": "angle",
}


def normalize_unit(text: str) -> str:
    """Fold the spellings of a unit into one key: 'N m', 'N*m', 'N.m', 'N·m' -> 'nm'; 'µs' -> 'us'."""
    folded = text.strip().lower().replace("µ", "u").replace("μ", "u")
    return re.sub(r"[\s*·.\-_]", "", folded)


def factor(quantity: str, unit: str) -> float:
    """Return the factor that turns a value in `unit` into the SI unit of `quantity`."""
    table = FACTORS.get(quantity)
    if table is None:
        raise SchemaError(f"unknown quantity {quantity!r}; known: {', '.join(FACTORS)}")
    key = normalize_unit(unit)
    if key not in table:
        raise SchemaError(f"unknown {quantity} unit {unit!r}; known: {', '.join(sorted(table))}")
    return table[key]


def quantity_of_unit(unit: str) -> str | None:
    """Return the quantity a unit measures ('mm' -> 'length'), or None when it is not known."""
    key = normalize_unit(unit)
    for quantity, table in FACTORS.items():
        if key in table:
            return quantity
    return None


def parse_unit_map(text: str) -> dict[str, str]:
    """Parse 'quantity=unit,...' into {quantity: unit}, checking every name."""
    given: dict[str, str] = {}
    for raw_item in text.split(","):
        item = raw_item.strip()
        if not item:
            continue
        if "=" not in item:
            raise SchemaError(f"units item {item!r} is not quantity=unit (e.g. length=mm)")
        name, unit = (part.strip() for part in item.split("=", 1))
        quantity = ALIASES.get(name.lower(), name.lower())
        factor(quantity, unit)
        given[quantity] = unit
    return given


def parse_quantity(text: str, quantity: str) -> float:
    """Parse a number with an optional unit suffix ('1.5mm', '5 deg', '0.002') into SI."""
    match = re.fullmatch(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(\S*)\s*", text)
    if match is None:
        raise SchemaError(f"{text!r} is not a number (with an optional unit, e.g. 1.5mm)")
    value, unit = float(match.group(1)), match.group(2)
    if not unit:
        return value
    return value * factor(quantity, unit)

"""Pose helpers: yaw from quaternions, rotation matrices and roll/pitch/yaw, and resampling onto F/T times."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from ftlog.core.units import parse_quantity
from ftlog.errors import OptionsError, SchemaError

Array = npt.NDArray[Any]


def yaw_from_quaternion(x: Array, y: Array, z: Array, w: Array) -> Array:
    """Return the rotation about z (rad) of unit quaternions (x, y, z, w)."""
    yaw: Array = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return yaw


def yaw_from_matrix(r11: Array, r21: Array) -> Array:
    """Return the rotation about z (rad) from the first column of rotation matrices."""
    return np.arctan2(r21, r11)


def resample(
    times: Array, values: Array, at: Array, *, angle: bool = False, max_gap: float = np.inf
) -> Array:
    """Interpolate `values` known at `times` onto `at`, linearly; NaN outside the known span.

    With `angle`, values are unwrapped first so that the interpolation takes the short way
    round, and the result is wrapped back into (-pi, pi]. Where the two known times around a
    point are more than `max_gap` apart, the point is NaN: nothing is drawn across a pause.
    """
    known = np.isfinite(values) & np.isfinite(times)
    times, values = times[known], values[known]
    out = np.full(len(at), np.nan)
    if len(times) == 0:
        return out
    order = np.argsort(times, kind="stable")
    times, values = times[order], values[order]
    if angle:
        values = np.unwrap(values)
    inside = (at >= times[0]) & (at <= times[-1])
    if np.isfinite(max_gap) and len(times) > 1:
        after = np.clip(np.searchsorted(times, at, side="left"), 1, len(times) - 1)
        inside &= (
            (times[after] - times[after - 1] <= max_gap) | (at == times[after]) | (at == times[after - 1])
        )
    out[inside] = np.interp(at[inside], times, values)
    if angle:
        out[inside] = np.angle(np.exp(1j * out[inside]))
    return out


def parse_hole_pose(text: str) -> tuple[float, float, float, float]:
    """Parse 'x,y,z,yaw' (lengths in m unless a unit is given, yaw in rad unless e.g. '90deg')."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 4:
        raise OptionsError(f"--hole-pose {text!r}: give x,y,z,yaw (e.g. 0.4,0.1,0.02,90deg)")
    try:
        x, y, z = (parse_quantity(p, "length") for p in parts[:3])
        yaw = parse_quantity(parts[3], "angle")
    except SchemaError as exc:
        raise OptionsError(f"--hole-pose {text!r}: {exc}") from exc
    return x, y, z, yaw


def relative_to_hole(columns: dict[str, Array], hole: tuple[float, float, float, float]) -> dict[str, Array]:
    """Return Px Py Pz Az expressed in the hole's frame (translated, then turned by -yaw about z)."""
    x, y, z, yaw = hole
    dx, dy = columns["Px"] - x, columns["Py"] - y
    cos, sin = np.cos(yaw), np.sin(yaw)
    return {
        "Px": cos * dx + sin * dy,
        "Py": -sin * dx + cos * dy,
        "Pz": columns["Pz"] - z,
        "Az": np.angle(np.exp(1j * (columns["Az"] - yaw))),
    }

"""Column names to schema channels: tokenizing headers, grouping them by topic or object, picking one."""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from ftlog.core.schema import FORCE, POSITION, TORQUE, WRENCH
from ftlog.core.units import quantity_of_unit
from ftlog.errors import FormatError

_TOKEN = re.compile(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+|\d+|%")
_UNIT = re.compile(r"\s*[\(\[]([^\)\]]*)[\)\]]\s*$")
# Tokens that name structure, not a stream: stripped from the end (and start) of a group.
_STRUCTURAL = {
    "wrench",
    "pose",
    "position",
    "orientation",
    "field",
    "header",
    "transform",
    "msg",
    "%",
    "value",
    "values",
}
_AXES = ("x", "y", "z")

# Channel suffixes as token tuples -> channel name. Longest suffixes are tried first.
_SUFFIXES: dict[tuple[str, ...], str] = {}
for _i, _axis in enumerate(_AXES):
    for _word in ("force", "forces", "f"):
        _SUFFIXES[(_word, _axis)] = FORCE[_i]
    _SUFFIXES[("f" + _axis,)] = FORCE[_i]
    for _word in ("torque", "torques", "moment", "moments", "tau", "t", "m"):
        _SUFFIXES[(_word, _axis)] = TORQUE[_i]
    _SUFFIXES[("t" + _axis,)] = TORQUE[_i]
    _SUFFIXES[("m" + _axis,)] = TORQUE[_i]
    _SUFFIXES[("tau" + _axis,)] = TORQUE[_i]
    for _word in ("position", "pos", "translation", "p"):
        _SUFFIXES[(_word, _axis)] = POSITION[_i]
    _SUFFIXES[("p" + _axis,)] = POSITION[_i]
    _SUFFIXES[(_axis,)] = POSITION[_i]
for _axis in ("x", "y", "z", "w"):
    for _word in ("orientation", "rotation", "quaternion", "q"):
        _SUFFIXES[(_word, _axis)] = "q" + _axis
    _SUFFIXES[("q" + _axis,)] = "q" + _axis
# q0..q3 with the scalar first (q0 = w), as in q0, qx, qy, qz; a bare w is the scalar of x, y, z.
for _k, _name in enumerate(("qw", "qx", "qy", "qz")):
    _SUFFIXES[("q", str(_k))] = _name
_SUFFIXES[("w",)] = "qw"
for _row in "123":
    for _col in "123":
        _SUFFIXES[("r", _row + _col)] = f"r{_row}{_col}"
_SUFFIXES.update(
    {
        ("roll",): "roll",
        ("pitch",): "pitch",
        ("yaw",): "yaw",
        ("az",): "Az",
        ("theta",): "Az",
        ("heading",): "Az",
        ("time",): "time",
        ("t",): "time",
        ("timestamp",): "time",
        ("stamp",): "time",
        ("time", "stamp"): "time",
        ("header", "stamp"): "stamp",
        ("cont",): "cont",
        ("counter",): "cont",
        ("seq",): "cont",
        ("frame", "id"): "frame",
        ("trial",): "trial",
        ("trial", "id"): "trial",
        ("episode",): "trial",
        ("run", "id"): "trial",
    }
)
_MAX_SUFFIX = max(len(k) for k in _SUFFIXES)
QUATERNION = ("qx", "qy", "qz", "qw")
RPY = ("roll", "pitch", "yaw")
MATRIX = tuple(f"r{r}{c}" for r in "123" for c in "123")
ORIENTATION = ("Az", *QUATERNION, *RPY, *MATRIX)
MAP_TARGETS = ("t", "cont", *WRENCH, *POSITION, *ORIENTATION, "frame", "trial")
QUANTITY = {
    **dict.fromkeys(FORCE, "force"),
    **dict.fromkeys(TORQUE, "torque"),
    **dict.fromkeys(POSITION, "length"),
    "Az": "angle",
    "roll": "angle",
    "pitch": "angle",
    "yaw": "angle",
    "time": "time",
    "t": "time",
    "stamp": "time",
}


@dataclass(frozen=True)
class Column:
    """One header cell: its name as written, the unit in its brackets, and what it means."""

    name: str
    unit: str | None
    group: str  # display name of the stream: '/netft_data', 'objectRight', '' for none
    channel: str | None  # Fx..Mz, Px..Pz, Az, qx..qw, roll/pitch/yaw, r11..r33, time, cont, ...


@dataclass
class Group:
    """Channels of one stream (topic, object) in a CSV: channel -> column name."""

    name: str
    channels: dict[str, str] = field(default_factory=dict)

    def has_wrench(self) -> bool:
        """Return True when all six F/T channels are present."""
        return all(c in self.channels for c in WRENCH)

    def pose_channels(self) -> list[str]:
        """Return the pose channels present (position and orientation)."""
        return [c for c in (*POSITION, *ORIENTATION) if c in self.channels]

    def orientation(self) -> str | None:
        """Return the orientation kind present: 'Az', 'quaternion', 'rpy', 'matrix' or None."""
        if "Az" in self.channels:
            return "Az"
        if all(c in self.channels for c in QUATERNION):
            return "quaternion"
        if "yaw" in self.channels:
            return "rpy"
        if all(c in self.channels for c in ("r11", "r21")):
            return "matrix"
        return None


def tidy_channels(channels: dict[str, str]) -> dict[str, str]:
    """Return a group's channels with its quaternion made whole, or left out when it is partial.

    `w, x, y, z` alone are a quaternion, not a position and a scalar; three of q0..q3 (say a
    robot's joint angles q1, q2, q3) are no orientation at all.
    """
    out = dict(channels)
    if "qw" in out and not any(q in out for q in ("qx", "qy", "qz")) and all(p in out for p in POSITION):
        for p, q in zip(POSITION, ("qx", "qy", "qz"), strict=True):
            out[q] = out.pop(p)
    if any(q in out for q in QUATERNION) and not all(q in out for q in QUATERNION):
        for q in QUATERNION:
            out.pop(q, None)
    return out


def split_unit(name: str) -> tuple[str, str | None]:
    """Split 'objectRightFx (N)' into ('objectRightFx', 'N')."""
    match = _UNIT.search(name)
    if match is None:
        return name.strip(), None
    return name[: match.start()].strip(), match.group(1).strip() or None


# A time column that says its unit in its last word: t_sec, time_ms, timestamp_us, stamp_ns, elapsed_msec.
TIME_WORDS = ("time", "t", "timestamp", "stamp", "elapsed")
TIME_UNIT_WORDS = {
    **dict.fromkeys(("s", "sec", "secs", "second", "seconds"), "s"),
    **dict.fromkeys(("ms", "msec", "msecs", "millis", "millisecond", "milliseconds"), "ms"),
    **dict.fromkeys(("us", "usec", "usecs", "micros", "microsecond", "microseconds"), "us"),
    **dict.fromkeys(("ns", "nsec", "nsecs", "nanos", "nanosecond", "nanoseconds"), "ns"),
}


ANGLES = ("Az", "roll", "pitch", "yaw")
ANGLE_UNIT_WORDS = {
    **dict.fromkeys(("deg", "degs", "degree", "degrees"), "deg"),
    **dict.fromkeys(("rad", "rads", "radian", "radians"), "rad"),
}


def parse_column(name: str) -> Column:
    """Tell what a header cell names, by its trailing tokens; the leading ones name the group."""
    bare, unit = split_unit(name)
    tokens = [(m.group().lower(), m.start(), m.end()) for m in _TOKEN.finditer(bare)]
    words = [t[0] for t in tokens]
    if unit is None and len(words) >= 2 and words[-1] in TIME_UNIT_WORDS and words[-2] in TIME_WORDS:
        group = bare[: tokens[-2][1]].strip("_.-/ ")
        return Column(name=name, unit=TIME_UNIT_WORDS[words[-1]], group=group, channel="time")
    if unit is None and len(words) >= 2 and words[-1] in ANGLE_UNIT_WORDS:  # yaw_deg, heading_degrees
        inner = parse_column(bare[: tokens[-1][1]].rstrip("_.-/ "))
        if inner.channel in ANGLES:
            said = ANGLE_UNIT_WORDS[words[-1]]
            return Column(name=name, unit=said, group=inner.group, channel=inner.channel)
    for size in range(min(_MAX_SUFFIX, len(words)), 0, -1):
        channel = _SUFFIXES.get(tuple(words[-size:]))
        if channel is None:
            continue
        head = tokens[:-size]
        while head and _is_structural(bare, head[-1]):
            head.pop()
        while head and _is_structural(bare, head[0]):
            head.pop(0)
        group = bare[head[0][1] : head[-1][2]] if head else ""
        if head and bare[: head[0][1]].strip("_.-") == "/":
            group = "/" + group
        return Column(name=name, unit=unit, group=group, channel=channel)
    if unit is not None and quantity_of_unit(unit) == "time":  # 'Zeit (s)', 'elapsed [ms]'
        return Column(name=name, unit=unit, group="", channel="time")
    if len(words) >= 2 and words[-1].isdigit():  # a sensor's index after its channel: Fx_1, force_x_0
        inner = parse_column(bare[: tokens[-1][1]].rstrip("_.-/ "))
        if inner.channel in WRENCH:
            group = f"{inner.group}_{words[-1]}" if inner.group else words[-1]
            return Column(name=name, unit=unit, group=group, channel=inner.channel)
    return Column(name=name, unit=unit, group="", channel=None)


def _is_structural(bare: str, token: tuple[str, int, int]) -> bool:
    """Return True for a token like 'wrench' that stands alone as a path segment."""
    word, start, end = token
    if word == "%":
        return True
    alone_before = start == 0 or bare[start - 1] in "/. "
    alone_after = end == len(bare) or bare[end] in "/. "
    return word in _STRUCTURAL and alone_before and alone_after


def group_columns(names: list[str]) -> tuple[dict[str, Group], list[Column]]:
    """Return the groups of the header (in column order) and every parsed column."""
    parsed = [parse_column(n) for n in names]
    groups: dict[str, Group] = {}
    for column in parsed:
        if column.channel is None:
            continue
        group = groups.setdefault(column.group, Group(column.group))
        group.channels.setdefault(column.channel, column.name)
    for group in groups.values():
        group.channels = tidy_channels(group.channels)
    return groups, parsed


def describe_columns(names: list[str], limit: int = 12) -> str:
    """Return 'a, b, c (N more)' for messages."""
    shown = ", ".join(repr(n) for n in names[:limit])
    return shown + (f" ({len(names) - limit} more)" if len(names) > limit else "")


def pick_group(
    groups: dict[str, Group], wanted: str | None, kind: str, names: list[str], path: str
) -> Group | None:
    """Return the group named `wanted`, or None when no name is wanted (the caller ranks)."""
    if wanted is None:
        return None
    if wanted in groups:
        return groups[wanted]
    stripped = wanted.strip("/")
    for group in groups.values():
        if group.name.strip("/") == stripped:
            return group
    relevant = [
        g.name
        for g in groups.values()
        if (kind == "pose" and g.pose_channels()) or (kind != "pose" and any(c in g.channels for c in WRENCH))
    ]
    found = ", ".join(repr(g) for g in relevant) or "none"
    raise FormatError(
        f"{path}: no column group {wanted!r} for {kind}; groups found: {found} "
        f"(columns: {describe_columns(names)})"
    )

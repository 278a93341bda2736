"""How to read an input, declared once: `ReadOptions` fields give click options, docs, messages.

Each field of `ReadOptions` carries its option's declaration: the flag, --help's line, the docs
table's sentence. The click options, the table in docs/commands.md, the converters' keywords and
the "does not apply to" messages all come from it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from ftlog.errors import OptionsError


def _units(text: str) -> dict[str, str]:
    from ftlog.core.units import parse_unit_map  # noqa: PLC0415 - parsers load with the command

    return parse_unit_map(text)


def _pairs(flag: str) -> Callable[[tuple[str, ...]], dict[str, str] | None]:
    def parse(items: tuple[str, ...]) -> dict[str, str] | None:
        from ftlog.core.pairs import parse_pairs  # noqa: PLC0415

        return parse_pairs(items, flag) or None

    return parse


def _names(text: str) -> list[str]:
    return [c.strip() for c in text.split(",")]


def _hole(text: str) -> tuple[float, float, float, float]:
    from ftlog.core.pose import parse_hole_pose  # noqa: PLC0415

    return parse_hole_pose(text)


@dataclass(frozen=True)
class ReaderOption:
    """One option that says how to read inputs: its flag, the keyword it becomes, how it is parsed."""

    keyword: str  # a field of ReadOptions (or of the input layer, for converter=False)
    flag: str
    help: str  # --help's line
    metavar: str | None = None
    kind: str = "text"  # text, positive (a number > 0), file, choice, many (repeatable), flag
    choices: tuple[str, ...] = ()
    parse: Callable[[Any], Any] | None = None
    doc: str = ""  # the docs table's meaning (the help's, when empty)
    converter: bool = True  # a converter takes it (False: the input layer applies it itself)

    @property
    def param(self) -> str:
        """Return the click parameter name (`--time-col` -> `time_col`; `--format` -> `format_`)."""
        name = self.flag.lstrip("-").replace("-", "_")
        return {"format": "format_", "map": "column_map", "meta": "meta_items"}.get(name, name)

    @property
    def usage(self) -> str:
        """Return the flag as the docs show it: with its metavar or choices."""
        shown = (
            "|".join(self.choices)
            if self.choices
            else self.metavar or ("FILE" if self.kind == "file" else "")
        )
        return f"{self.flag} {shown}".strip()

    def value(self, raw: Any) -> Any:  # noqa: ANN401 - each option has its own type
        """Return the parsed value of a raw command-line value (None stays None)."""
        if raw is None or raw == () or (self.kind == "flag" and raw is False):
            return None
        return self.parse(raw) if self.parse is not None else raw


def _declared(flag: str, help: str, metavar: str | None = None, *, default: Any = None, **more: Any) -> Any:  # noqa: A002, ANN401
    """Return a field of ReadOptions carrying its option's declaration (the keyword is the field's name)."""
    return field(
        default=default, metadata={"option": {"flag": flag, "help": help, "metavar": metavar, **more}}
    )


_MAP_HELP = (
    "Column map, e.g. --map Fx=force_x,Fy=force_y,t=time. Channels: t cont Fx Fy Fz Mx My Mz Px Py Pz Az "
    "qx qy qz qw roll pitch yaw r11…r33 frame trial."
)
_UNITS_HELP = (
    "Source units, e.g. length=mm,angle=deg,time=ms,force=N,torque=Nmm (or P=mm,A=deg,t=ms,F=N,M=Nmm). "
    "Default: the header's, else SI."
)


@dataclass(frozen=True)
class ReadOptions:
    """How to read one input, every option typed: None (False for a flag) is not given, the reader decides.

    Passed whole from the command line (or `ftlog.load`'s keywords) through the input layer to the
    converter, which sees only the fields it `accepts`.
    """

    column_map: Mapping[str, str] | None = _declared(
        "--map", _MAP_HELP, "CH=COL,…", kind="many", parse=_pairs("--map"),
        doc=(
            "column map, e.g. `--map Fx=force_x,Fy=force_y,Fz=force_z,Mx=tx,My=ty,Mz=tz,t=time`; targets: `t "
            "cont Fx Fy Fz Mx My Mz Px Py Pz Az qx qy qz qw roll pitch yaw r11…r33 frame trial`"
        ),
    )  # fmt: skip
    time_col: str | None = _declared(
        "--time-col", "The column that holds time (SEC+NSEC: seconds, nanoseconds).", "COL",
        doc=(
            "the column that holds time; `SEC+NSEC` adds a whole-seconds column and a nanoseconds one exactly "
            "(found without the option when they are named `secs`/`nsecs`, `sec`/`nanosec`, "
            "`stamp.secs`/`stamp.nsecs`, …)"
        ),
    )  # fmt: skip
    rate: float | None = _declared(
        "--rate", "Sample rate, for a time column that counts samples or no time.", "HZ", kind="positive",
        doc="sample rate, for a time column that counts samples (0, 1, 2, …) or a file with no time",
    )  # fmt: skip
    units: Mapping[str, str] | None = _declared(
        "--units", _UNITS_HELP, "Q=UNIT,…", parse=_units,
        doc=(
            "source units (CSV; for bags and MCAP force, torque and length of custom messages, SI by ROS "
            "convention otherwise): `force=N\\|kN\\|mN\\|lbf`, `torque=Nm\\|Nmm\\|Ncm`, "
            "`length=m\\|cm\\|mm\\|um\\|in`, `angle=rad\\|deg`, `time=s\\|ms\\|us\\|ns` (or `F= M= P= A= t=`); "
            "default: the unit written in the header (`Fx (N)`, `Tx [N m]`), else SI; time units of epochs "
            "are guessed from magnitude and said"
        ),
    )  # fmt: skip
    group: str | None = _declared(
        "--group", "The column group (topic or object prefix) that holds the F/T.", "NAME",
        doc="the column group (topic or object prefix, e.g. `/netft_data`, `objectLeft`) that holds the F/T",
    )  # fmt: skip
    pose_group: str | None = _declared(
        "--pose-group",
        "The column group that holds the pose.",
        "NAME",
        doc="the column group that holds the pose",
    )
    pose_file: Path | None = _declared(  # noqa: RUF009 - a field() with its declaration
        "--pose-file", "A separate CSV with the pose (aligned on time, interpolated).", kind="file",
        doc=(
            "a separate CSV with the pose, aligned on time and interpolated onto F/T times (never "
            "extrapolated)"
        ),
    )  # fmt: skip
    pose_columns: Sequence[str] | None = _declared(
        "--pose-columns", "Column names for a --pose-file without a header row.", "NAME,…", parse=_names,
        doc="column names for a `--pose-file` with no header row (e.g. `t,x,y,z,qx,qy,qz,qw`)",
    )  # fmt: skip
    trial_col: str | None = _declared(
        "--trial-col", "Split one file into trials by this column's values.", "COL",
        doc=(
            "split one file into trials by this column's values (columns named `trial`, `trial_id`, `episode` "
            "are used by default)"
        ),
    )  # fmt: skip
    columns: Sequence[str] | None = _declared(
        "--columns", "Column names for a file without a header row.", "NAME,…", parse=_names,
        doc="column names for a file with no header row",
    )  # fmt: skip
    wrench_topic: str | None = _declared(
        "--wrench-topic", "The topic that holds the F/T (bags, MCAP).", "TOPIC",
        doc=(
            "the topic that holds the F/T (default: found by its fields, see "
            "[formats](formats.md#what-the-bag-and-mcap-converters-read))"
        ),
    )  # fmt: skip
    pose_topic: str | None = _declared(
        "--pose-topic",
        "The topic that holds the pose (bags, MCAP).",
        "TOPIC",
        doc="the topic that holds the pose",
    )
    pose_frame: str | None = _declared(
        "--pose-frame", "Take the pose from /tf: this child frame.", "FRAME",
        doc="take the pose from `/tf`, this child frame",
    )  # fmt: skip
    time_source: str | None = _declared(
        "--time-source", "Sample times: header stamps (auto: where set) or the recording's log times.",
        kind="choice", choices=("auto", "header", "log"),
        doc="sample times from header stamps (`auto`: where they are set) or the recording's log times",
    )  # fmt: skip
    split_gap: float | None = _declared(
        "--split-gap", "Split a recording into trials where the F/T stream pauses longer than this.",
        "SECONDS", kind="positive",
        doc="split a recording into trials where the F/T stream pauses longer than this",
    )  # fmt: skip
    split_topic: str | None = _declared(
        "--split-topic", "Split a recording at each message of this topic.", "TOPIC",
        doc=(
            "split a recording at each message of this topic (a `std_msgs/String` text becomes the trial's "
            "`marker`)"
        ),
    )  # fmt: skip
    reorder: bool = _declared(
        "--reorder", "Sort samples into time order even when that moves more than 5 % of them (an error otherwise).",
        default=False, kind="flag",
        doc=(
            "sort the samples into time order even when that moves more than 5 % of them (and more than 3); "
            "without it such a file is an error, since a time that needs that much sorting is no time that "
            "advances (a wrapping nanoseconds column, say)"
        ),
    )  # fmt: skip
    hole_frame: str | None = _declared(
        "--hole-frame", "Bags and MCAP: express the pose relative to this /tf child frame (the hole).", "FRAME",
        doc="express the pose relative to the hole, a `/tf` child frame (its median pose)",
    )  # fmt: skip
    hole_pose: tuple[float, float, float, float] | None = _declared(
        "--hole-pose", "Express the pose relative to the hole (m and rad unless units are given: 0.4,0.1,0,90deg).",
        "X,Y,Z,YAW", parse=_hole, converter=False,
        doc="express the pose relative to the hole (m and rad unless units are given: `0.4,0.1,0,90deg`)",
    )  # fmt: skip

    def given(self) -> dict[str, Any]:
        """Return the converter options given (neither None nor False), by keyword."""
        return {k: v for k in CONVERTER_KEYWORDS if (v := getattr(self, k)) is not None and v is not False}

    def only(self, accepted: frozenset[str]) -> ReadOptions:
        """Return these options as a converter that takes `accepted` sees them: the others unset."""
        return replace(self, **{k: _DEFAULTS[k] for k in CONVERTER_KEYWORDS - accepted})

    def but(self, **changes: Any) -> ReadOptions:  # noqa: ANN401 - each field its type
        """Return a copy with some fields changed."""
        return replace(self, **changes)

    @classmethod
    def of(cls, values: Mapping[str, Any] | ReadOptions | None) -> ReadOptions:
        """Return options from keywords (`ftlog.load(path, rate=100)`): an unknown one is an error."""
        if isinstance(values, ReadOptions):
            return values
        unknown = sorted(set(values or {}) - set(_DEFAULTS))
        if unknown:
            known = ", ".join(sorted(_DEFAULTS))
            raise OptionsError(f"unknown reader option {', '.join(unknown)} (the options are: {known})")
        return cls(**{k: v for k, v in (values or {}).items() if v is not None})


FIELD_OPTIONS: tuple[ReaderOption, ...] = tuple(
    ReaderOption(keyword=f.name, **f.metadata["option"]) for f in fields(ReadOptions)
)
_DEFAULTS: dict[str, Any] = {f.name: f.default for f in fields(ReadOptions)}
CONVERTER_KEYWORDS: frozenset[str] = frozenset(o.keyword for o in FIELD_OPTIONS if o.converter)
FORMAT = ReaderOption(
    "format", "--format", "Force an input format (csv, parquet, …) instead of detecting it.", "NAME",
    doc=(
        "force a format (`csv`, `parquet`, `rosbag1`, `rosbag2`, `mcap`, or one a plugin adds) instead of "
        "detecting it"
    ), converter=False,
)  # fmt: skip
META_OPTIONS: tuple[ReaderOption, ...] = (
    ReaderOption(
        "meta", "--meta",
        "Trial metadata, e.g. --meta shape_sides=4,offset_x=1.5mm,offset_angle=5deg,label.t1=left. "
        "Unknown keys become user fields.",
        "KEY=VALUE,…", kind="many", parse=_pairs("--meta"), converter=False,
        doc=(
            "trial metadata: `id`, `shape_sides`, `offset_x`, `offset_y` (lengths, `1.5mm`), `offset_angle` "
            "(`5deg`), `clearance`, `sensor_frame`, `sample_rate`, `label.NAME`; other keys become user "
            "fields"
        ),
    ),
    ReaderOption(
        "sidecar", "--sidecar", "A JSON/YAML file of metadata (default: NAME.json/.yaml beside the input, if any).",
        kind="file", converter=False,
        doc=(
            "a JSON/YAML mapping of the same keys (plus `offset: {x, y, angle}`, `labels: {…}`, `units: "
            "{length: mm, …}`); by default `NAME.csv.json`, `NAME.json`, `NAME.yaml` or `NAME.yml` beside the "
            "input is read"
        ),
    ),
    ReaderOption(
        "name_pattern", "--name-pattern",
        "Read metadata from file names, e.g. 'peg{shape_sides}_x{offset_x:mm}_y{offset_y:mm}'.",
        "PATTERN", converter=False,
        doc=(
            "metadata from file names: `'peg{shape_sides}_x{offset_x:mm}_y{offset_y:mm}'` matches "
            "`peg4_x1.5_y-3.csv`"
        ),
    ),
)  # fmt: skip
READER_OPTIONS: tuple[ReaderOption, ...] = (FORMAT, *FIELD_OPTIONS, *META_OPTIONS)
FLAGS: Mapping[str, str] = {o.keyword: o.flag for o in READER_OPTIONS}


def table(applies: Mapping[str, str]) -> str:
    """Return the docs' table of the reader options: usage, where each applies (`applies`), meaning."""
    lines = ["| option | applies to | meaning |", "|---|---|---|"]
    for o in READER_OPTIONS:
        usage = o.usage.replace("|", "\\|")
        lines.append(f"| `{usage}` | {applies[o.keyword]} | {o.doc or o.help} |")
    return "\n".join(lines)


__all__ = [
    "CONVERTER_KEYWORDS", "FIELD_OPTIONS", "FLAGS", "FORMAT", "META_OPTIONS", "READER_OPTIONS", "ReadOptions",
    "ReaderOption", "table",
]  # fmt: skip

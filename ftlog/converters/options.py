"""How to read an input, declared once: click options, converter keywords and messages come from here."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

# Where an option applies, for the README and the "does not apply to" messages.
CSV, BAGS, ANY, META = "CSV", "bags and MCAP", "any input", "metadata"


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

    keyword: str  # the converter's keyword (or the reader's, for where == ANY/META)
    flag: str
    help: str
    where: str
    metavar: str | None = None
    kind: str = "text"  # text, positive (a number > 0), file, choice, many (repeatable), flag
    choices: tuple[str, ...] = ()
    parse: Callable[[Any], Any] | None = None
    converter: bool = True  # passed to the converter (False: applied by ftlog's reader itself)

    @property
    def param(self) -> str:
        """Return the click parameter name (`--time-col` -> `time_col`; `--format` -> `format_`)."""
        name = self.flag.lstrip("-").replace("-", "_")
        return {"format": "format_", "map": "column_map", "meta": "meta_items"}.get(name, name)

    def value(self, raw: Any) -> Any:  # noqa: ANN401 - each option has its own type
        """Return the parsed value of a raw command-line value (None stays None)."""
        if raw is None or raw == () or (self.kind == "flag" and raw is False):
            return None
        return self.parse(raw) if self.parse is not None else raw


_MAP_HELP = (
    "Column map, e.g. --map Fx=force_x,Fy=force_y,t=time. Channels: t cont Fx Fy Fz Mx My Mz Px Py Pz Az "
    "qx qy qz qw roll pitch yaw r11…r33 frame trial."
)
_UNITS_HELP = (
    "Source units, e.g. length=mm,angle=deg,time=ms,force=N,torque=Nmm (or P=mm,A=deg,t=ms,F=N,M=Nmm). "
    "Default: the header's, else SI."
)
_META_HELP = (
    "Trial metadata, e.g. --meta shape_sides=4,offset_x=1.5mm,offset_angle=5deg,label.t1=left. "
    "Unknown keys become user fields."
)
_O = ReaderOption
READER_OPTIONS: tuple[ReaderOption, ...] = (
    _O(
        "format",
        "--format",
        "Force an input format (csv, parquet, …) instead of detecting it.",
        ANY,
        "NAME",
        converter=False,
    ),
    _O("column_map", "--map", _MAP_HELP, CSV, "CH=COL,…", kind="many", parse=_pairs("--map")),
    _O("time_col", "--time-col", "The column that holds time (SEC+NSEC: seconds, nanoseconds).", CSV, "COL"),
    _O(
        "rate",
        "--rate",
        "Sample rate, for a time column that counts samples or no time.",
        CSV,
        "HZ",
        kind="positive",
    ),
    _O("units", "--units", _UNITS_HELP, ANY, "Q=UNIT,…", parse=_units),
    _O("group", "--group", "The column group (topic or object prefix) that holds the F/T.", CSV, "NAME"),
    _O("pose_group", "--pose-group", "The column group that holds the pose.", CSV, "NAME"),
    _O(
        "pose_file",
        "--pose-file",
        "A separate CSV with the pose (aligned on time, interpolated).",
        CSV,
        kind="file",
    ),
    _O(
        "pose_columns",
        "--pose-columns",
        "Column names for a --pose-file without a header row.",
        CSV,
        "NAME,…",
        parse=_names,
    ),
    _O("trial_col", "--trial-col", "Split one file into trials by this column's values.", CSV, "COL"),
    _O("columns", "--columns", "Column names for a file without a header row.", CSV, "NAME,…", parse=_names),
    _O("wrench_topic", "--wrench-topic", "The topic that holds the F/T (bags, MCAP).", BAGS, "TOPIC"),
    _O("pose_topic", "--pose-topic", "The topic that holds the pose (bags, MCAP).", BAGS, "TOPIC"),
    _O("pose_frame", "--pose-frame", "Take the pose from /tf: this child frame.", BAGS, "FRAME"),
    _O(
        "time_source",
        "--time-source",
        "Sample times: header stamps (auto: where set) or the recording's log times.",
        BAGS,
        kind="choice",
        choices=("auto", "header", "log"),
    ),
    _O(
        "split_gap",
        "--split-gap",
        "Split a recording into trials where the F/T stream pauses longer than this.",
        BAGS,
        "SECONDS",
        kind="positive",
    ),
    _O("split_topic", "--split-topic", "Split a recording at each message of this topic.", BAGS, "TOPIC"),
    _O(
        "reorder",
        "--reorder",
        "Sort samples into time order even when that moves more than 5 % of them (an error otherwise).",
        ANY,
        kind="flag",
    ),
    _O(
        "hole_frame",
        "--hole-frame",
        "Bags and MCAP: express the pose relative to this /tf child frame (the hole).",
        BAGS,
        "FRAME",
    ),
    _O(
        "hole_pose",
        "--hole-pose",
        "Express the pose relative to the hole (m and rad unless units are given: 0.4,0.1,0,90deg).",
        ANY,
        "X,Y,Z,YAW",
        parse=_hole,
        converter=False,
    ),
    _O(
        "meta",
        "--meta",
        _META_HELP,
        META,
        "KEY=VALUE,…",
        kind="many",
        parse=_pairs("--meta"),
        converter=False,
    ),
    _O(
        "sidecar",
        "--sidecar",
        "A JSON/YAML file of metadata (default: NAME.json/.yaml beside the input, if any).",
        META,
        kind="file",
        converter=False,
    ),
    _O(
        "name_pattern",
        "--name-pattern",
        "Read metadata from file names, e.g. 'peg{shape_sides}_x{offset_x:mm}_y{offset_y:mm}'.",
        META,
        "PATTERN",
        converter=False,
    ),
)
CONVERTER_KEYWORDS = tuple(o.keyword for o in READER_OPTIONS if o.converter)
FLAGS: Mapping[str, str] = {o.keyword: o.flag for o in READER_OPTIONS}


__all__ = ["CONVERTER_KEYWORDS", "FLAGS", "READER_OPTIONS", "ReaderOption"]

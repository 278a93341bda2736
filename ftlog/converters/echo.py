"""Text dumps of `rostopic echo` and `ros2 topic echo`: `---`-separated YAML messages, read line by line.

Labs save F/T as the text `rostopic echo /wrench > ft.txt` prints. The fields of the first
message are found as in bags (wrench.force.x, …), the stamps come from header.stamp
(secs/nsecs in ROS 1, sec/nanosec in ROS 2) and the trials are built as a bag's are. A plain
line parser, not a YAML library: tens of MB read in about a second.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ftlog.converters.bags.layout import Decoded, Leaf
from ftlog.converters.bags.streams import Connection, Read, no_wrench_error, pick, streams_of
from ftlog.converters.bags.trials import TrialParts, iter_trials
from ftlog.converters.options import ReadOptions
from ftlog.core.schema import Trial
from ftlog.errors import FormatError

Array = np.ndarray[Any, Any]
SEPARATOR = "---"
HEAD_LINES = 64
# ROS 1 names its stamp fields secs/nsecs; the streams look for ROS 2's sec/nanosec.
_STAMP_NAMES = {"secs": "sec", "nsecs": "nanosec"}
_KEY = re.compile(r"^(\s*)([A-Za-z_][A-Za-z0-9_]*):(.*)$")


def _number(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def parse_messages(path: Path) -> tuple[list[dict[str, str]], int]:
    """Return each message's leaves (dotted path -> text) and the lines that were no `key: value`."""
    messages: list[dict[str, str]] = []
    current: dict[str, str] = {}
    stack: list[tuple[int, str]] = []
    odd = 0
    with path.open(encoding="utf-8", errors="replace") as stream:
        for line in stream:
            stripped = line.strip()
            if stripped == SEPARATOR:
                if current:
                    messages.append(current)
                current, stack = {}, []
                continue
            if not stripped or stripped.startswith(("-", "#")):
                continue  # list items (covariances) and comments are no F/T fields
            match = _KEY.match(line.rstrip("\n"))
            if match is None:
                odd += 1
                continue
            indent, key, value = len(match.group(1)), match.group(2), match.group(3).strip()
            while stack and stack[-1][0] >= indent:
                stack.pop()
            parent = stack[-1][1] if stack else ""
            if parent.endswith("stamp") or parent.split(".")[-1] == "stamp":
                key = _STAMP_NAMES.get(key, key)
            full = f"{parent}.{key}" if parent else key
            if value:
                current[full] = value.strip("'\"")
            else:
                stack.append((indent, full))
    if current:
        messages.append(current)
    return messages, odd


class EchoConverter:
    """`rostopic echo` / `ros2 topic echo` text dumps of F/T messages."""

    name: str = "rostopic-echo"
    suffixes: tuple[str, ...] = (".txt", ".log", ".echo")
    accepts: frozenset[str] = frozenset({"units", "split_gap", "reorder"})

    def probe(self, path: Path) -> bool:
        """Return True for text whose first lines are YAML keys and that holds a `---` separator."""
        if not path.is_file():
            return False
        try:
            with path.open(encoding="utf-8", errors="replace") as stream:
                head = [stream.readline() for _ in range(HEAD_LINES)]
        except OSError:
            return False
        lines = [h.rstrip("\n") for h in head if h.strip()]
        if not lines or _KEY.match(lines[0]) is None or lines[0].startswith(" "):
            return False
        return any(h.strip() == SEPARATOR for h in head) and sum(
            1 for h in lines if _KEY.match(h)
        ) >= 0.8 * len([h for h in lines if h.strip() != SEPARATOR])

    def read(self, path: Path, options: ReadOptions) -> Iterator[Trial]:
        """Yield the trials of a dump: F/T (and pose) from the fields, stamps from the header."""
        messages, odd = parse_messages(path)
        if not messages:
            raise FormatError(f"{path}: no messages between the '---' lines")
        first = messages[0]
        leaves = [Leaf(p, "float64" if _number(v) is not None else "string") for p, v in first.items()]
        connection = Connection(path.stem, "rostopic echo", len(messages), "yaml")
        streams = streams_of(connection, leaves)
        notes: list[str] = [f"{len(messages)} messages read from the text of `rostopic echo`"]
        if odd:
            notes.append(f"{odd} lines were no 'key: value' and were passed over")
        wrench = pick(streams, None, "wrench", path, notes)
        if wrench is None or not wrench.has_wrench():
            raise no_wrench_error(path, [connection])
        if wrench.stamp is None:
            raise FormatError(
                f"{path}: the messages have no header.stamp, so there is no time to give the samples; "
                "echo the topic with its header (a WrenchStamped), or convert the recording itself"
            )
        decoded = _columns(messages, wrench.paths())
        read = Read(wrench, np.zeros(len(messages), dtype=np.int64), decoded, encoding="yaml")
        pose_stream = pick(streams, None, "pose", path, notes)
        pose = (
            Read(pose_stream, read.log_ns, _columns(messages, pose_stream.paths()), "yaml")
            if pose_stream
            else None
        )
        frame = first.get("header.frame_id") or None
        parts = TrialParts(path, self.name, read, pose, [connection], frame, notes)
        yield from iter_trials(parts, options.but(time_source="header"))


def _columns(messages: list[dict[str, str]], paths: list[str]) -> Decoded:
    """Return the paths of every message as float64 columns; a message lacking one is failed."""
    n = len(messages)
    columns = {p: np.full(n, np.nan) for p in paths}
    failed = np.zeros(n, dtype=bool)
    for i, message in enumerate(messages):
        for p in paths:
            value = _number(message.get(p, ""))
            if value is None:
                failed[i] = True
            else:
                columns[p][i] = value
    errors = [f"{int(failed.sum())} messages lack a field or hold no number in it"] if failed.any() else []
    return Decoded(columns, 0, failed, errors)


converter = EchoConverter()

__all__ = ["EchoConverter", "converter", "parse_messages"]

"""F/T and pose streams inside bags and MCAP files: found by their fields, ranked, decoded into trials."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ftlog.converters.csv.layout import QUATERNION, parse_column, tidy_channels
from ftlog.core.schema import POSITION, WRENCH
from ftlog.errors import FormatError, OptionsError

from .layout import Decoded, Leaf

Array = np.ndarray[Any, Any]
# Packages whose message types have documented SI units (REP 103): the standard ones.
STANDARD_PACKAGES = ("geometry_msgs", "nav_msgs", "tf2_msgs", "tf", "sensor_msgs")


def is_standard(msgtype: str) -> bool:
    """Return True for a message type of a standard ROS package (SI by convention)."""
    return msgtype.split("/", 1)[0] in STANDARD_PACKAGES


TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
TIME_SOURCES = ("auto", "header", "log")


@dataclass
class Connection:
    """One topic of a recording as its index tells it."""

    topic: str
    msgtype: str
    count: int  # messages the index says exist
    encoding: str  # 'ros1', 'cdr', 'json', …


@dataclass
class Stream:
    """A candidate F/T or pose source: a topic (and a group of fields inside its message)."""

    topic: str
    msgtype: str
    group: str
    channels: dict[str, str]  # channel (Fx, Px, qw, …) -> leaf path
    count: int
    stamp: tuple[str, str] | None = None  # header.stamp.sec / .nanosec paths
    seq: str | None = None

    @property
    def name(self) -> str:
        """Return how the stream is named in notes and options: the topic, or topic[group]."""
        return self.topic if not self.group else f"{self.topic}[{self.group}]"

    def has_wrench(self) -> bool:
        """Return True when all six F/T channels are present."""
        return all(c in self.channels for c in WRENCH)

    def pose_score(self) -> int:
        """Return 2 for position and orientation, 1 for one of them, 0 for none."""
        position = all(c in self.channels for c in POSITION)
        orientation = (
            all(c in self.channels for c in QUATERNION) or "Az" in self.channels or "yaw" in self.channels
        )
        return int(position) + int(orientation)

    def paths(self) -> list[str]:
        """Return every leaf path to decode for this stream."""
        extra = [p for p in (*(self.stamp or ()), self.seq) if p]
        return list(dict.fromkeys([*self.channels.values(), *extra]))


def streams_of(connection: Connection, leaves: Sequence[Leaf]) -> list[Stream]:
    """Return the F/T and pose streams that the fields of one message type make up."""
    groups: dict[str, dict[str, str]] = {}
    stamp = _stamp_paths([leaf.path for leaf in leaves])
    seq = None
    for leaf in leaves:
        if leaf.base == "string":
            continue
        column = parse_column(leaf.path)
        if column.channel is None:
            continue
        if column.channel == "cont" and leaf.path.endswith("seq"):
            seq = leaf.path
            continue
        groups.setdefault(column.group, {}).setdefault(column.channel, leaf.path)
    found = []
    for group, named in groups.items():
        channels = tidy_channels(named)
        stream = Stream(connection.topic, connection.msgtype, group, channels, connection.count, stamp, seq)
        if stream.has_wrench() or stream.pose_score():
            found.append(stream)
    return found


def _stamp_paths(paths: Sequence[str]) -> tuple[str, str] | None:
    for path in paths:
        if path.endswith("stamp.sec") and path.count(".") <= 2:
            nano = path[: -len("sec")] + "nanosec"
            if nano in paths:
                return path, nano
    return None


def pick(
    streams: Sequence[Stream],
    wanted: str | None,
    kind: str,
    path: Path,
    notes: list[str],
    first_time: Callable[[Stream], int] | None = None,
) -> Stream | None:
    """Pick the F/T (`kind` 'wrench') or pose stream: by name when wanted, else by the documented rule.

    F/T: most messages (over one recording, the highest rate), then the one whose first message
    came first (a republished copy comes later), then the topic name. Pose: position and
    orientation, then a standard pose type, then most messages, then the topic name.
    """
    candidates = [s for s in streams if (s.has_wrench() if kind == "wrench" else s.pose_score())]
    if wanted is not None:
        chosen = [s for s in streams if wanted in (s.name, s.topic)]
        if not chosen:
            names = ", ".join(sorted({s.name for s in candidates})) or "none"
            flag = "--wrench-topic" if kind == "wrench" else "--pose-topic"
            raise OptionsError(f"{path}: {flag} {wanted!r}: no such {kind} stream; candidates: {names}")
        return chosen[0]
    if not candidates:
        return None
    if kind == "wrench":
        most = max(s.count for s in candidates)
        tied = [s for s in candidates if s.count == most]
        starts = {
            id(s): first_time(s) if first_time and s in tied and len(tied) > 1 else 0 for s in candidates
        }
        ranked = sorted(candidates, key=lambda s: (-s.count, starts[id(s)], s.name))
        rule = (
            "most messages (the highest rate over the recording), then the earliest first message, then name"
        )
    else:
        ranked = sorted(
            candidates, key=lambda s: (not is_standard(s.msgtype), -s.pose_score(), -s.count, s.name)
        )
        rule = "a standard pose type (geometry_msgs, …), then position and orientation, then most messages"
    best = ranked[0]
    if kind != "wrench" and not is_standard(best.msgtype):
        notes.append(
            f"pose from {best.name}, a custom message type ({best.msgtype}): no standard pose type in the "
            "file; its units are assumed SI (m, rad) unless --units length=… says otherwise"
        )
    if len(ranked) > 1:
        others = ", ".join(f"{s.name} ({s.msgtype}, {s.count} msgs)" for s in ranked[1:4])
        more = f" and {len(ranked) - 4} more" if len(ranked) > 4 else ""
        flag = "--wrench-topic" if kind == "wrench" else "--pose-topic"
        notes.append(
            f"{'F/T' if kind == 'wrench' else 'pose'} stream {best.name} ({best.msgtype}, {best.count} msgs) "
            f"chosen over {others}{more}: {rule}; {flag} NAME picks another"
        )
    return best


def copy_lag(a: Read, b: Read) -> float | None:
    """Return how much later (ns, median) b is logged than a when they hold the same samples, else None.

    Same samples: on the header stamps both have (at least half of the shorter stream), every
    F/T value is equal. A positive lag: b is the copy of a.
    """
    sa, _ = a.stamps("auto")
    sb, _ = b.stamps("auto")
    common, ia, ib = np.intersect1d(sa, sb, assume_unique=False, return_indices=True)
    if len(common) < 0.5 * min(len(sa), len(sb)) or not len(common):
        return None
    for channel in WRENCH:
        va = a.decoded.columns[a.stream.channels[channel]][ia]
        vb = b.decoded.columns[b.stream.channels[channel]][ib]
        if not np.array_equal(va, vb, equal_nan=True):
            return None
    return float(np.median(b.log_ns[ib].astype(np.float64) - a.log_ns[ia].astype(np.float64)))


def with_copy_only(upstream: Read, copy: Read) -> tuple[Read, int, int]:
    """Return the upstream stream with the samples only its copy holds merged in, in stamp order.

    Also return how many samples only the copy held, and how many only the upstream one did.
    A copy of another message type (other fields) lends nothing: its samples stay counted.
    """
    up, _ = upstream.stamps("auto")
    down, _ = copy.stamps("auto")
    only = ~np.isin(down, up) & ~copy.decoded.failed
    upstream_only = int((~np.isin(up, down) & ~upstream.decoded.failed).sum())
    n = int(only.sum())
    if n == 0 or set(upstream.decoded.columns) != set(copy.decoded.columns):
        return replace(upstream, copy=(copy.stream.topic, len(down), n), from_copy=None), n, upstream_only
    order = np.argsort(np.concatenate([up, down[only]]), kind="stable")
    columns = {
        path: np.concatenate([values, copy.decoded.columns[path][only]])[order]
        for path, values in upstream.decoded.columns.items()
    }
    decoded = replace(
        upstream.decoded,
        columns=columns,
        failed=np.concatenate([upstream.decoded.failed, copy.decoded.failed[only]])[order],
        slow=None,
    )
    merged = Read(
        upstream.stream,
        np.concatenate([upstream.log_ns, copy.log_ns[only]])[order],
        decoded,
        upstream.encoding,
        from_copy=np.concatenate([np.zeros(len(up), dtype=bool), np.ones(n, dtype=bool)])[order],
        copy=(copy.stream.topic, len(down), 0),
    )
    return merged, n, upstream_only


def describe_topics(connections: Iterable[Connection], leave_out: Iterable[str] = ()) -> str:
    """Return 'topic (type, count), …' with the connections of one topic and type added up."""
    skip = set(leave_out)
    totals: dict[tuple[str, str], int] = {}
    for c in connections:
        if c.topic not in skip:
            totals[(c.topic, c.msgtype)] = totals.get((c.topic, c.msgtype), 0) + c.count
    return ", ".join(f"{topic} ({msgtype}, {count})" for (topic, msgtype), count in totals.items())


def no_wrench_error(path: Path, connections: Iterable[Connection]) -> FormatError:
    """Return the one-line error for a recording without F/T: what it does have."""
    listed = describe_topics(connections) or "no topics"
    return FormatError(
        f"{path}: no force/torque topic found (no message type with force/torque x/y/z or Fx..Mz "
        f"fields); topics: {listed}"
    )


@dataclass
class Read:
    """The messages of one stream as read: log times and decoded columns."""

    stream: Stream
    log_ns: Array
    decoded: Decoded
    encoding: str = "cdr"
    from_copy: Array | None = None  # per message: taken from a republished copy (only it held the sample)
    copy: tuple[str, int, int] | None = None  # that copy's topic, its messages read, its samples not taken
    lent: int = 0  # leading messages lent by the trial before, to bracket its first row (counted there)

    def stamps(self, source: str) -> tuple[Array, str]:
        """Return the sample times in ns and which clock they come from."""
        if source != "log" and self.stream.stamp is not None:
            sec, nsec = (self.decoded.columns[p] for p in self.stream.stamp)
            with np.errstate(invalid="ignore"):
                stamp = sec.astype(np.int64) * 1_000_000_000 + nsec.astype(np.int64)
            set_ = (np.isfinite(sec) & (sec > 0)) | self.decoded.failed  # undecodable ones are dropped anyway
            if set_.all():
                return stamp, "header stamps"
            if source == "header":
                raise FormatError(
                    f"{self.stream.name}: {int((~set_).sum())} messages have no header stamp; "
                    "use --time-source log"
                )
        if source == "header":
            raise FormatError(f"{self.stream.name}: the message has no header stamp; use --time-source log")
        return self.log_ns, "log times"


def read_streams(
    connections: Sequence[Connection],
    leaves_of: Callable[[str], tuple[list[Leaf], bool]],
) -> list[Stream]:
    """Return every candidate stream of a recording (one entry per topic and message type)."""
    seen: dict[tuple[str, str], Connection] = {}
    for connection in connections:
        key = (connection.topic, connection.msgtype)
        if key in seen:
            seen[key].count += connection.count
        else:
            seen[key] = Connection(
                connection.topic, connection.msgtype, connection.count, connection.encoding
            )
    streams: list[Stream] = []
    for connection in seen.values():
        if connection.msgtype in TF_TYPES:
            continue
        try:
            found, _ = leaves_of(connection.msgtype)
        except KeyError:
            continue
        streams += streams_of(connection, found)
    return streams

"""ROS 1 bags, ROS 2 bags (sqlite3 or MCAP storage) and ROS MCAP files, read through rosbags."""

from __future__ import annotations

import sqlite3
import struct
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
import zstandard
from mcap.exceptions import McapError
from rosbags.highlevel.anyreader import AnyReaderError
from rosbags.rosbag1.reader import ReaderError as ReaderError1
from rosbags.rosbag2.errors import ReaderError as ReaderError2
from rosbags.serde import SerdeError
from rosbags.typesys.base import TypesysError

from ftlog.errors import BugError, FormatError, FtlogError, OptionsError
from ftlog.pose import relative_to_hole, yaw_from_quaternion
from ftlog.schema import Trial

from .bagstreams import (
    TF_TYPES,
    TIME_SOURCES,
    Read,
    Stream,
    copy_lag,
    describe_topics,
    no_wrench_error,
    pick,
    read_streams,
)
from .bagtrials import TrialParts, build_trials
from .mcapbulk import McapBulkRecording
from .msglayout import Decoded, decode_blocks, extract
from .recordings import Db3Recording, Recording, Ros1BulkRecording, RosbagsRecording, Sqlite3BulkRecording
from .ros1bulk import BulkUnavailable
from .typebook import one_line

ROSBAG1_MAGIC = b"#ROSBAG V2.0"
# What damaged bytes raise on the way through the readers: anything else is a bug of ftlog's.
DAMAGE: tuple[type[BaseException], ...] = (
    struct.error, EOFError, ValueError, OSError, RuntimeError, sqlite3.DatabaseError, yaml.YAMLError,
    McapError, ReaderError1, ReaderError2, AnyReaderError, TypesysError, SerdeError, zstandard.ZstdError,
    BulkUnavailable,
)  # fmt: skip
MCAP_MAGIC = b"\x89MCAP0\r\n"
SQLITE_MAGIC = b"SQLite format 3\x00"


class _RosbagsConverter:
    """The reading shared by the three formats that rosbags opens."""

    name: str = ""
    suffixes: tuple[str, ...] = ()

    def _open(self, path: Path) -> Recording:
        return RosbagsRecording(path)

    def read(
        self,
        path: Path,
        *,
        wrench_topic: str | None = None,
        pose_topic: str | None = None,
        pose_frame: str | None = None,
        time_source: str = "auto",
        split_gap: float | None = None,
        split_topic: str | None = None,
        hole_frame: str | None = None,
        units: Mapping[str, str] | None = None,
        reorder: bool = False,
    ) -> Iterator[Trial]:
        """Yield the trials of a recording: F/T and pose streams found by their fields."""
        if time_source not in TIME_SOURCES:
            raise OptionsError(f"--time-source {time_source!r}: choose one of {', '.join(TIME_SOURCES)}")
        recording: Recording | None = None
        try:
            recording = self._open(path)
            session = _Session(path, recording, self.name)
            trials = session.trials(
                wrench_topic, pose_topic, pose_frame, time_source, split_gap, split_topic, dict(units or {}),
                reorder=reorder,
            )  # fmt: skip
            if hole_frame is not None:
                trials = session.relative_to_hole_frame(trials, hole_frame)
        except FtlogError:
            raise
        except DAMAGE as exc:
            read = recording.read if recording is not None else 0
            raise FormatError(
                f"{path}: damaged or unreadable {self.name} ({one_line(exc)}); "
                f"{read} messages were read before it, nothing was written"
            ) from exc
        except Exception as exc:
            raise BugError(
                f"{path}: an ftlog bug while reading this {self.name} ({one_line(exc)}); nothing was "
                "written; run with --debug for the traceback and report it"
            ) from exc
        finally:
            if recording is not None:
                recording.close()
        yield from trials


class _Session:
    """One open recording: its connections, the streams found, and what has been read."""

    def __init__(self, path: Path, recording: Recording, format_name: str) -> None:
        self.path, self.recording, self.format = path, recording, format_name
        self.connections = recording.connections

    def trials(
        self,
        wrench_topic: str | None,
        pose_topic: str | None,
        pose_frame: str | None,
        time_source: str,
        split_gap: float | None,
        split_topic: str | None,
        units: dict[str, str],
        *,
        reorder: bool = False,
    ) -> list[Trial]:
        notes: list[str] = []
        streams = read_streams(self.connections, self.recording.leaves)
        unreadable = getattr(self.recording, "unreadable", {})
        if unreadable:
            notes.append("types that cannot be read (their topics are left out): "
                         + "; ".join(f"{t}: {why}" for t, why in unreadable.items()))  # fmt: skip
        wrench = pick(streams, wrench_topic, "wrench", self.path, notes,
                      lambda s: self.recording.first_time(s.topic, s.msgtype))  # fmt: skip
        if wrench is None or not wrench.has_wrench():
            if wrench is not None:
                raise OptionsError(f"{self.path}: --wrench-topic {wrench.name} has no force/torque fields")
            raise no_wrench_error(self.path, self.connections)
        pose_read: Read | None = None
        if pose_frame is not None:
            pose_read = self._tf(pose_frame)
        else:
            pose = pick(streams, pose_topic, "pose", self.path, notes)
            if pose is not None:
                pose_read = self._stream(pose).read
        wrench_read = self._stream(wrench)
        if wrench_topic is None:
            wrench, wrench_read = self._upstream(streams, wrench, wrench_read, notes)
        frame = None
        if wrench_read.raws_first is not None:
            frame = self._frame(wrench, wrench_read.raws_first)
        splits, labels = self._markers(split_topic) if split_topic else (None, [])
        used = {wrench.topic, pose_read.stream.topic if pose_read else "", split_topic or ""}
        unused = describe_topics(sorted(self.connections, key=lambda c: c.topic), used)
        if unused:
            notes.append(f"topics not read: {unused}")
        parts = TrialParts(
            self.path, self.format, wrench_read.read, pose_read, self.connections, frame, notes
        )
        return build_trials(
            parts,
            time_source=time_source,
            split_gap=split_gap,
            splits=splits,
            split_labels=labels,
            units=units,
            reorder=reorder,
        )

    def relative_to_hole_frame(self, trials: list[Trial], frame: str) -> list[Trial]:
        """Express the pose of every trial in the frame of the hole, a /tf child frame (its median pose)."""
        hole = self._tf(frame, option="--hole-frame")
        columns = hole.decoded.columns
        x, y, z = (float(np.median(columns[c])) for c in ("Px", "Py", "Pz"))
        yaw = float(np.median(yaw_from_quaternion(*(columns[c] for c in ("qx", "qy", "qz", "qw")))))
        out = []
        for trial in trials:
            meta = trial.meta.replaced()
            meta.user["hole_pose"] = [x, y, z, yaw]
            where = f"{x:.6g}, {y:.6g}, {z:.6g}, {yaw:.6g} (median of {len(hole.log_ns)} transforms)"
            meta.source.notes.append(f"pose made relative to the hole frame {frame!r} at x,y,z,yaw = {where}")
            out.append(
                trial.with_columns(**relative_to_hole(trial.to_dict(), (x, y, z, yaw))).with_meta(meta)
            )
        return out

    def _upstream(
        self, streams: list[Stream], chosen: Stream, read: _StreamRead, notes: list[str]
    ) -> tuple[Stream, _StreamRead]:
        """Return the stream a republished copy was made from, where `chosen` is such a copy.

        Two F/T topics are copies when they hold the same samples (header stamps and all six
        values) on their overlap; the upstream one is logged first for the same stamp. A relay
        may have a message more or fewer than the driver, so counts do not decide between them.
        """
        others = [s for s in streams if s.has_wrench() and s is not chosen and s.stamp is not None]
        if chosen.stamp is None or not others:
            return chosen, read
        best, best_read = chosen, read
        for other in others:
            if other.count < 0.5 * chosen.count or other.count > 2 * chosen.count:
                continue
            candidate = self._stream(other)
            lag = copy_lag(best_read.read, candidate.read)
            if lag is None:
                continue
            upstream, copy = (best_read, candidate) if lag > 0 else (candidate, best_read)
            if upstream is candidate:  # the ranking's note named the copy: the choice is said below instead
                notes[:] = [n for n in notes if not n.startswith(f"F/T stream {best.name} ")]
            notes.append(
                f"F/T topics {upstream.read.stream.name} and {copy.read.stream.name} hold the same samples "
                f"(a republished copy, logged {abs(lag) / 1e6:.3g} ms later): {upstream.read.stream.name} "
                "chosen, the upstream one; --wrench-topic NAME picks another"
            )
            best, best_read = upstream.read.stream, upstream
        return best, best_read

    def _types_of(self, topic: str) -> list[str]:
        return list(dict.fromkeys(c.msgtype for c in self.connections if c.topic == topic))

    def _stream(self, stream: Stream) -> _StreamRead:
        encoding = self.recording.encoding_of(stream.msgtype)
        topic, msgtype = stream.topic, stream.msgtype
        decoded, log, first = decode_blocks(
            self.recording.fielddefs_of(msgtype), msgtype, self.recording.blocks(topic, msgtype),
            stream.paths(), encoding, self.recording.deserializer(msgtype),
        )  # fmt: skip
        return _StreamRead(Read(stream, log, decoded, encoding), first)

    def _frame(self, stream: Stream, raw: bytes) -> str | None:
        """Return the header.frame_id of the first F/T message, when it has one."""
        message = self.recording.deserializer(stream.msgtype)(raw)
        try:
            (frame,) = extract(message, ["header.frame_id"])
        except (AttributeError, KeyError, TypeError, IndexError):  # a message without header.frame_id
            return None
        return str(frame) or None

    def _tf(self, frame: str, option: str = "--pose-frame") -> Read:
        """Return the pose of one child frame of /tf, decoded message by message."""
        topics = sorted({c.topic for c in self.connections if c.msgtype in TF_TYPES})
        if not topics:
            raise OptionsError(f"{self.path}: {option} {frame!r}: the recording has no /tf topic")
        names = ("sec", "nsec", "Px", "Py", "Pz", "qx", "qy", "qz", "qw")
        rows: list[list[float]] = []
        logs: list[int] = []
        frames: set[str] = set()
        for topic in topics:
            for msgtype in self._types_of(topic):
                messages = self.recording.messages(topic, msgtype)
                deserialize = self.recording.deserializer(msgtype)
                for i, log in enumerate(messages.log_ns.tolist()):
                    message: Any = deserialize(messages.raw(i))
                    for tf in message.transforms:
                        frames.add(tf.child_frame_id)
                        if tf.child_frame_id.strip("/") == frame.strip("/"):
                            t, r = tf.transform.translation, tf.transform.rotation
                            rows.append([tf.header.stamp.sec, tf.header.stamp.nanosec, t.x, t.y, t.z,
                                         r.x, r.y, r.z, r.w])  # fmt: skip
                            logs.append(log)
        if not rows:
            raise OptionsError(
                f"{self.path}: {option} {frame!r} is not a /tf child frame; "
                f"frames: {', '.join(sorted(frames))}"
            )
        matrix = np.array(rows, dtype=np.float64)
        columns = {name: matrix[:, i] for i, name in enumerate(names)}
        channels = {c: c for c in names[2:]}
        stream = Stream(topics[0], "tf2_msgs/msg/TFMessage", frame, channels, len(rows), ("sec", "nsec"))
        decoded = Decoded(columns, len(rows), np.zeros(len(rows), dtype=bool), [])
        return Read(stream, np.array(logs, dtype=np.int64), decoded)

    def _markers(self, topic: str) -> tuple[np.ndarray[Any, Any], list[str]]:
        """Return the log times of a marker topic's messages and their text (std_msgs/String data)."""
        labels: list[tuple[int, str]] = []
        for msgtype in self._types_of(topic):
            messages = self.recording.messages(topic, msgtype)
            deserialize = self.recording.deserializer(msgtype)
            labels += [
                (int(t), str(getattr(deserialize(messages.raw(i)), "data", "")))
                for i, t in enumerate(messages.log_ns.tolist())
            ]
        if not labels:
            known = ", ".join(sorted({c.topic for c in self.connections}))
            raise OptionsError(f"{self.path}: --split-topic {topic!r} has no messages; topics: {known}")
        labels.sort()
        return np.array([t for t, _ in labels], dtype=np.int64), [text for _, text in labels]


@dataclass
class _StreamRead:
    read: Read
    raws_first: bytes | None


class Rosbag1Converter(_RosbagsConverter):
    """ROS 1 bag files (v2.0; uncompressed, bz2 or lz4 chunks)."""

    name: str = "rosbag1"
    suffixes: tuple[str, ...] = (".bag",)

    def _open(self, path: Path) -> Recording:
        try:
            return Ros1BulkRecording(path)
        except BulkUnavailable:  # unindexed or unusual: rosbags reads (or reindexes) it
            return RosbagsRecording(path)

    def probe(self, path: Path) -> bool:
        """Return True for a file that starts with the ROS bag v2.0 magic."""
        return path.is_file() and _starts_with(path, ROSBAG1_MAGIC)


class Rosbag2Converter(_RosbagsConverter):
    """ROS 2 bag folders (metadata.yaml; sqlite3 or MCAP storage, split or compressed), bare .db3 files."""

    name: str = "rosbag2"
    suffixes: tuple[str, ...] = (".db3",)

    def read(self, path: Path, **options: Any) -> Iterator[Trial]:  # noqa: ANN401 - the base's keywords
        """Yield the trials of a bag folder; a .db3 of a bag folder is read as the whole bag (and said)."""
        bag = path.parent
        whole = path.is_file() and (bag / "metadata.yaml").is_file()
        if whole and path.name in map(str, _bag2_info(bag).get("relative_file_paths", [])):
            for trial in super().read(bag, **options):
                trial.meta.source.notes.append(
                    f"{path.name} is one file of the ROS 2 bag {bag}: read it whole"
                )
                yield trial
            return
        yield from super().read(path, **options)

    def _open(self, path: Path) -> Recording:
        if path.is_file():  # a bare .db3 with no bag folder around it: its own tables
            return Db3Recording(path)
        info = _bag2_info(path)
        files = [path / str(f) for f in info.get("relative_file_paths", [])]
        plain = not info.get("compression_mode") and info.get("storage_identifier") == "mcap"
        if plain and files and all(f.suffix == ".mcap" and f.is_file() for f in files):
            counts: dict[str, int] = {}
            for entry in info.get("topics_with_message_count", []):
                topic = entry["topic_metadata"]["name"]
                counts[topic] = counts.get(topic, 0) + int(entry.get("message_count", 0))
            try:
                return McapBulkRecording(files, counts)
            except BulkUnavailable:
                pass
        sqlite = not info.get("compression_mode") and info.get("storage_identifier") == "sqlite3"
        if sqlite and files and all(f.suffix == ".db3" and f.is_file() for f in files):
            return Sqlite3BulkRecording(path, files)
        return RosbagsRecording(path)

    def probe(self, path: Path) -> bool:
        """Return True for a folder with a rosbag2 metadata.yaml, or an SQLite file ending in .db3."""
        if path.is_file():
            return path.suffix.lower() == ".db3" and _starts_with(path, SQLITE_MAGIC)
        metadata = path / "metadata.yaml"
        if not path.is_dir() or not metadata.is_file():
            return False
        try:
            return "rosbag2_bagfile_information" in metadata.read_text(errors="replace")[:4096]
        except OSError:
            return False


class McapConverter(_RosbagsConverter):
    """Standalone MCAP files of ROS messages (ros1msg or ros2msg schemas)."""

    name: str = "mcap"
    suffixes: tuple[str, ...] = (".mcap",)

    def _open(self, path: Path) -> Recording:
        try:
            return McapBulkRecording([path])
        except BulkUnavailable:  # no summary, or other encodings: rosbags reads what it can
            return RosbagsRecording(path)

    def probe(self, path: Path) -> bool:
        """Return True for a file that starts with the MCAP magic."""
        return path.is_file() and _starts_with(path, MCAP_MAGIC)


def _bag2_info(path: Path) -> dict[str, Any]:
    """Return the rosbag2_bagfile_information mapping of a ROS 2 bag's metadata.yaml."""
    try:
        data = yaml.safe_load((path / "metadata.yaml").read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise FormatError(f"{path}: unreadable metadata.yaml ({exc})") from exc
    info = data.get("rosbag2_bagfile_information") if isinstance(data, dict) else None
    if not isinstance(info, dict):
        raise FormatError(f"{path}: metadata.yaml has no rosbag2_bagfile_information")
    return info


def _starts_with(path: Path, magic: bytes) -> bool:
    try:
        with path.open("rb") as stream:
            return stream.read(len(magic)) == magic
    except OSError:
        return False


rosbag1_converter = Rosbag1Converter()
rosbag2_converter = Rosbag2Converter()
mcap_converter = McapConverter()

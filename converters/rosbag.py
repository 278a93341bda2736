"""ROS 1 bags, ROS 2 bags (sqlite3 or MCAP storage) and ROS MCAP files, read through rosbags."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from ftlog.errors import FormatError, FtlogError, OptionsError
from ftlog.schema import Trial

from .bagstreams import (
    TF_TYPES,
    TIME_SOURCES,
    Connection,
    Read,
    Stream,
    TrialParts,
    build_trials,
    describe_topics,
    no_wrench_error,
    pick,
    read_streams,
)
from .msglayout import Decoded, decode, extract, leaves

ROSBAG1_MAGIC = b"#ROSBAG V2.0"
MCAP_MAGIC = b"\x89MCAP0\r\n"


class _RosbagsConverter:
    """The reading shared by the three formats that rosbags opens."""

    name: str = ""
    suffixes: tuple[str, ...] = ()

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
    ) -> Iterator[Trial]:
        """Yield the trials of a recording: F/T and pose streams found by their fields."""
        if time_source not in TIME_SOURCES:
            raise OptionsError(f"--time-source {time_source!r}: choose one of {', '.join(TIME_SOURCES)}")
        read = 0
        try:
            with _open(path) as reader:
                session = _Session(path, reader, self.name)
                trials = session.trials(
                    wrench_topic, pose_topic, pose_frame, time_source, split_gap, split_topic
                )
                read = session.read
        except FtlogError:
            raise
        except Exception as exc:
            raise FormatError(
                f"{path}: damaged or unreadable {self.name} ({type(exc).__name__}: {exc}); "
                f"{read} messages were read before it, nothing was written"
            ) from exc
        yield from trials


def _open(path: Path) -> AnyReader:
    try:
        return AnyReader([path], default_typestore=get_typestore(Stores.LATEST))
    except Exception as exc:
        raise FormatError(f"{path}: cannot open as a bag ({type(exc).__name__}: {exc})") from exc


class _Session:
    """One open recording: its connections, the streams found, and what has been read."""

    def __init__(self, path: Path, reader: AnyReader, format_name: str) -> None:
        self.path, self.reader, self.format = path, reader, format_name
        self.fielddefs: dict[str, Any] = reader.typestore.fielddefs
        self.read = 0
        self.connections = [
            Connection(c.topic, c.msgtype, c.msgcount, "ros1" if self._is_ros1(c) else "cdr")
            for c in reader.connections
        ]

    @staticmethod
    def _is_ros1(connection: Any) -> bool:  # noqa: ANN401 - a rosbags connection
        return type(connection.ext).__name__ == "ConnectionExtRosbag1"

    def trials(
        self,
        wrench_topic: str | None,
        pose_topic: str | None,
        pose_frame: str | None,
        time_source: str,
        split_gap: float | None,
        split_topic: str | None,
    ) -> list[Trial]:
        notes: list[str] = []
        streams = read_streams(self.connections, lambda t: leaves(self.fielddefs, t))
        wrench = pick(streams, wrench_topic, "wrench", self.path, notes, self._first_time)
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
                pose_read = self._stream(pose)
        wrench_read = self._stream(wrench)
        splits, labels = self._markers(split_topic) if split_topic else (None, [])
        used = {wrench.topic, pose_read.stream.topic if pose_read else "", split_topic or ""}
        unused = describe_topics(sorted(self.connections, key=lambda c: c.topic), used)
        if unused:
            notes.append(f"topics not read: {unused}")
        parts = TrialParts(
            self.path, self.format, wrench_read, pose_read, self.connections, self._frame(wrench), notes
        )
        return build_trials(
            parts, time_source=time_source, split_gap=split_gap, splits=splits, split_labels=labels
        )

    def _first_time(self, stream: Stream) -> int:
        """Return the log time of a stream's first message (to tell an original from a copy)."""
        firsts = [
            next((t for _, t, _ in self.reader.messages(connections=[c])), 2**63)
            for c in self._rosbags_connections(stream.topic, stream.msgtype)
        ]
        return min(firsts, default=2**63)

    def _rosbags_connections(self, topic: str, msgtype: str | None = None) -> list[Any]:
        return [c for c in self.reader.connections if c.topic == topic and msgtype in (None, c.msgtype)]

    def _messages(self, topic: str, msgtype: str | None = None) -> tuple[list[bytes], list[int], list[Any]]:
        raws: list[bytes] = []
        stamps: list[int] = []
        owners: list[Any] = []
        for connection, timestamp, raw in self.reader.messages(
            connections=self._rosbags_connections(topic, msgtype)
        ):
            raws.append(raw)
            stamps.append(timestamp)
            owners.append(connection)
            self.read += 1
        return raws, stamps, owners

    def _deserializer(self, msgtype: str, ros1: bool) -> Any:  # noqa: ANN401
        store = self.reader.typestore
        if ros1:
            return lambda raw: store.deserialize_ros1(raw, msgtype)
        return lambda raw: store.deserialize_cdr(raw, msgtype)

    def _stream(self, stream: Stream) -> Read:
        raws, stamps, owners = self._messages(stream.topic, stream.msgtype)
        ros1 = bool(owners) and self._is_ros1(owners[0])
        decoded = decode(
            self.fielddefs, stream.msgtype, raws, stream.paths(), "ros1" if ros1 else "cdr",
            self._deserializer(stream.msgtype, ros1),
        )  # fmt: skip
        return Read(stream, np.array(stamps, dtype=np.int64), decoded)

    def _frame(self, stream: Stream) -> str | None:
        """Return the header.frame_id of the first F/T message, when it has one."""
        connections = self._rosbags_connections(stream.topic, stream.msgtype)
        if not connections:
            return None
        for connection, _, raw in self.reader.messages(connections=connections[:1]):
            message = self._deserializer(stream.msgtype, self._is_ros1(connection))(raw)
            try:
                (frame,) = extract(message, ["header.frame_id"])
            except AttributeError:
                return None
            return str(frame) or None
        return None

    def _tf(self, frame: str) -> Read:
        """Return the pose of one child frame of /tf, decoded message by message."""
        topics = sorted({c.topic for c in self.connections if c.msgtype in TF_TYPES})
        if not topics:
            raise OptionsError(f"{self.path}: --pose-frame {frame!r}: the recording has no /tf topic")
        names = ("sec", "nsec", "Px", "Py", "Pz", "qx", "qy", "qz", "qw")
        rows: list[list[float]] = []
        logs: list[int] = []
        frames: set[str] = set()
        for topic in topics:
            raws, stamps, owners = self._messages(topic)
            for raw, log, owner in zip(raws, stamps, owners, strict=True):
                message: Any = self._deserializer(owner.msgtype, self._is_ros1(owner))(raw)
                for tf in message.transforms:
                    frames.add(tf.child_frame_id)
                    if tf.child_frame_id.strip("/") == frame.strip("/"):
                        t, r = tf.transform.translation, tf.transform.rotation
                        rows.append(
                            [tf.header.stamp.sec, tf.header.stamp.nanosec, t.x, t.y, t.z, r.x, r.y, r.z, r.w]
                        )
                        logs.append(log)
        if not rows:
            raise OptionsError(
                f"{self.path}: --pose-frame {frame!r} is not a /tf child frame; "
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
        raws, stamps, owners = self._messages(topic)
        if not raws:
            known = ", ".join(sorted({c.topic for c in self.connections}))
            raise OptionsError(f"{self.path}: --split-topic {topic!r} has no messages; topics: {known}")
        labels = []
        for raw, owner in zip(raws, owners, strict=True):
            message = self._deserializer(owner.msgtype, self._is_ros1(owner))(raw)
            labels.append(str(getattr(message, "data", "")))
        return np.array(stamps, dtype=np.int64), ["", *labels]


class Rosbag1Converter(_RosbagsConverter):
    """ROS 1 bag files (v2.0; uncompressed, bz2 or lz4 chunks)."""

    name: str = "rosbag1"
    suffixes: tuple[str, ...] = (".bag",)

    def probe(self, path: Path) -> bool:
        """Return True for a file that starts with the ROS bag v2.0 magic."""
        return path.is_file() and _starts_with(path, ROSBAG1_MAGIC)


class Rosbag2Converter(_RosbagsConverter):
    """ROS 2 bag folders: metadata.yaml with sqlite3 or MCAP storage, split or compressed."""

    name: str = "rosbag2"
    suffixes: tuple[str, ...] = ()

    def probe(self, path: Path) -> bool:
        """Return True for a folder with a rosbag2 metadata.yaml."""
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

    def probe(self, path: Path) -> bool:
        """Return True for a file that starts with the MCAP magic."""
        return path.is_file() and _starts_with(path, MCAP_MAGIC)


def _starts_with(path: Path, magic: bytes) -> bool:
    try:
        with path.open("rb") as stream:
            return stream.read(len(magic)) == magic
    except OSError:
        return False


rosbag1_converter = Rosbag1Converter()
rosbag2_converter = Rosbag2Converter()
mcap_converter = McapConverter()

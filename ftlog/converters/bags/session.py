"""One open bag or MCAP recording: its F/T and pose streams found, read and made into trials."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from ftlog.converters.options import ReadOptions
from ftlog.core.parts import Parts, part_rows
from ftlog.core.pose import relative_to_hole, yaw_from_quaternion
from ftlog.core.progress import expect
from ftlog.core.schema import Trial
from ftlog.errors import OptionsError

from .layout import Decoded, decode_blocks, extract
from .recordings import Recording
from .split import Recipe, split_trials
from .streams import (
    TF_TYPES,
    Read,
    Stream,
    copy_lag,
    describe_topics,
    no_wrench_error,
    pick,
    read_streams,
    with_copy_only,
)
from .trials import TrialParts, iter_trials

TF_SCANNED = 200  # /tf messages looked at to list its child frames


class Session:
    """One open recording: its connections, the streams found, and what has been read."""

    def __init__(self, path: Path, recording: Recording, format_name: str) -> None:
        self.path, self.recording, self.format = path, recording, format_name
        self.connections = recording.connections

    def trials(self, options: ReadOptions, *, parts: bool = False) -> Iterator[Trial | Parts]:
        """Yield the trials of the recording: the F/T and pose streams chosen, read, split, counted.

        `parts`: a recording of over `part_rows()` F/T messages read whole (no split) gives one
        `Parts`, read as a stream in bounded memory, where the recording allows it (`_streamable`).
        """
        wrench_topic, pose_frame, split_topic = options.wrench_topic, options.pose_frame, options.split_topic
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
        pose: Stream | None = None
        if pose_frame is None:
            pose = pick(streams, options.pose_topic, "pose", self.path, notes)
            if pose is None:
                notes.append(self._no_pose_note())
        chosen = [wrench] if pose is None or pose.topic == wrench.topic else [wrench, pose]
        expect(sum(s.count for s in chosen))  # the progress bar's total, from the index
        split = options.split_gap is not None or bool(split_topic)
        rows = part_rows()
        long = parts and not split and wrench.count > rows
        if (split or long) and pose_frame is None and self._streamable(streams, wrench, pose, wrench_topic):
            splits, labels = self._markers(split_topic) if split_topic else (None, [])
            used = {wrench.topic, pose.topic if pose else "", split_topic or ""}
            unused = describe_topics(sorted(self.connections, key=lambda c: c.topic), used)
            if unused:
                notes.append(f"topics not read: {unused}")
            ft = wrench
            frame_of = cache(lambda raw: self._frame(ft, raw))  # the first message, decoded once
            recipe = Recipe(
                self.recording, self.path, self.format, self.connections, ft, pose, notes, frame_of, options,
                splits, labels, rows if long else None,
            )  # fmt: skip
            return iter([Parts(split_trials(recipe))]) if long else split_trials(recipe)
        if pose_frame is not None:
            pose_read = self._tf(pose_frame)
        elif pose is not None:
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
        notes += self.recording.integrity_notes()
        gathered = TrialParts(
            self.path, self.format, wrench_read.read, pose_read, self.connections, frame, notes
        )
        return iter_trials(gathered, options, splits=splits, split_labels=labels)

    def relative_to_hole_frame(self, trials: Iterable[Trial | Parts], frame: str) -> Iterator[Trial | Parts]:
        """Express the pose of every trial in the frame of the hole, a /tf child frame (its median pose)."""
        hole = self._tf(frame, option="--hole-frame")
        columns = hole.decoded.columns
        x, y, z = (float(np.median(columns[c])) for c in ("Px", "Py", "Pz"))
        yaw = float(np.median(yaw_from_quaternion(*(columns[c] for c in ("qx", "qy", "qz", "qw")))))

        def moved(trial: Trial) -> Trial:
            meta = trial.meta.replaced()
            meta.user["hole_pose"] = [x, y, z, yaw]
            where = f"{x:.6g}, {y:.6g}, {z:.6g}, {yaw:.6g} (median of {len(hole.log_ns)} transforms)"
            meta.source.notes.append(f"pose made relative to the hole frame {frame!r} at x,y,z,yaw = {where}")
            return trial.with_columns(**relative_to_hole(trial.to_dict(), (x, y, z, yaw))).with_meta(meta)

        for trial in trials:
            yield trial.map(moved) if isinstance(trial, Parts) else moved(trial)

    def _upstream(
        self, streams: list[Stream], chosen: Stream, read: StreamRead, notes: list[str]
    ) -> tuple[Stream, StreamRead]:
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
            merged, copy_only, upstream_only = with_copy_only(upstream.read, copy.read)
            taken = (
                f"{copy_only} samples only the copy holds were taken from it"
                if merged.from_copy is not None
                else f"{copy_only} samples only the copy holds"
            )
            notes.append(
                f"F/T topics {upstream.read.stream.name} and {copy.read.stream.name} hold the same samples "
                f"where both have one (a republished copy, logged {abs(lag) / 1e6:.3g} ms later): "
                f"{upstream.read.stream.name} chosen, the upstream one; {taken}, {upstream_only} only the "
                "upstream one; the copy's others are counted as its duplicates; --wrench-topic NAME picks "
                "one alone"
            )
            best, best_read = upstream.read.stream, StreamRead(merged, upstream.raws_first)
        return best, best_read

    def _streamable(
        self, streams: list[Stream], wrench: Stream, pose: Stream | None, wrench_topic: str | None
    ) -> bool:
        """Return whether a split recording can be read as a stream, one trial in memory at a time.

        It can when its chunks follow each other in time (by the index) and nothing needs the
        whole F/T stream first: no other F/T topic that may be its upstream copy (unless
        --wrench-topic names one) and no pose from /tf.
        """
        if wrench_topic is None and any(
            s.has_wrench() and s is not wrench and 0.5 * wrench.count <= s.count <= 2 * wrench.count
            for s in streams
        ):
            return False
        chosen = [wrench] if pose is None else [wrench, pose]
        return all(self.recording.in_order(s.topic, s.msgtype) for s in chosen)

    def _types_of(self, topic: str) -> list[str]:
        return list(dict.fromkeys(c.msgtype for c in self.connections if c.topic == topic))

    def _stream(self, stream: Stream) -> StreamRead:
        encoding = self.recording.encoding_of(stream.msgtype)
        topic, msgtype = stream.topic, stream.msgtype
        decoded, log, first = decode_blocks(
            self.recording.fielddefs_of(msgtype), msgtype, self.recording.blocks(topic, msgtype),
            stream.paths(), encoding, self.recording.deserializer(msgtype), expected=stream.count,
        )  # fmt: skip
        return StreamRead(Read(stream, log, decoded, encoding), first)

    def _frame(self, stream: Stream, raw: bytes) -> str | None:
        """Return the header.frame_id of the first F/T message, when it has one."""
        message = self.recording.deserializer(stream.msgtype)(raw)
        try:
            (frame,) = extract(message, ["header.frame_id"])
        except (AttributeError, KeyError, TypeError, IndexError):  # a message without header.frame_id
            return None
        return str(frame) or None

    def _no_pose_note(self) -> str:
        """Say that no pose topic was found, and which /tf child frames could give one."""
        topics = sorted({c.topic for c in self.connections if c.msgtype in TF_TYPES})
        frames: set[str] = set()
        for topic in topics:
            for msgtype in self._types_of(topic):
                messages = self.recording.messages(topic, msgtype)
                deserialize = self.recording.deserializer(msgtype)
                for i in range(min(len(messages), TF_SCANNED)):
                    frames.update(str(tf.child_frame_id) for tf in deserialize(messages.raw(i)).transforms)
        if not frames:
            return "no pose: no topic with a position or orientation, and no /tf (the trial has F/T only)"
        listed = ", ".join(sorted(frames)[:12]) + (" …" if len(frames) > 12 else "")
        return f"no pose topic; /tf has the child frames {listed}: --pose-frame NAME takes the pose from one"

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
class StreamRead:
    """A stream as read, with its first raw message (for the frame id)."""

    read: Read
    raws_first: bytes | None

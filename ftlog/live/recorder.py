"""A live stream written as it lands: a standard MCAP of WrenchStamped messages, a chunk at a time."""

from __future__ import annotations

import struct
import time
from pathlib import Path
from typing import IO

from ftlog.errors import OptionsError
from ftlog.live.samples import Batch

WRENCH_TYPE = "geometry_msgs/msg/WrenchStamped"
TOPIC = "/ft_sensor/wrench"
FRAME = "ft_sensor"
FLUSH_SECONDS = 0.25  # a chunk on disk at least this often: a kill -9 loses at most this much
CDR_LE = b"\x00\x01\x00\x00"  # the CDR encapsulation header, little endian
_STAMP = struct.Struct("<iI")
_WRENCH = struct.Struct("<6d")


def wrench_schema() -> bytes:
    """Return the ros2msg definition of WrenchStamped, its dependencies included (as ros2 bag writes it)."""
    from rosbags.typesys import Stores, get_typestore  # noqa: PLC0415 - only a recorder needs it

    text, _ = get_typestore(Stores.ROS2_HUMBLE).generate_msgdef(WRENCH_TYPE, ros_version=2)
    return text.encode()


class WrenchCdr:
    """CDR of WrenchStamped for one frame id: a stamp, the string, padding, six float64."""

    def __init__(self, frame: str) -> None:
        name = frame.encode() + b"\x00"
        self.frame = struct.pack("<I", len(name)) + name
        body = 8 + len(self.frame)  # stamp, then the string, counted from after the 4-byte header
        self.pad = b"\x00" * (-body % 8)

    def encode(self, stamp_ns: int, wrench: tuple[float, ...]) -> bytes:
        """Return one message: the stamp split in seconds and nanoseconds, then force and torque."""
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        return CDR_LE + _STAMP.pack(sec, nanosec) + self.frame + self.pad + _WRENCH.pack(*wrench)


class McapRecorder:
    """Write batches to a new MCAP file (ros2 profile, CDR), a chunk flushed every FLUSH_SECONDS.

    A file already there is never overwritten (a recording is data). A process killed while
    writing leaves a file that reads up to its last chunk; `close` writes the summary.
    """

    def __init__(self, path: Path | str, *, topic: str = TOPIC, frame: str = FRAME) -> None:
        from mcap.writer import CompressionType, Writer  # noqa: PLC0415

        self.path = Path(path)
        if self.path.suffix != ".mcap":
            raise OptionsError(f"-o {self.path}: a recording is written as .mcap")
        if not self.path.parent.is_dir():
            raise OptionsError(f"-o {self.path}: folder {self.path.parent} does not exist")
        try:
            self._file: IO[bytes] = self.path.open("xb")
        except FileExistsError:
            said = "exists; a recording is never overwritten, give another name"
            raise OptionsError(f"-o {self.path}: {said}") from None
        self._writer = Writer(self._file, compression=CompressionType.ZSTD, chunk_size=1 << 20)
        self._writer.start(profile="ros2", library="ftlog record")
        schema = self._writer.register_schema(name=WRENCH_TYPE, encoding="ros2msg", data=wrench_schema())
        self._channel = self._writer.register_channel(topic=topic, message_encoding="cdr", schema_id=schema)
        self._cdr = WrenchCdr(frame)
        self._flushed = time.monotonic()
        self.written = 0
        self._writer.flush()  # type: ignore[no-untyped-call] # the header, schema and channel on disk before any sample

    def write(self, batch: Batch) -> None:
        """Add a batch's samples; a chunk goes to disk when FLUSH_SECONDS have passed."""
        log = time.time_ns()
        encode, add, channel = self._cdr.encode, self._writer.add_message, self._channel
        for stamp, values in zip(batch.stamp.tolist(), batch.wrench.tolist(), strict=True):
            add(channel_id=channel, log_time=log, data=encode(stamp, values), publish_time=log,
                sequence=self.written)  # fmt: skip
            self.written += 1
        if time.monotonic() - self._flushed >= FLUSH_SECONDS:
            self._writer.flush()  # type: ignore[no-untyped-call]
            self._flushed = time.monotonic()

    def close(self) -> None:
        """Write the last chunk and the summary (the file is then complete)."""
        self._writer.finish()  # type: ignore[no-untyped-call]
        self._file.close()

    def discard(self) -> None:
        """Close and remove the file when no sample went into it (a session that failed at once)."""
        self._file.close()
        if self.written == 0:
            self.path.unlink(missing_ok=True)
        else:  # what was recorded stays, readable up to its last chunk
            self._writer.flush()  # type: ignore[no-untyped-call]


__all__ = ["FRAME", "TOPIC", "WRENCH_TYPE", "McapRecorder", "WrenchCdr", "wrench_schema"]

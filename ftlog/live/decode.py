"""Wrench samples out of the messages of a live file: WrenchStamped fast, other types through rosbags."""

from __future__ import annotations

import struct
from typing import Any

from ftlog.converters.bags.typebook import TypeBook

WRENCH_TYPES = ("geometry_msgs/msg/WrenchStamped", "geometry_msgs/WrenchStamped")
_STAMP = struct.Struct("<iIi")  # sec, nanosec, the frame id's length
_SIX = struct.Struct("<6d")
_SIX_BE = struct.Struct(">6d")


def _wrench_of(message: Any) -> tuple[Any, Any] | None:  # noqa: ANN401 - a rosbags message
    """Return (wrench, header) of a decoded message that carries a wrench, or None."""
    wrench = getattr(message, "wrench", message)
    if hasattr(wrench, "force") and hasattr(wrench, "torque"):
        return wrench, getattr(message, "header", None)
    return None


class Decoder:
    """Decode the messages of one file's channels (ROS 2 CDR or ROS 1) into (stamp ns, six values).

    WrenchStamped in little-endian CDR is read with struct alone; other types, and ROS 1
    messages, through rosbags with the file's own definitions. A message whose type holds no
    wrench decodes to None (the follower counts its topic as not followed).
    """

    def __init__(self) -> None:
        self.book = TypeBook()
        self._kinds: dict[str, str] = {}
        self._fast: dict[str, bool] = {}  # msgtype -> its definition is the standard WrenchStamped

    def _is_fast(self, msgtype: str) -> bool:
        """Return whether `msgtype` is WrenchStamped as ROS defines it (a file may define its own)."""
        if msgtype not in self._fast:
            from rosbags.typesys import Stores, get_typestore  # noqa: PLC0415

            standard = get_typestore(Stores.ROS2_HUMBLE).fielddefs
            try:
                mine = self.book.fielddefs(msgtype)
            except KeyError:
                mine = {}
            self._fast[msgtype] = msgtype in WRENCH_TYPES[:1] and all(
                mine.get(name) == standard.get(name)
                for name in (
                    msgtype,
                    "std_msgs/msg/Header",
                    "geometry_msgs/msg/Wrench",
                    "geometry_msgs/msg/Vector3",
                )
            )
        return self._fast[msgtype]

    def add(self, msgtype: str, definition: str, encoding: str) -> None:
        """Record a type the file defines and how its messages are encoded ('cdr' or 'ros1')."""
        self.book.add(msgtype, definition)
        self._kinds[msgtype] = encoding

    def carries_wrench(self, msgtype: str) -> bool:
        """Return whether messages of `msgtype` hold a wrench (force and torque)."""
        if msgtype in WRENCH_TYPES:
            return True
        try:
            fields = self.book.fielddefs(msgtype)
        except KeyError:
            return False
        names = {name for name, _ in fields[msgtype][1]} if msgtype in fields else set()
        if {"force", "torque"} <= names:
            return True
        inner = dict(fields[msgtype][1]).get("wrench") if msgtype in fields else None
        return inner is not None

    def decode(
        self, msgtype: str, data: bytes | memoryview, log_ns: int
    ) -> tuple[int, tuple[float, ...]] | None:
        """Return (stamp ns, Fx..Mz) of one message: its header's stamp, else the time it was logged."""
        encoding = self._kinds.get(msgtype, "cdr")
        if encoding == "cdr" and len(data) >= 16 and data[1] in (0, 1) and self._is_fast(msgtype):
            sec, nanosec, length = (
                _STAMP.unpack_from(data, 4) if data[1] == 1 else struct.unpack_from(">iIi", data, 4)
            )
            at = 16 + length
            at += -(at - 4) % 8
            six = (_SIX if data[1] == 1 else _SIX_BE).unpack_from(data, at)
            stamp = sec * 1_000_000_000 + nanosec
            return (stamp if stamp > 0 else log_ns), six
        store = self.book.store(msgtype)
        message = (
            store.deserialize_ros1(bytes(data), msgtype)
            if encoding == "ros1"
            else store.deserialize_cdr(bytes(data), msgtype)
        )
        found = _wrench_of(message)
        if found is None:
            return None
        wrench, header = found
        stamp = 0
        if header is not None and hasattr(header, "stamp"):
            stamp = int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)
        f, m = wrench.force, wrench.torque
        return (stamp if stamp > 0 else log_ns), (f.x, f.y, f.z, m.x, m.y, m.z)


__all__ = ["WRENCH_TYPES", "Decoder"]

"""Bags written with the real writers of rosbags and mcap, for the converter tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

FT_SENSOR = "float32 Fx\nfloat32 Fy\nfloat32 Fz\nfloat32 Mx\nfloat32 My\nfloat32 Mz\n"
FT_SENSOR_TYPE = "robotiq_ft_sensor/msg/ft_sensor"
START = 1_700_000_000_000_000_000


def typestore(ros1: bool):
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    store.register(get_types_from_msg(FT_SENSOR, FT_SENSOR_TYPE))
    if "tf2_msgs/msg/TFMessage" not in store.types:
        store.register(
            get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage")
        )
    return store


def _time(store, ns: int):
    return store.types["builtin_interfaces/msg/Time"](sec=int(ns // 10**9), nanosec=int(ns % 10**9))


def _header(store, ns: int, frame: str, seq: int, ros1: bool):
    header = store.types["std_msgs/msg/Header"]
    if ros1:
        return header(seq=seq, stamp=_time(store, ns), frame_id=frame)
    return header(stamp=_time(store, ns), frame_id=frame)


def wrench(store, ns: int, values, *, frame="ft_link", seq=0, ros1=True):
    t = store.types
    vector = t["geometry_msgs/msg/Vector3"]
    body = t["geometry_msgs/msg/Wrench"](force=vector(*values[:3]), torque=vector(*values[3:]))
    return t["geometry_msgs/msg/WrenchStamped"](header=_header(store, ns, frame, seq, ros1), wrench=body)


def pose(store, ns: int, xyz, yaw: float, *, seq=0, ros1=True):
    t = store.types
    point = t["geometry_msgs/msg/Point"](*xyz)
    quat = t["geometry_msgs/msg/Quaternion"](0.0, 0.0, float(np.sin(yaw / 2)), float(np.cos(yaw / 2)))
    body = t["geometry_msgs/msg/Pose"](position=point, orientation=quat)
    return t["geometry_msgs/msg/PoseStamped"](header=_header(store, ns, "world", seq, ros1), pose=body)


def ft_sensor(store, values):
    return store.types[FT_SENSOR_TYPE](*[float(v) for v in values])


def signal(n: int, rate: float = 100.0):
    """Return (stamps ns, (n, 6) wrench) of a simple push."""
    stamps = START + np.round(np.arange(n) * 1e9 / rate).astype(np.int64)
    t = np.arange(n) / rate
    values = np.column_stack([np.sin(t), np.cos(t), -30 * (t > 1), 0.1 * t, -0.2 * t, 0.01 * np.ones(n)])
    return stamps, values


def write_ros1(path: Path, messages, *, compression: str | None = None, extra_topics=(), chunk_bytes=None):
    """messages: list of (topic, msgtype, log ns, message object)."""
    store = typestore(ros1=True)
    writer = Writer1(path)
    if chunk_bytes is not None:
        writer.chunk_threshold = chunk_bytes
    if compression:
        writer.set_compression(Writer1.CompressionFormat[compression.upper()])
    with writer:
        _write_all(writer, store, messages, store.serialize_ros1)
        for topic, msgtype in extra_topics:
            writer.add_connection(topic, msgtype, typestore=store)
    return path


def _write_all(writer, store, messages, serialize):
    connections = {}
    for topic, msgtype, log, message in messages:
        if topic not in connections:
            connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
        writer.write(connections[topic], int(log), serialize(message, msgtype))


def write_ros2(path: Path, messages, *, storage: str = "sqlite3", compression: str | None = None):
    store = typestore(ros1=False)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    writer = Writer2(path, version=8, storage_plugin=plugin)
    if compression:
        writer.set_compression(CompressionMode[compression.upper()], CompressionFormat.ZSTD)
    with writer:
        _write_all(writer, store, messages, store.serialize_cdr)
    return path


def push(n=300, *, ros1=True, pose_every=2, frame="ft_link"):
    """Messages of one push: WrenchStamped on /ft at 100 Hz, PoseStamped on /peg at 50 Hz."""
    store = typestore(ros1)
    stamps, values = signal(n)
    messages = [
        (
            "/ft",
            "geometry_msgs/msg/WrenchStamped",
            s + 500_000,
            wrench(store, s, v, seq=i, ros1=ros1, frame=frame),
        )
        for i, (s, v) in enumerate(zip(stamps, values, strict=True))
    ]
    for i in range(0, n, pose_every):
        s = stamps[i] + 2_000_000
        messages.append(
            (
                "/peg",
                "geometry_msgs/msg/PoseStamped",
                s,
                pose(store, s, (0.001 * i, 0.002, 0.01), 0.01 * i, ros1=ros1),
            )
        )
    messages.sort(key=lambda m: m[2])
    return messages, stamps, values


def write_mcap(path: Path, channels, *, chunk_size: int = 1024 * 1024):
    """Write a standalone MCAP with the mcap writer.

    channels: list of (topic, message encoding, schema name, schema encoding, schema data,
    [(log ns, payload bytes), ...]).
    """
    from mcap.writer import Writer

    with path.open("wb") as stream:
        writer = Writer(stream, chunk_size=chunk_size)
        writer.start()
        for topic, encoding, name, schema_encoding, data, messages in channels:
            schema = writer.register_schema(name=name, encoding=schema_encoding, data=data)
            channel = writer.register_channel(topic=topic, message_encoding=encoding, schema_id=schema)
            for sequence, (log, payload) in enumerate(messages):
                writer.add_message(channel_id=channel, log_time=int(log), data=payload, publish_time=int(log),
                                   sequence=sequence)  # fmt: skip
        writer.finish()
    return path


def ros2_schema(msgtype: str) -> bytes:
    store = typestore(ros1=False)
    text, _ = store.generate_msgdef(msgtype, ros_version=2)
    return text.encode()


def protobuf_wrench():
    """A protobuf message class lab.Wrench {Vector3 force, torque; int64 stamp_ns} and its schema bytes."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    proto = descriptor_pb2.FileDescriptorProto(name="lab_ft.proto", package="lab", syntax="proto3")
    vector = proto.message_type.add(name="Vector3")
    for number, axis in enumerate("xyz", start=1):
        vector.field.add(name=axis, number=number, type=1, label=1)  # double, optional
    wrench = proto.message_type.add(name="Wrench")
    wrench.field.add(name="force", number=1, type=11, label=1, type_name=".lab.Vector3")
    wrench.field.add(name="torque", number=2, type=11, label=1, type_name=".lab.Vector3")
    wrench.field.add(name="stamp_ns", number=3, type=3, label=1)  # int64
    wrench.field.add(name="frame", number=4, type=9, label=1)  # string
    files = descriptor_pb2.FileDescriptorSet(file=[proto])
    pool = descriptor_pool.DescriptorPool()
    pool.Add(proto)
    return message_factory.GetMessageClass(
        pool.FindMessageTypeByName("lab.Wrench")
    ), files.SerializeToString()

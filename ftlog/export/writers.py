"""Trials written back out as other tools read them: the paper's CSV, ROS 1/2 bags, MCAP and Rerun .rrd."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from ftlog.core.names import NameBook
from ftlog.core.schema import POSE, STAMP, TIME, Trial
from ftlog.core.vocab import EXPORT_FORMATS
from ftlog.errors import OptionsError
from ftlog.store.atomic import write_atomically

WRENCH_TOPIC = "/ft_sensor/wrench"
POSE_TOPIC = "/peg_pose"
TF_TOPIC = "/tf"
FORMATS = EXPORT_FORMATS
WRENCH_TYPE = "geometry_msgs/msg/WrenchStamped"
POSE_TYPE = "geometry_msgs/msg/PoseStamped"
TF_TYPE = "tf2_msgs/msg/TFMessage"
PAPER_COLUMNS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz", "Px", "Py", "Pz", "Az", "t", "cont")
START_NS = 1_500_000_000_000_000_000  # stamps of trials without absolute time start here


# Formats that write a folder of the same name per trial (a ROS 2 bag): one of them to a folder.
BAG_FOLDERS = ("rosbag2", "rosbag2-sqlite3")


def export_all(
    trials: Sequence[Trial] | Callable[[], Sequence[Trial]], out: Path | str, formats: Sequence[str]
) -> dict[str, list[Path]]:
    """Write trials in every format asked for into the folder `out`; return the paths by format.

    Formats whose files would take the same names are refused before anything is read or
    written (`trials` may be a function that reads them, called once the formats are sound).
    """
    formats = list(dict.fromkeys(formats))
    unknown = [f for f in formats if f not in FORMATS]
    if unknown:
        raise OptionsError(f"unknown export format {unknown[0]!r}; known: {', '.join(FORMATS)}")
    folders = [f for f in formats if f in BAG_FOLDERS]
    if len(folders) > 1:
        raise OptionsError(
            f"--to {folders[0]} and --to {folders[1]} both write a bag folder per trial under the trial's "
            "name: export them to two -o folders"
        )
    got = trials() if callable(trials) else trials
    return {fmt: export(got, out, fmt) for fmt in formats}


def export(trials: Sequence[Trial], out: Path | str, fmt: str) -> list[Path]:
    """Write trials as `fmt` into the folder `out` (one file or bag per trial); return the paths."""
    out = Path(out)
    if fmt not in FORMATS:
        raise OptionsError(f"unknown export format {fmt!r}; known: {', '.join(FORMATS)}")
    if out.exists() and not out.is_dir():
        raise OptionsError(f"{out} is a file, not a folder: give the folder to export into")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OptionsError(f"{out}: cannot make the folder ({exc.strerror})") from None
    written = []
    names = NameBook()
    for trial in trials:
        name = names.name(trial.meta.id)
        if fmt == "csv":
            path = out / f"{name}.csv"
            write_atomically(path, partial(write_csv, trial))
        elif fmt == "rosbag1":
            path = out / f"{name}.bag"
            write_atomically(path, partial(write_rosbag1, trial))
        elif fmt == "mcap":
            path = out / f"{name}.mcap"
            write_atomically(path, partial(write_mcap, trial))
        elif fmt == "rrd":
            from ftlog.view.rrdfiles import save_rrd  # noqa: PLC0415 - rerun loads only here (atomic itself)

            path = save_rrd(trial, out / f"{name}.rrd")
        else:
            path = out / name
            storage = "sqlite3" if fmt == "rosbag2-sqlite3" else "mcap"
            write_atomically(path, partial(write_rosbag2, trial, storage=storage))
        written.append(path)
    return written


def write_csv(trial: Trial, path: Path) -> None:
    """Write the paper's per-trial layout: Fx..Mz in N and N·m, Px..Pz in mm, Az in degrees, t, cont."""
    scale = {"Px": 1e3, "Py": 1e3, "Pz": 1e3, "Az": 180.0 / math.pi}
    header = [
        f"{c} (mm)" if c in ("Px", "Py", "Pz") else "Az (deg)" if c == "Az" else c for c in PAPER_COLUMNS
    ]
    columns = [trial[c] * scale.get(c, 1.0) for c in PAPER_COLUMNS]
    with path.open("w") as stream:
        stream.write(",".join(header) + "\n")
        for row in zip(*columns, strict=True):
            stream.write(",".join(_number(v) for v in row) + "\n")


def _number(value: Any) -> str:  # noqa: ANN401 - numpy scalars
    if isinstance(value, np.integer):
        return str(int(value))
    return "" if math.isnan(value) else repr(float(value))


def _stamps(trial: Trial) -> np.ndarray[Any, Any]:
    if STAMP in trial:
        return np.asarray(trial[STAMP])
    return START_NS + np.round(trial[TIME] * 1e9).astype(np.int64)


def _messages(trial: Trial, store: Any, *, ros1: bool) -> Iterable[tuple[str, str, int, Any]]:  # noqa: ANN401
    """Yield (topic, type, log ns, message) of a trial in log-time order: wrench, pose and /tf."""
    t = store.types
    stamps = _stamps(trial)
    wrench = trial.wrench
    has_pose = np.isfinite(np.column_stack([trial[c] for c in POSE])).all(axis=1)
    frame = trial.meta.sensor_frame or "ft_sensor"
    for i, ns in enumerate(stamps.tolist()):
        stamp = t["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
        header = _header(t, stamp, frame, i, ros1=ros1)
        force = t["geometry_msgs/msg/Vector3"](*(float(v) for v in wrench[i, :3]))
        torque = t["geometry_msgs/msg/Vector3"](*(float(v) for v in wrench[i, 3:]))
        body = t["geometry_msgs/msg/Wrench"](force=force, torque=torque)
        yield WRENCH_TOPIC, WRENCH_TYPE, ns, t[WRENCH_TYPE](header=header, wrench=body)
        if not has_pose[i]:
            continue
        x, y, z, yaw = (float(trial[c][i]) for c in POSE)
        quat = t["geometry_msgs/msg/Quaternion"](0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
        pose_header = _header(t, stamp, "hole", i, ros1=ros1)
        pose = t["geometry_msgs/msg/Pose"](position=t["geometry_msgs/msg/Point"](x, y, z), orientation=quat)
        yield POSE_TOPIC, POSE_TYPE, ns, t[POSE_TYPE](header=pose_header, pose=pose)
        translation = t["geometry_msgs/msg/Vector3"](x, y, z)
        transform = t["geometry_msgs/msg/Transform"](translation=translation, rotation=quat)
        stamped = t["geometry_msgs/msg/TransformStamped"](
            header=pose_header, child_frame_id="peg", transform=transform
        )
        yield TF_TOPIC, TF_TYPE, ns, t[TF_TYPE](transforms=[stamped])


def _header(t: Any, stamp: Any, frame: str, seq: int, *, ros1: bool) -> Any:  # noqa: ANN401 - rosbags types
    if ros1:
        return t["std_msgs/msg/Header"](seq=seq, stamp=stamp, frame_id=frame)
    return t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)


def _typestore(*, ros1: bool) -> Any:  # noqa: ANN401 - a rosbags Typestore
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # noqa: PLC0415

    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    if TF_TYPE not in store.types:
        store.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", TF_TYPE))
    return store


def _write_messages(writer: Any, store: Any, trial: Trial, *, ros1: bool) -> None:  # noqa: ANN401 - rosbags
    """Write the messages of a trial through a rosbags writer, one connection per topic."""
    serialize = store.serialize_ros1 if ros1 else store.serialize_cdr
    connections: dict[str, Any] = {}
    for topic, msgtype, log, message in _messages(trial, store, ros1=ros1):
        if topic not in connections:
            connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
        writer.write(connections[topic], log, serialize(message, msgtype))


def write_rosbag1(trial: Trial, path: Path) -> None:
    """Write a ROS 1 bag (lz4 chunks): WrenchStamped, PoseStamped and /tf of the peg."""
    from rosbags.rosbag1 import Writer  # noqa: PLC0415

    store = _typestore(ros1=True)
    writer = Writer(path)
    writer.set_compression(Writer.CompressionFormat.LZ4)
    with writer:
        _write_messages(writer, store, trial, ros1=True)


def write_rosbag2(trial: Trial, path: Path, *, storage: str = "mcap") -> None:
    """Write a ROS 2 bag folder (MCAP or sqlite3 storage) with the same topics."""
    from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: PLC0415

    store = _typestore(ros1=False)
    plugin = StoragePlugin.SQLITE3 if storage == "sqlite3" else StoragePlugin.MCAP
    with Writer(path, version=8, storage_plugin=plugin) as writer:
        _write_messages(writer, store, trial, ros1=False)


def write_mcap(trial: Trial, path: Path) -> None:
    """Write a standalone MCAP file (ros2msg schemas, CDR messages) with the mcap writer."""
    from mcap.writer import CompressionType, Writer  # noqa: PLC0415

    store = _typestore(ros1=False)
    with path.open("wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library="ftlog")
        channels: dict[str, int] = {}
        for sequence, (topic, msgtype, log, message) in enumerate(_messages(trial, store, ros1=False)):
            if topic not in channels:
                text, _ = store.generate_msgdef(msgtype, ros_version=2)
                schema = writer.register_schema(name=msgtype, encoding="ros2msg", data=text.encode())
                channels[topic] = writer.register_channel(
                    topic=topic, message_encoding="cdr", schema_id=schema
                )
            data = store.serialize_cdr(message, msgtype)
            writer.add_message(
                channel_id=channels[topic], log_time=log, data=data, publish_time=log, sequence=sequence
            )
        writer.finish()  # type: ignore[no-untyped-call]


__all__ = [
    "BAG_FOLDERS",
    "FORMATS",
    "export",
    "export_all",
    "write_csv",
    "write_mcap",
    "write_rosbag1",
    "write_rosbag2",
]

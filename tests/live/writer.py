"""A writer that records a trial slowly, as a recorder does: `python -m tests.live.writer KIND OUT`.

KIND is mcap (chunked, a chunk flushed every few messages), mcap-unchunked, bag-mcap (a ROS 2
bag folder with MCAP storage), bag-sqlite3 (sqlite3 in WAL mode, committed as it goes), rosbag1
(NAME.bag.active, chunk by chunk, renamed NAME.bag at the end) or csv (lines appended and flushed).
A bag's metadata.yaml is written at the end, as rosbag2 does.
"""

from __future__ import annotations

import argparse
import shutil
import sqlite3
import tempfile
import time
from pathlib import Path

import numpy as np

from ftlog.live.recorder import TOPIC, WRENCH_TYPE, WrenchCdr, wrench_schema
from ftlog.sim.synthetic import make_trial

START_NS = 1_700_000_000_000_000_000


def samples(seed: int, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Return the stamps (ns) and F/T of a synthetic push."""
    trial = make_trial(seed=seed, duration=duration)
    stamps = START_NS + np.round(trial["t"] * 1e9).astype(np.int64)
    return stamps, trial.wrench


def paced(n: int, speed: float, every: int):
    """Yield (start, stop) slices of `every` samples, `speed` samples a second."""
    began = time.monotonic()
    for start in range(0, n, every):
        wait = began + start / speed - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        yield start, min(n, start + every)


def write_mcap(path: Path, stamps, wrench, speed: float, *, chunked: bool) -> None:
    from mcap.writer import CompressionType, Writer

    cdr = WrenchCdr("ft_sensor")
    with path.open("wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD, use_chunking=chunked)
        writer.start(profile="ros2", library="tests.live.writer")
        schema = writer.register_schema(name=WRENCH_TYPE, encoding="ros2msg", data=wrench_schema())
        channel = writer.register_channel(topic=TOPIC, message_encoding="cdr", schema_id=schema)
        writer.flush()
        for start, stop in paced(len(stamps), speed, 10):
            for i in range(start, stop):
                ns = int(stamps[i])
                writer.add_message(
                    channel_id=channel,
                    log_time=ns,
                    publish_time=ns,
                    sequence=i,
                    data=cdr.encode(ns, tuple(wrench[i])),
                )
            writer.flush()
        writer.finish()


def write_sqlite3(path: Path, stamps, wrench, speed: float) -> None:
    reference = _reference_bag("sqlite3", stamps[:1], wrench[:1])
    ddl = sqlite3.connect(next(reference.glob("*.db3")))
    statements = [row[0] for row in ddl.execute("SELECT sql FROM sqlite_master WHERE sql IS NOT NULL")]
    definitions = ddl.execute(
        "SELECT topic_type, encoding, encoded_message_definition, "
        "type_description_hash FROM message_definitions"
    ).fetchall()
    topics = ddl.execute(
        "SELECT id, name, type, serialization_format, offered_qos_profiles, type_description_hash FROM topics"
    ).fetchall()
    ddl.close()
    db = sqlite3.connect(path / f"{path.name}_0.db3", isolation_level=None)
    db.execute("PRAGMA journal_mode=WAL")
    for statement in statements:
        db.execute(statement)
    db.executemany(
        "INSERT INTO message_definitions (topic_type, encoding, encoded_message_definition, "
        "type_description_hash) VALUES (?, ?, ?, ?)",
        definitions,
    )
    db.executemany("INSERT INTO topics VALUES (?, ?, ?, ?, ?, ?)", topics)
    cdr = WrenchCdr("ft_sensor")
    for start, stop in paced(len(stamps), speed, 10):
        rows = [(1, int(stamps[i]), cdr.encode(int(stamps[i]), tuple(wrench[i]))) for i in range(start, stop)]
        db.execute("BEGIN")
        db.executemany("INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)", rows)
        db.execute("COMMIT")
    db.close()
    _metadata(path, reference, f"{path.name}_0.db3", stamps)


def _reference_bag(storage: str, stamps, wrench) -> Path:
    """Write the messages with rosbags itself, for its schema and metadata.yaml."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    folder = Path(tempfile.mkdtemp(prefix="ftlog-ref-")) / "bag"
    plugin = StoragePlugin.SQLITE3 if storage == "sqlite3" else StoragePlugin.MCAP
    cdr = WrenchCdr("ft_sensor")
    with Writer(folder, version=8, storage_plugin=plugin) as writer:
        connection = writer.add_connection(TOPIC, WRENCH_TYPE, typestore=store)
        for ns, values in zip(stamps.tolist(), wrench.tolist(), strict=True):
            writer.write(connection, int(ns), cdr.encode(int(ns), tuple(values)))
    return folder


def _metadata(path: Path, reference: Path, name: str, stamps) -> None:
    """Write metadata.yaml as rosbag2 does at the end: the reference's, for this bag's file and counts."""
    full = _reference_bag("sqlite3" if name.endswith(".db3") else "mcap", stamps, np.zeros((len(stamps), 6)))
    text = (full / "metadata.yaml").read_text()
    text = text.replace(next(p.name for p in full.iterdir() if p.name != "metadata.yaml"), name)
    (path / "metadata.yaml").write_text(text)
    shutil.rmtree(reference.parent, ignore_errors=True)
    shutil.rmtree(full.parent, ignore_errors=True)


def write_rosbag1(path: Path, stamps, wrench, speed: float) -> None:
    """Write NAME.bag.active chunk by chunk, as `rosbag record` does, and rename it to NAME.bag at the end."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    t = store.types
    writer = Writer(path)
    writer.chunk_threshold = 2048  # rosbag record's is 768 KiB: the same records, sooner
    writer.open()
    connection = writer.add_connection(TOPIC, WRENCH_TYPE, typestore=store)
    for start, stop in paced(len(stamps), speed, 10):
        for i in range(start, stop):
            ns = int(stamps[i])
            stamp = t["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
            f, m = (
                t["geometry_msgs/msg/Vector3"](*(float(v) for v in part))
                for part in (wrench[i, :3], wrench[i, 3:])
            )
            message = t[WRENCH_TYPE](
                header=t["std_msgs/msg/Header"](seq=i, stamp=stamp, frame_id="ft_sensor"),
                wrench=t["geometry_msgs/msg/Wrench"](force=f, torque=m),
            )
            writer.write(connection, ns, store.serialize_ros1(message, WRENCH_TYPE))
        writer.bio.flush()
    writer.close()
    path.rename(path.with_name(path.name.removesuffix(".active")))


def write_csv(path: Path, stamps, wrench, speed: float) -> None:
    with path.open("w") as stream:
        stream.write("time,Fx,Fy,Fz,Mx,My,Mz\n")
        stream.flush()
        for start, stop in paced(len(stamps), speed, 10):
            for i in range(start, stop):
                t = (int(stamps[i]) - START_NS) / 1e9
                stream.write(f"{t:.6f}," + ",".join(f"{v:.6f}" for v in wrench[i]) + "\n")
            stream.flush()


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument(
        "kind", choices=["mcap", "mcap-unchunked", "bag-mcap", "bag-sqlite3", "rosbag1", "csv"]
    )
    parser.add_argument("out", type=Path)
    parser.add_argument("--speed", type=float, default=400.0, help="samples written a second")
    parser.add_argument("--seconds", type=float, default=4.0, help="the trial's length")
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args()
    stamps, wrench = samples(args.seed, args.seconds)
    if args.kind.startswith("mcap"):
        write_mcap(args.out, stamps, wrench, args.speed, chunked=args.kind == "mcap")
    elif args.kind == "bag-mcap":
        args.out.mkdir()
        write_mcap(args.out / f"{args.out.name}_0.mcap", stamps, wrench, args.speed, chunked=True)
        _metadata(args.out, _reference_bag("mcap", stamps[:1], wrench[:1]), f"{args.out.name}_0.mcap", stamps)
    elif args.kind == "bag-sqlite3":
        args.out.mkdir()
        write_sqlite3(args.out, stamps, wrench, args.speed)
    elif args.kind == "rosbag1":
        write_rosbag1(args.out, stamps, wrench, args.speed)
    else:
        write_csv(args.out, stamps, wrench, args.speed)


if __name__ == "__main__":
    main()

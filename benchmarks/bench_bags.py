"""Bag and MCAP -> dataset throughput, beside the loops people write by hand, in one run.

Run: python benchmarks/bench_bags.py [--messages N] [--repeat K]. Writes N WrenchStamped messages
(100 Hz, constant frame_id) as a ROS 1 bag, a ROS 2 bag (MCAP storage), a ROS 2 bag (sqlite3)
and a standalone MCAP, then times, each as the median of K runs:
  ftlog convert (file -> Parquet dataset, end to end, in a subprocess for its peak RSS; the file
  converted twice there: the second time is what each file of a batch costs, the first time
  and the process wall time are printed beside it),
  the rosbags AnyReader + deserialize loop (decode only, no output),
  the mcap-ros2 decoded-message loop on the MCAP (decode only),
  `rerun mcap convert` on the MCAP (Rust, to .rrd).
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

MSGTYPE = "geometry_msgs/msg/WrenchStamped"
FRAME = b"ft_sensor_link"


def ros1_records(n: int, trial: int | None = None) -> list[bytes]:
    """Serialized ROS 1 WrenchStamped messages, built with numpy (the layout rosbags writes)."""
    dtype = np.dtype([("seq", "<u4"), ("sec", "<u4"), ("nsec", "<u4"), ("len", "<u4"),
                      ("frame", f"S{len(FRAME)}"), ("w", "<f8", 6)])  # fmt: skip
    return _records(n, dtype, trial)


def cdr_records(n: int, trial: int | None = None) -> list[bytes]:
    """Serialized CDR WrenchStamped messages (encapsulation, stamp, frame_id + NUL, padding, wrench)."""
    frame = len(FRAME) + 1
    pad = -(8 + 4 + frame) % 8
    fields = [("enc", "<u4"), ("sec", "<i4"), ("nsec", "<u4"), ("len", "<u4"), ("frame", f"S{frame}")]
    fields += [("pad", f"S{pad}" if pad else "V0"), ("w", "<f8", 6)]
    dtype = np.dtype(fields)
    return _records(n, dtype, trial)


def _records(n: int, dtype: np.dtype, trial: int | None = None) -> list[bytes]:
    stamps = stamps_of(n, trial)
    rows = np.zeros(n, dtype)
    if "seq" in dtype.names:
        rows["seq"] = np.arange(n)
        rows["len"] = len(FRAME)
        rows["frame"] = FRAME
    else:
        rows["enc"] = 0x00000100  # bytes 00 01 00 00: CDR little-endian
        rows["len"] = len(FRAME) + 1
        rows["frame"] = FRAME + b"\0"
    rows["sec"] = stamps // 10**9
    rows["nsec"] = stamps % 10**9
    rng = np.random.default_rng(0)
    rows["w"] = rng.normal(0, 10, (n, 6))
    raw = rows.tobytes()
    size = dtype.itemsize
    return [raw[i * size : (i + 1) * size] for i in range(n)]


PAUSE_NS = 2_000_000_000  # the pause between two trials of a split recording


def stamps_of(n: int, trial: int | None = None) -> np.ndarray:
    """Header stamps at 100 Hz, with a 2 s pause after every `trial` messages (None: one trial)."""
    stamps = 1_700_000_000_000_000_000 + np.arange(n, dtype=np.int64) * 10_000_000
    if trial is not None:
        stamps += (np.arange(n, dtype=np.int64) // trial) * PAUSE_NS
    return stamps


def write_files(folder: Path, n: int, trial: int | None = None) -> dict[str, Path]:
    """Write n messages as the four files; with `trial`, a 2 s pause after every `trial` messages."""
    store1 = get_typestore(Stores.ROS1_NOETIC)
    store2 = get_typestore(Stores.ROS2_HUMBLE)
    stamps = stamps_of(n, trial) + 500_000
    files = {
        "ros1 bag": folder / "push.bag",
        "ros2 mcap": folder / "push_mcap",
        "ros2 db3": folder / "push_db3",
    }
    with Writer1(files["ros1 bag"]) as writer:
        connection = writer.add_connection("/ft", MSGTYPE, typestore=store1)
        for stamp, raw in zip(stamps.tolist(), ros1_records(n, trial), strict=True):
            writer.write(connection, stamp, raw)
    cdr = cdr_records(n, trial)
    for key, plugin in (("ros2 mcap", StoragePlugin.MCAP), ("ros2 db3", StoragePlugin.SQLITE3)):
        with Writer2(files[key], version=8, storage_plugin=plugin) as writer2:
            connection2 = writer2.add_connection("/ft", MSGTYPE, typestore=store2)
            for stamp, raw in zip(stamps.tolist(), cdr, strict=True):
                writer2.write(connection2, stamp, raw)
    files["mcap"] = next(files["ros2 mcap"].glob("*.mcap"))
    return files


def rosbags_loop(path: Path) -> int:
    count = 0
    values = []
    with AnyReader([path]) as reader:
        for connection, _, raw in reader.messages():
            message = reader.deserialize(raw, connection.msgtype)
            w = message.wrench
            values.append((message.header.stamp.sec, w.force.x, w.force.y, w.force.z,
                           w.torque.x, w.torque.y, w.torque.z))  # fmt: skip
            count += 1
    return count


def mcap_loop(path: Path) -> int:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    count = 0
    values = []
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, _, _, message in reader.iter_decoded_messages():
            w = message.wrench
            values.append((w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z))
            count += 1
    return count


def ftlog_convert(path: Path, warmup: Path, out: Path) -> tuple[float, float, float, float]:
    """Convert in a fresh process; return (cold s, warm s, process wall s, peak RSS MB).

    cold: the first conversion after the imports; warm: the same file again after it (what each
    file of a long batch pays, lazy imports and first-call costs paid); wall: the process less its
    second conversion, i.e. one `ftlog convert` from a shell, Python start and imports included.
    Peak memory is the process's VmHWM (ru_maxrss would count the parent's pages from before exec).
    """
    script = (
        "import sys, time; import ftlog.converters.bags.reader, pyarrow.parquet; "
        "from ftlog.batch.conversion import convert; "
        "t = time.perf_counter(); r = convert([sys.argv[1]], sys.argv[3] + '-cold', jobs=1); "
        "cold = time.perf_counter() - t; assert r.ok, r.failed[0].error; "
        "t = time.perf_counter(); r = convert([sys.argv[1]], sys.argv[3] + '-warm', jobs=1); "
        "warm = time.perf_counter() - t; "
        "hwm = [l for l in open('/proc/self/status') if l.startswith('VmHWM')][0].split()[1]; "
        "print(cold, warm, int(hwm) / 1024)"
    )
    start = time.perf_counter()
    result = subprocess.run(
        [sys.executable, "-c", script, str(path), str(warmup), str(out)],
        capture_output=True,
        text=True,
        check=True,
    )
    cold, warm, rss = (float(v) for v in result.stdout.split())
    wall = time.perf_counter() - start - warm  # the process as if it had converted once
    return cold, warm, wall, rss


def timed(run, *args, **kwargs) -> float:
    start = time.perf_counter()
    run(*args, **kwargs)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--messages", type=int, default=200_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    n = args.messages
    work = Path(tempfile.mkdtemp(prefix="ftlog-bench-bags-"))
    rerun = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    try:
        start = time.perf_counter()
        files = write_files(work, n)
        print(f"{n} WrenchStamped messages per file, written in {time.perf_counter() - start:.1f} s")
        rows = []
        for name, path in files.items():
            colds, warms, walls, rss = [], [], [], 0.0
            for i in range(args.repeat):
                cold, warm, wall, peak = ftlog_convert(path, path, work / f"out-{name.replace(' ', '_')}-{i}")
                colds.append(cold)
                warms.append(warm)
                walls.append(wall)
                rss = max(rss, peak)
            ours = statistics.median(warms)
            first = statistics.median(colds)
            anchors_wall = statistics.median(walls)
            anchors = {
                "rosbags loop": statistics.median(timed(rosbags_loop, path) for _ in range(args.repeat))
            }
            if name == "mcap":
                anchors["mcap-ros2 loop"] = statistics.median(
                    timed(mcap_loop, path) for _ in range(args.repeat)
                )
                rrd = work / "out.rrd"
                anchors["rerun mcap convert"] = statistics.median(
                    timed(
                        subprocess.run,
                        [rerun, "mcap", "convert", str(path), "-o", str(rrd)],
                        capture_output=True,
                        check=True,
                    )
                    for _ in range(args.repeat)
                )
            rows.append((name, ours, first, anchors_wall, rss, anchors))
        for name, ours, first, wall, rss, anchors in rows:
            line = f"{name:10s} ftlog convert {ours:6.3f} s = {n / ours / 1e6:5.2f} M msg/s"
            print(f"{line} (first file {first:.3f} s, process wall {wall:.3f} s), peak RSS {rss:4.0f} MB")
            for anchor, seconds in anchors.items():
                print(f"{'':10s}   {anchor:20s} {seconds:6.3f} s = {n / seconds / 1e6:5.2f} M msg/s;"
                      f" ftlog is {seconds / ours:5.1f}x")  # fmt: skip
    finally:
        shutil.rmtree(work)


if __name__ == "__main__":
    main()

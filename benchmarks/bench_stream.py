"""Whole-process conversion time and peak memory at 1 M, 4 M, … messages, beside the anchors, in one run.

Run: python benchmarks/bench_stream.py [--sizes 1,4,16] [--repeat 3]. For each size (millions of
WrenchStamped messages at 100 Hz, a 2 s pause after every 500 k) it writes a ROS 1 bag, a ROS 2
bag with MCAP storage, a ROS 2 bag with sqlite3 storage and a standalone MCAP, then runs each
command as a fresh process under /usr/bin/time -v (wall time, user+system CPU, peak RSS), the
median of --repeat runs:

  ftlog convert FILE -o DIR          (every file: one trial of all the messages, read whole)
  ftlog convert FILE -o DIR --split-gap 1  (every file: trials of 500 k, read as a stream)
  ftlog convert X.mcap -o x.rrd      (the MCAP: one trial; and with --split-gap 1, trials of 500 k)
  rerun mcap convert X.mcap -o x.rrd (the anchor on the MCAP: Rust, an opaque struct per message)
  the rosbags AnyReader loop         (the anchor on every file: deserialize each message, no output)

The issues' targets: peak <= 300 MB for recordings split into trials of <= 1 M samples, and <= 400 MB
for one trial of any length read whole (to a dataset or to .rrd); ftlog to a dataset at least as
fast as `rerun mcap convert`; to .rrd within 1.5x of it; ROS 1 >= 10x the rosbags loop; sqlite3 >= 5x.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_bags import write_files

BIN = Path(sys.executable).parent
TRIAL = 500_000  # messages between two 2 s pauses: the trials of --split-gap 1
ROSBAGS_LOOP = """
import sys
from pathlib import Path
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
rows = []
with AnyReader([Path(sys.argv[1])], default_typestore=get_typestore(Stores.LATEST)) as reader:
    for connection, _, raw in reader.messages():
        m = reader.deserialize(raw, connection.msgtype)
        w = m.wrench
        rows.append((m.header.stamp.sec, w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z))
print(len(rows))
"""


def installed_env() -> dict[str, str]:
    """Return the environment of a user's install: ftlog's bytecode compiled (pip compiles it).

    A shell that sets PYTHONDONTWRITEBYTECODE (this machine's does) would otherwise make every
    run compile ftlog's sources again, 0.1 s that no installed ftlog pays.
    """
    package = Path(__file__).resolve().parents[1] / "ftlog"
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(package)], check=True)
    return {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


ENV: dict[str, str] = {}


def measure(command: list[str]) -> tuple[float, float, float]:
    """Return (wall s, CPU s, peak RSS MB) of one run of `command`."""
    if not ENV:
        ENV.update(installed_env())
    done = subprocess.run(["/usr/bin/time", "-v", *command], capture_output=True, text=True, check=False,
                          env=ENV)  # fmt: skip
    if done.returncode != 0:
        msg = f"{' '.join(command)} failed: {done.stderr[-500:]}"
        raise RuntimeError(msg)
    wall = re.search(r"Elapsed \(wall clock\) time.*: (?:(\d+):)?(\d+):([\d.]+)", done.stderr)
    user = re.search(r"User time \(seconds\): ([\d.]+)", done.stderr)
    system = re.search(r"System time \(seconds\): ([\d.]+)", done.stderr)
    peak = re.search(r"Maximum resident set size \(kbytes\): (\d+)", done.stderr)
    assert wall, done.stderr
    assert user, done.stderr
    assert system, done.stderr
    assert peak, done.stderr
    hours, minutes, seconds = (float(g) if g else 0.0 for g in wall.groups())
    return (hours * 3600 + minutes * 60 + seconds, float(user.group(1)) + float(system.group(1)),
            int(peak.group(1)) / 1024)  # fmt: skip


def median_of(command: list[str], repeat: int, clean: Path | None = None) -> tuple[float, float, float]:
    runs = []
    for _ in range(repeat):
        if clean is not None and clean.is_dir():
            shutil.rmtree(clean)
        elif clean is not None:
            clean.unlink(missing_ok=True)
        runs.append(measure(command))
    return tuple(statistics.median(r[i] for r in runs) for i in range(3))  # type: ignore[return-value]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1,4", help="millions of messages, comma-separated")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    ftlog, rerun = str(BIN / "ftlog"), str(BIN / "rerun")
    print(f"{'messages':>9} {'input':<10} {'command':<38} {'wall s':>7} {'cpu s':>7} {'peak MB':>8}")
    for size in (float(s) for s in args.sizes.split(",")):
        n = int(size * 1_000_000)
        with tempfile.TemporaryDirectory(prefix="ftlog-bench-") as scratch:
            work = Path(scratch)
            files = write_files(work, n, TRIAL)
            rows: list[tuple[str, str, tuple[float, float, float]]] = []
            for name, path in files.items():
                out = work / "out"
                convert = [ftlog, "convert", str(path), "-o", str(out), "-q"]
                rows.append((name, "ftlog convert -o DIR", median_of(convert, args.repeat, out)))
                split = [*convert, "--split-gap", "1"]
                rows.append((name, "ftlog convert --split-gap 1", median_of(split, args.repeat, out)))
                rows.append(
                    (name, "rosbags loop", median_of([sys.executable, "-c", ROSBAGS_LOOP, str(path)], 1))
                )
            mcap = files["mcap"]
            rrd = work / "x.rrd"
            to_rrd = [ftlog, "convert", str(mcap), "-o", str(rrd), "-q"]
            rows.append(("mcap", "ftlog convert -o x.rrd", median_of(to_rrd, args.repeat, rrd)))
            to_rrds = [*to_rrd, "--split-gap", "1"]
            rows.append(
                ("mcap", "ftlog convert -o x.rrd --split-gap 1", median_of(to_rrds, args.repeat, rrd))
            )
            anchor = [rerun, "mcap", "convert", str(mcap), "-o", str(rrd)]
            rows.append(("mcap", "rerun mcap convert", median_of(anchor, args.repeat, rrd)))
            for name, command, (wall, cpu, peak) in rows:
                print(f"{n:>9,} {name:<10} {command:<38} {wall:>7.2f} {cpu:>7.2f} {peak:>8.0f}", flush=True)


if __name__ == "__main__":
    main()

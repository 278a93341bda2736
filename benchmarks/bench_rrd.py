"""Trial -> .rrd: `ftlog convert X.mcap -o x.rrd` beside Rerun's floor and `rerun mcap convert`, in one run.

Run: python benchmarks/bench_rrd.py [--sizes 1,4] [--repeat 3] [--functions]. For each size
(millions of WrenchStamped messages at 100 Hz, one trial) it writes an MCAP, then runs, each as a
fresh process under /usr/bin/time -v, the median of --repeat runs (wall time, CPU, peak RSS):

  floor, batched       the same content (six F/T channels on three timelines) made in memory
                       and sent with `send_columns` alone, no ftlog, no file read: 25 k rows a call,
                       a wait for the writer every 500 k (what ftlog does; the fastest found)
  floor, one call      the same, each channel in one `send_columns` call (what a script writes)
  ftlog convert        X.mcap -o x.rrd: the file read, decoded, checked, and sent in parts
  rerun mcap convert   the anchor: Rust, an opaque struct per message

The issue's target: ftlog within 1.3x of the batched floor. With --functions it also times
`ftlog.save_rrd` inside a warm process beside a per-row `rr.log` loop (the old figures).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import rerun as rr
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

from ftlog.core.schema import Trial
from ftlog.sim.synthetic import make_trial
from ftlog.view.entities import FORCE, PEG, TORQUE
from ftlog.view.rrdfiles import save_rrd

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_bags import MSGTYPE, cdr_records, stamps_of
from bench_stream import BIN, median_of

FLOOR = """
import sys
import numpy as np
import rerun as rr
n, batch, wait = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
rec = rr.RecordingStream("floor", recording_id="floor")
rec.save(sys.argv[4])
rec.log("/ft/force", rr.SeriesLines(names=["Fx", "Fy", "Fz"]), static=True)
rec.log("/ft/torque", rr.SeriesLines(names=["Mx", "My", "Mz"]), static=True)
stamps = 1_700_000_000_000_000_000 + np.arange(n, dtype=np.int64) * 10_000_000
wrench = np.random.default_rng(0).normal(0, 10, (n, 6))
for start in range(0, n, batch):
    rows = slice(start, start + batch)
    times = [
        rr.TimeColumn("time", duration=(stamps[rows] - stamps[0]).astype("timedelta64[ns]")),
        rr.TimeColumn("sample", sequence=np.arange(start, min(start + batch, n))),
        rr.TimeColumn("stamp", timestamp=stamps[rows].astype("datetime64[ns]")),
    ]
    rec.send_columns("/ft/force", indexes=times, columns=rr.Scalars.columns(scalars=wrench[rows, :3]))
    rec.send_columns("/ft/torque", indexes=times, columns=rr.Scalars.columns(scalars=wrench[rows, 3:]))
    if wait and (start + batch) % wait == 0:
        rec.flush()
rec.disconnect()
"""


def write_mcap(folder: Path, n: int) -> Path:
    """Write n WrenchStamped messages as a ROS 2 bag with MCAP storage; return its .mcap."""
    bag = folder / "push"
    with Writer2(bag, version=8, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection("/ft", MSGTYPE, typestore=get_typestore(Stores.ROS2_HUMBLE))
        for stamp, raw in zip((stamps_of(n) + 500_000).tolist(), cdr_records(n), strict=True):
            writer.write(connection, stamp, raw)
    return next(bag.glob("*.mcap"))


def processes(sizes: list[float], repeat: int) -> None:
    """Print the whole-process figures of the floor, ftlog and rerun's importer, side by side."""
    print(f"{'messages':>9} {'command':<22} {'wall s':>7} {'cpu s':>7} {'peak MB':>8} {'/ floor':>8}")
    for size in sizes:
        n = int(size * 1_000_000)
        with tempfile.TemporaryDirectory(prefix="ftlog-bench-rrd-") as scratch:
            work = Path(scratch)
            mcap = write_mcap(work, n)
            rrd = work / "x.rrd"
            python = sys.executable
            rows = [
                ("floor, batched", [python, "-c", FLOOR, str(n), "25000", "500000", str(rrd)]),
                ("floor, one call", [python, "-c", FLOOR, str(n), str(n), "0", str(rrd)]),
                ("ftlog convert", [str(BIN / "ftlog"), "convert", str(mcap), "-o", str(rrd), "-q"]),
                ("rerun mcap convert", [str(BIN / "rerun"), "mcap", "convert", str(mcap), "-o", str(rrd)]),
            ]
            floor = None
            for name, command in rows:
                wall, cpu, peak = median_of(command, repeat, rrd)
                floor = floor or wall
                print(
                    f"{n:>9,} {name:<22} {wall:>7.2f} {cpu:>7.2f} {peak:>8.0f} {wall / floor:>7.2f}x",
                    flush=True,
                )


def per_row(trial: Trial, path: Path) -> None:
    """The anchor: what a script does without send_columns, one rr.log per sample and entity."""
    rec = rr.RecordingStream("bench", recording_id="loop")
    rec.save(path)
    wrench, t = trial.wrench, np.asarray(trial["t"])
    pose = np.column_stack([trial[c] for c in ("Px", "Py", "Pz", "Az")])
    for i in range(len(trial)):
        rec.set_time("time", duration=float(t[i]))
        rec.set_time("sample", sequence=i)
        rec.log(FORCE, rr.Scalars(wrench[i, :3]))
        rec.log(TORQUE, rr.Scalars(wrench[i, 3:]))
        yaw = pose[i, 3]
        quaternion = (0, 0, np.sin(yaw / 2), np.cos(yaw / 2))
        rec.log(PEG, rr.Transform3D(translation=pose[i, :3], quaternion=quaternion))
    rec.disconnect()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1,4", help="millions of messages, comma-separated")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--functions", action="store_true", help="also time save_rrd in a warm process")
    parser.add_argument("--samples", type=int, default=1_000_000, help="(--functions) samples of save_rrd")
    parser.add_argument("--loop-samples", type=int, default=20_000, help="(--functions) of the rr.log loop")
    args = parser.parse_args()
    processes([float(s) for s in args.sizes.split(",")], args.repeat)
    if args.functions:
        functions(args)


def functions(args: argparse.Namespace) -> None:
    """Print `ftlog.save_rrd` in a warm process beside a per-row `rr.log` loop."""
    big = make_trial(duration=args.samples / 100.0, contact_time=2.0, seed=1)
    phase = np.zeros(len(big), dtype=np.int8)
    phase[200:300], phase[300:] = 1, 2
    big = big.with_columns(phase=phase)
    bare = Trial({k: v for k, v in big.to_dict().items() if k not in ("Px", "Py", "Pz", "Az")}, big.meta)
    small = make_trial(duration=args.loop_samples / 100.0, seed=1)
    with tempfile.TemporaryDirectory() as folder:
        ours, ft_only, loop = [], [], []
        for k in range(args.repeat):
            start = time.perf_counter()
            save_rrd(bare, Path(folder) / f"ft{k}.rrd")
            ft_only.append(time.perf_counter() - start)
            start = time.perf_counter()
            save_rrd(big, Path(folder) / f"ours{k}.rrd")
            ours.append(time.perf_counter() - start)
            start = time.perf_counter()
            per_row(small, Path(folder) / f"loop{k}.rrd")
            loop.append(time.perf_counter() - start)
        size = (Path(folder) / "ours0.rrd").stat().st_size / 1e6
    ours_s, loop_s = statistics.median(ours), statistics.median(loop) * len(big) / len(small)
    ft_s = statistics.median(ft_only)
    runs = [round(x, 3) for x in ft_only]
    print(f"ftlog save_rrd, {len(big):,} samples of F/T alone: median {ft_s:.3f} s, runs {runs}")
    print(f"ftlog save_rrd, {len(big):,} samples, full trial: median {ours_s:.3f} s ({size:.0f} MB), "
          f"runs {[round(x, 3) for x in ours]}")  # fmt: skip
    print(f"per-row rr.log loop, {len(small):,} samples: median {statistics.median(loop):.3f} s, "
          f"scaled to {len(big):,}: {loop_s:.1f} s")  # fmt: skip
    verdict = {True: "met", False: "missed"}
    print(f"speed-up of the full trial over the loop: {loop_s / ours_s:.0f}x")
    print(f"target < 1 s for 1 M samples: F/T alone {verdict[ft_s < 1.0]}, full {verdict[ours_s < 1.0]}")


if __name__ == "__main__":
    main()

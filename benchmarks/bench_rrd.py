"""Trial -> .rrd speed: ftlog's column-wise logging of 1 M samples beside a per-row `rr.log` loop.

Run: python benchmarks/bench_rrd.py [--samples N] [--loop-samples M] [--repeat K]. Prints the
median time of `ftlog.save_rrd` for N samples of F/T alone and of a full trial (F/T, pose,
wrench arrow, phases), and of the anchor: the same F/T and pose logged row by row with `rr.log` for M samples
(a loop over 1 M rows takes minutes), scaled to N. Target: 1 M samples in < 1 s.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import rerun as rr

from ftlog.core.schema import Trial
from ftlog.sim.synthetic import make_trial
from ftlog.view.trial import FORCE, PEG, TORQUE, save_rrd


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
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--samples", type=int, default=1_000_000)
    parser.add_argument("--loop-samples", type=int, default=20_000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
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

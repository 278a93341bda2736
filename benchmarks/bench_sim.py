"""Simulator speed: one 10 s trial per shape (x real time), and a grid run with 1 and 2 processes.

Run: python benchmarks/bench_sim.py [--repeat K] [--grid-trials N]. Prints medians, the speed-up of
two processes over one on the same grid, and the default grid's time extrapolated from them.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from ftlog.sim import SHAPES, Protocol, SceneParams, simulate
from ftlog.sim.grid import grid, run_grid


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--grid-trials", type=int, default=24)
    args = parser.parse_args()
    protocol = Protocol(duration=10.0)
    per_shape = {}
    for shape in SHAPES:
        runs = []
        for _ in range(args.repeat):
            start = time.perf_counter()
            simulate((0.003, -0.0015, 0.0), scene=SceneParams(shape_sides=shape), protocol=protocol)
            runs.append(time.perf_counter() - start)
        per_shape[shape] = statistics.median(runs)
        seconds = per_shape[shape]
        print(f"n = {shape:3d}: 10 s trial in {seconds:.3f} s = {10.0 / seconds:5.1f}x real time")
    points = grid()[:: max(1, len(grid()) // args.grid_trials)][: args.grid_trials]
    work = Path(tempfile.mkdtemp(prefix="ftlog-bench-sim-"))
    try:
        times = {}
        for jobs in (1, 2):
            start = time.perf_counter()
            run_grid(points, work / f"grid-{jobs}", protocol=protocol, jobs=jobs)
            times[jobs] = time.perf_counter() - start
            print(f"grid of {len(points)} trials, {jobs} process(es): {times[jobs]:.1f} s")
        speedup = times[1] / times[2]
        full = len(grid())
        print(f"2 processes: {speedup:.2f}x one; default grid ({full} trials) extrapolated: "
              f"{times[2] / len(points) * full / 60:.1f} min")  # fmt: skip
    finally:
        shutil.rmtree(work)


if __name__ == "__main__":
    main()

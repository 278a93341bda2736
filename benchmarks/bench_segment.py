"""Segmentation accuracy against the simulator's truth, and speed on 1,000 trials, for both methods.

Run: python benchmarks/bench_segment.py [--per-shape N] [--trials M]. Simulates N trials per shape
(offsets on the paper's grid, start heights of 2-8 mm so that contact times vary, the FT-150's
noise and resolution), prints the median and p95 boundary errors in ms for each method, then
times the batch runner (`ftlog segment` without the CLI) over a dataset of M trials of 10 s at
100 Hz with 1 and 2 processes, threshold and ruptures side by side.
Then the same trials from an untared sensor (+10 N) and one that zeroes itself, tare auto beside off.
Targets: onset median <= 10 ms, p95 <= 30 ms; settling median <= 100 ms; 1,000 trials < 5 s.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from ftlog.analysis.segment import segment
from ftlog.batch.segmentation import Settings, run, units_of
from ftlog.sim import SHAPES, Protocol, SceneParams, simulate
from ftlog.sim.synthetic import ft150
from ftlog.store.dataset import Dataset


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--per-shape", type=int, default=20)
    parser.add_argument("--trials", type=int, default=1000)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    grid = np.arange(-7.5, 7.6, 1.5) / 1e3
    trials = []
    for shape in SHAPES:
        for k in range(args.per_shape):
            x, y = rng.choice(grid, 2)
            protocol = Protocol(duration=10.0, seed=k, start_height=float(rng.uniform(0.002, 0.008)))
            trials.append(simulate((x, y, 0.0), scene=SceneParams(shape_sides=shape), protocol=protocol))
    print(f"{len(trials)} simulated trials ({args.per_shape} per shape), FT-150 noise and resolution")
    for method in ("threshold", "ruptures"):
        onset, settle, statuses = [], [], []
        for trial in trials:
            found = segment(trial, method)
            truth = trial.meta.user
            statuses.append(found.status)
            if found.contact is not None and truth["true_contact_time"] is not None:
                onset.append(abs(found.contact - truth["true_contact_time"]) * 1e3)
            if found.settled is not None and truth["true_settling_time"] is not None:
                settle.append(abs(found.settled - truth["true_settling_time"]) * 1e3)
        ok = statuses.count("ok")
        print(f"{method:9s}: {ok}/{len(trials)} ok; onset error median {np.median(onset):5.1f} ms, "
              f"p95 {np.percentile(onset, 95):5.1f} ms; settling error median {np.median(settle):5.1f} ms, "
              f"p95 {np.percentile(settle, 95):5.1f} ms")  # fmt: skip
    _untared(trials)
    work = Path(tempfile.mkdtemp(prefix="ftlog-bench-seg-"))
    try:
        many = []
        names = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
        for i in range(args.trials):  # the simulated trials again, with more sensor noise on top
            base = trials[i % len(trials)]
            noisy = ft150(base.wrench, np.random.default_rng(1000 + i))
            columns = {c: np.ascontiguousarray(noisy[:, j]) for j, c in enumerate(names)}
            many.append(base.with_columns(**columns).with_meta(replace(base.meta, id=f"{base.meta.id}-{i}")))
        dataset = Dataset.create(work / "ds")
        dataset.write(many)
        units, _ = units_of([work / "ds"])
        for method in ("threshold", "ruptures"):
            for jobs in (1, 2):
                if method == "ruptures" and jobs == 1:
                    continue
                runs = []
                for _ in range(3 if method == "threshold" else 1):
                    start = time.perf_counter()
                    rows = [row for r in run(units, Settings(method=method), jobs=jobs) for row in r.rows]
                    runs.append(time.perf_counter() - start)
                assert len(rows) == args.trials
                print(f"{method:9s} {jobs} process(es): {args.trials} trials from a dataset in "
                      f"{statistics.median(runs):.2f} s (median of {len(runs)})")  # fmt: skip
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _untared(trials: list) -> None:
    """The same trials from an untared sensor (+10 N on Fz), and one that zeroes itself after 50 ms.

    The automatic tare (the default) side by side with --tare off, the anchor that reads every
    biased trial as contact-at-start.
    """
    biased = [t.with_columns(Fz=np.asarray(t["Fz"]) + 10.0) for t in trials]
    zeroing = []
    for t in trials:
        fz = np.asarray(t["Fz"]).copy()
        fz[:5] += 10.0
        zeroing.append(t.with_columns(Fz=fz))
    for name, group in (("+10 N bias", biased), ("zeroes at 50 ms", zeroing)):
        for tare in ("auto", "off"):
            errors, statuses = [], []
            for trial in group:
                found = segment(trial, tare=tare)
                statuses.append(found.status)
                truth = trial.meta.user["true_contact_time"]
                if found.status == "ok" and truth is not None and found.contact is not None:
                    errors.append(abs(found.contact - truth) * 1e3)
            median = f"{np.median(errors):5.1f} ms" if errors else "    -"
            pressed = statuses.count("contact-at-start")
            print(f"threshold, {name:15s}, --tare {tare:4s}: {statuses.count('ok')}/{len(group)} ok, "
                  f"{pressed} contact-at-start; onset error median {median}")  # fmt: skip


if __name__ == "__main__":
    main()

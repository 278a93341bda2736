"""CSV -> dataset throughput on a 1 M-row CSV, beside plain pandas.read_csv + DataFrame.to_parquet.

Run: python benchmarks/bench_csv.py [--rows N] [--repeat K]. Prints medians of K runs of each,
side by side in one process, and the ratio ftlog / anchor (target: <= 1.5).
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ftlog.batch.conversion import convert
from ftlog.store.dataset import Dataset

COLUMNS = ["Fx", "Fy", "Fz", "Mx", "My", "Mz", "Px", "Py", "Pz", "Az", "t", "cont"]


def make_csv(path: Path, rows: int) -> None:
    rng = np.random.default_rng(0)
    frame = pd.DataFrame({name: rng.normal(0, 10, rows).round(4) for name in COLUMNS[:10]})
    frame["t"] = (np.arange(rows) / 100.0).round(2)
    frame["cont"] = np.arange(rows)
    frame.to_csv(path, index=False)


def anchor(path: Path, out: Path) -> None:
    pd.read_csv(path).to_parquet(out)


def ftlog_convert(path: Path, out: Path) -> None:
    report = convert([path], out, jobs=1)
    assert report.ok, report.failed[0].error


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rows", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="ftlog-bench-"))
    try:
        csv = work / "trial.csv"
        make_csv(csv, args.rows)
        size = csv.stat().st_size / 1e6
        print(f"input: {args.rows} rows x {len(COLUMNS)} columns, {size:.1f} MB CSV")
        times: dict[str, list[float]] = {"pandas read_csv + to_parquet": [], "ftlog convert": []}
        for i in range(args.repeat):  # interleaved, so that machine noise hits both alike
            for name, run in (("pandas read_csv + to_parquet", anchor), ("ftlog convert", ftlog_convert)):
                out = work / f"out-{i}-{name[:5]}"
                target = out / "t.parquet" if run is anchor else out
                out.mkdir()
                start = time.perf_counter()
                run(csv, target)
                times[name].append(time.perf_counter() - start)
        (trial,) = Dataset(work / "out-0-ftlog")
        assert len(trial) == args.rows
        medians = {name: statistics.median(ts) for name, ts in times.items()}
        for name, median in medians.items():
            rate = args.rows / median
            print(
                f"{name:30s} median {median:6.3f} s  ({rate / 1e6:5.2f} M samples/s)  runs: "
                + " ".join(f"{t:.3f}" for t in times[name])
            )
        ratio = medians["ftlog convert"] / medians["pandas read_csv + to_parquet"]
        print(f"ratio ftlog / anchor: {ratio:.2f} (target <= 1.5)")
    finally:
        shutil.rmtree(work)


if __name__ == "__main__":
    main()

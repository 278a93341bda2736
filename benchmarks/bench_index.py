"""`ftlog info` on a dataset of 10^5 trials, as a whole process, beside reading its index with DuckDB.

The dataset is one real trial file hard-linked under 10^5 names (a fresh copy every 50,000: a
file takes 65,000 links at most) and an index of 10^5 rows, each its own id and file. Prints
the medians of --repeat runs of `ftlog info DS` and of a DuckDB process that sums the index.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
from pathlib import Path

import pyarrow.parquet as pq

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_stream import BIN, median_of

from ftlog.core.arrow import table_from_rows
from ftlog.sim.synthetic import make_trial
from ftlog.store.dataset import INDEX, INDEX_SCHEMA, Dataset

DUCKDB = """
import sys, duckdb
query = "SELECT count(*), sum(samples), min(Fz_min) FROM read_parquet(?)"
print(duckdb.execute(query, [sys.argv[1]]).fetchall())
"""


def build(root: Path, n: int) -> None:
    """Write a dataset of n trials: one trial file linked n times, an index of n rows."""
    dataset = Dataset.create(root)
    row = dataset.write_file(make_trial())
    source = root / str(row["file"])
    rows = []
    for i in range(n):
        if i and i % 50_000 == 0:  # a new inode: one takes 65,000 links at most
            shutil.copy(source, root / "copy.tmp")
            (root / "copy.tmp").replace(source)
        name = f"t{i:06d}.parquet"
        os.link(source, root / name)
        rows.append({**row, "id": f"t{i:06d}", "file": name, "shape_sides": (3, 4, 5, 6, 200)[i % 5]})
    source.unlink()
    pq.write_table(table_from_rows(rows, INDEX_SCHEMA), root / INDEX, compression="zstd")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=100_000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="ftlog-bench-") as scratch:
        root = Path(scratch) / "ds"
        build(root, args.trials)
        info = median_of([str(BIN / "ftlog"), "info", str(root)], args.repeat)
        duck = median_of([sys.executable, "-c", DUCKDB, str(root / INDEX)], args.repeat)
    print(f"{'command':<36} {'wall s':>7} {'cpu s':>7} {'peak MB':>8}")
    print(f"{f'ftlog info ({args.trials} trials)':<36} {info[0]:>7.2f} {info[1]:>7.2f} {info[2]:>8.0f}")
    print(f"{'duckdb: sum the index':<36} {duck[0]:>7.2f} {duck[1]:>7.2f} {duck[2]:>8.0f}")
    print(f"ftlog info / duckdb: {info[0] / duck[0]:.2f}x; target: ftlog info < 1 s")


if __name__ == "__main__":
    main()

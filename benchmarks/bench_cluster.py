"""The local process pool against a Dask LocalCluster, whole processes, on many small inputs.

Runs, in one go and beside each other (medians of --repeat):

  ftlog convert DIR -o OUT -j N -q            (the local pool: the anchor)
  ftlog convert DIR -o OUT --cluster local:N  (a Dask LocalCluster of N worker processes)

on --inputs CSV exports of 400 samples each, then the same on one input (what starting the
engine costs), and prints the overhead per input and per Dask task: (cluster - pool - start-up difference).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_stream import BIN, median_of

from ftlog.batch.cluster import packs

HEADER = "t,Fx,Fy,Fz,Mx,My,Mz\n"


def write_inputs(folder: Path, n: int, rows: int = 400) -> Path:
    """Write n small CSV exports (a 30 N push each, 100 Hz)."""
    folder.mkdir(parents=True)
    for k in range(n):
        lines = (f"{i / 100},{k * 1e-3},0,{-30.0 if i > 150 else -0.1},0,0,0\n" for i in range(rows))
        (folder / f"push-{k:05d}.csv").write_text(HEADER + "".join(lines))
    return folder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--inputs", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    ftlog = str(BIN / "ftlog")
    n, w = args.inputs, args.workers
    with tempfile.TemporaryDirectory(prefix="ftlog-bench-") as scratch:
        work = Path(scratch)
        many = write_inputs(work / "many", n)
        one = write_inputs(work / "one", 1)
        out = work / "out"
        rows = []
        for label, folder in ((f"{n} inputs", many), ("1 input", one)):
            pool = median_of(
                [ftlog, "convert", str(folder), "-o", str(out), "-j", str(w), "-q"], args.repeat, out
            )
            dask = median_of([ftlog, "convert", str(folder), "-o", str(out), "--cluster", f"local:{w}", "-q"],
                             args.repeat, out)  # fmt: skip
            rows.append((label, pool, dask))
    print(f"{'inputs':<12} {'engine':<22} {'wall s':>7} {'cpu s':>7} {'peak MB':>8}")
    for label, pool, dask in rows:
        print(f"{label:<12} {f'pool -j {w}':<22} {pool[0]:>7.2f} {pool[1]:>7.2f} {pool[2]:>8.0f}")
        print(f"{label:<12} {f'--cluster local:{w}':<22} {dask[0]:>7.2f} {dask[1]:>7.2f} {dask[2]:>8.0f}")
    (_, pool_n, dask_n), (_, pool_1, dask_1) = rows
    start = dask_1[0] - pool_1[0]
    per_input = (dask_n[0] - pool_n[0] - start) / n
    tasks = len(packs([0] * n, w))
    print(f"ratio cluster/pool on {n} inputs: {dask_n[0] / pool_n[0]:.2f}x (target <= 1.3x)")
    print(f"cluster start-up over the pool's: {start:.2f} s; overhead per input: {per_input * 1e3:.2f} ms "
          f"({tasks} Dask tasks: {per_input * n / tasks * 1e3:.1f} ms per task)")  # fmt: skip
    print(f"per input on the pool: {pool_n[0] / n * w * 1e3:.1f} ms of a worker")


if __name__ == "__main__":
    main()

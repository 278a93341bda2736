"""Start-up of the command line as a user waits for it: whole processes, median of K, beside the floors.

Run: python benchmarks/bench_startup.py [--repeat K]. Measures `ftlog --version`, `ftlog --help` and
`ftlog info DATASET` on the demo dataset (the bundled samples converted), each as a fresh process
with /usr/bin/time -v (wall time and peak memory), beside the anchors: the bare interpreter and an
interpreter that imports click and rich only (what any click CLI pays). Targets: --version and
--help <= 0.3 s, info <= 0.6 s.
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
TARGETS = {"ftlog --version": 0.3, "ftlog --help": 0.3, "ftlog info DATASET": 0.6}


def timed(command: list[str]) -> tuple[float, float]:
    """Return (wall seconds, peak RSS MB) of one run of `command` under /usr/bin/time -v."""
    done = subprocess.run(["/usr/bin/time", "-v", *command], capture_output=True, text=True, check=True)
    wall = re.search(r"Elapsed \(wall clock\) time.*: (?:(\d+):)?(\d+):([\d.]+)", done.stderr)
    peak = re.search(r"Maximum resident set size \(kbytes\): (\d+)", done.stderr)
    assert wall, done.stderr
    assert peak, done.stderr
    hours, minutes, seconds = (float(g) if g else 0.0 for g in wall.groups())
    return hours * 3600 + minutes * 60 + seconds, int(peak.group(1)) / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    ftlog = str(BIN / "ftlog")
    with tempfile.TemporaryDirectory() as work:
        dataset = Path(work) / "demo-dataset"
        subprocess.run(
            [ftlog, "convert", str(ROOT / "samples"), "-o", str(dataset)], capture_output=True, check=True
        )
        cases = {
            "python -c pass (floor)": [sys.executable, "-c", "pass"],
            "python -c 'import click, rich' (a click CLI's floor)": [
                sys.executable, "-c", "import click, rich.console",
            ],
            "ftlog --version": [ftlog, "--version"],
            "ftlog --help": [ftlog, "--help"],
            "ftlog info DATASET": [ftlog, "info", str(dataset)],
        }  # fmt: skip
        print(f"{'command':<55} {'median s':>9} {'peak MB':>8} {'target s':>9}")
        for name, command in cases.items():
            runs = [timed(command) for _ in range(args.repeat)]
            wall = statistics.median(r[0] for r in runs)
            peak = statistics.median(r[1] for r in runs)
            target = TARGETS.get(name)
            mark = "" if target is None else f"{target:>9.2f} {'met' if wall <= target else 'MISSED'}"
            print(f"{name:<55} {wall:>9.3f} {peak:>8.0f} {mark}")


if __name__ == "__main__":
    main()

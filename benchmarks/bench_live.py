"""Live latency: a sample sent by an F/T box to its arrival in the Rerun stream, ftlog beside the SDK by hand.

Run: python benchmarks/bench_live.py [--seconds S] [--rates 1000,7000] [--memory MINUTES].

An emulated ATI Net F/T box (tests/live/servers.py, a thread of this process) streams RDT records
over UDP on 127.0.0.1 at each rate, a push replayed again and again. Two whole processes read it:
  ftlog record netft://… -o X.mcap --save X.rrd (the MCAP recorded, phases found online, the
    Rerun file sink fed), its --trace saying when each batch was handed to Rerun;
  the anchor: the loop people write with the Rerun SDK (recv, unpack, rr.log of each sample to a
    file sink), timed the same way.
For each sample: latency = when its batch went into the Rerun stream - when the box sent it.
Printed: median and p99 latency, samples the box sent / the reader passed on, CPU per 1,000
samples (user + sys of the whole process, start-up included, from /usr/bin/time -v) and peak RSS.

--memory MINUTES instead follows (`ftlog view --follow X.mcap --save X.rrd`) an MCAP that a writer
process writes at 1 kHz for that long, and prints ftlog's RSS every 30 s.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ftlog.sim.synthetic import make_trial  # noqa: E402
from tests.live.servers import RdtBox  # noqa: E402

ANCHOR = """
import json, socket, struct, sys, time
import rerun as rr
port, seconds, out, trace = int(sys.argv[1]), float(sys.argv[2]), sys.argv[3], open(sys.argv[4], "w")
rec = rr.RecordingStream("anchor")
rec.save(out)
sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
sock.settimeout(2.0)
sock.sendto(struct.pack(">HHI", 0x1234, 2, 0), ("127.0.0.1", port))
record = struct.Struct(">III6i")
began = time.monotonic()
while time.monotonic() - began < seconds:
    packet = sock.recv(65536)
    landed = time.time()
    seq, _, _, *counts = record.unpack_from(packet)
    rec.set_time("time", duration=seq / 1000.0)
    rec.log("ft/force", rr.Scalars([c / 1e6 for c in counts[:3]]))
    rec.log("ft/torque", rr.Scalars([c / 1e6 for c in counts[3:]]))
    line = {"landed": landed, "sent": time.time(), "n": 1, "first": seq, "last": seq}
    trace.write(json.dumps(line) + "\\n")
sock.sendto(struct.pack(">HHI", 0x1234, 0, 0), ("127.0.0.1", port))
rec.flush()
"""


def timed(command: list[str]) -> tuple[float, float, float]:
    """Run a command under /usr/bin/time -v; return (wall s, user + sys s, peak RSS MB)."""
    began = time.monotonic()
    done = subprocess.run(["/usr/bin/time", "-v", *command], capture_output=True, text=True, check=False)
    wall = time.monotonic() - began
    if done.returncode != 0:
        raise SystemExit(f"{command[:3]} failed: {done.stderr[-600:]}")
    user = float(re.search(r"User time \(seconds\): ([\d.]+)", done.stderr).group(1))
    system = float(re.search(r"System time \(seconds\): ([\d.]+)", done.stderr).group(1))
    peak = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", done.stderr).group(1)) / 1024
    return wall, user + system, peak


def latencies(trace: Path, sent: dict[int, float]) -> tuple[np.ndarray, int]:
    """Return each passed-on sample's latency (s) and how many were passed on."""
    out = []
    for line in trace.read_text().splitlines():
        batch = json.loads(line)
        span = range(batch["first"], batch["last"] + 1)
        out.extend(batch["sent"] - sent[seq] for seq in span if seq in sent)
    return np.array(out), len(out)


def one(rate: int, seconds: float, scratch: Path, anchor: bool) -> dict[str, float]:
    """Stream `seconds` at `rate` Hz to ftlog record (or the anchor); return its figures."""
    trial = make_trial(seed=1, duration=6.0, contact_time=1.0, rate=rate)  # a push at the box's own rate
    box = RdtBox(trial.wrench, rate=rate, endless=True, first=1)
    trace = scratch / f"trace-{rate}-{anchor}.jsonl"
    if anchor:
        script = scratch / "anchor.py"
        script.write_text(ANCHOR)
        command = [
            sys.executable,
            str(script),
            str(box.port),
            str(seconds),
            str(scratch / "anchor.rrd"),
            str(trace),
        ]
    else:
        out = scratch / f"rec-{rate}.mcap"
        out.unlink(missing_ok=True)
        command = [sys.executable, "-m", "ftlog", "record", f"netft://127.0.0.1:{box.port}", "-o", str(out),
                   "--rate", str(rate), "--seconds", str(seconds), "--save", str(scratch / f"rec-{rate}.rrd"),
                   "--trace", str(trace), "--report", str(scratch / "report.json")]  # fmt: skip
    try:
        wall, cpu, peak = timed(command)
    finally:
        box.close()
    lat, passed = latencies(trace, dict(box.sent))
    last = max(json.loads(line)["last"] for line in trace.read_text().splitlines())
    sent_during = sum(1 for seq in box.sent if seq <= last)  # sent before the reader stopped
    return {
        "median_ms": float(np.median(lat) * 1000),
        "p99_ms": float(np.percentile(lat, 99) * 1000),
        "sent": sent_during,
        "passed": passed,
        "cpu_per_1000": cpu / max(passed, 1) * 1000,
        "peak_mb": peak,
        "wall": wall,
    }


def memory(minutes: float, scratch: Path) -> None:
    """Follow an MCAP written at 1 kHz for `minutes`; print ftlog's RSS as it goes."""
    path = scratch / "long.mcap"
    seconds = minutes * 60
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    write = [sys.executable, "-m", "tests.live.writer", "mcap", str(path), "--speed", "1000",
             "--seconds", str(seconds * 10)]  # fmt: skip
    writer = subprocess.Popen(write, cwd=ROOT, env=env)
    while not path.exists():
        time.sleep(0.05)
    follow = subprocess.Popen([sys.executable, "-m", "ftlog", "view", "--follow", str(path), "--save",
                               str(scratch / "long.rrd")], env=env, stdout=subprocess.DEVNULL)  # fmt: skip
    began = time.monotonic()
    rows = []
    while follow.poll() is None:
        status = Path(f"/proc/{follow.pid}/status").read_text()
        rss = int(re.search(r"VmRSS:\s+(\d+)", status).group(1)) / 1024
        rows.append((time.monotonic() - began, rss))
        print(f"{rows[-1][0]:7.0f} s  RSS {rss:6.0f} MB", flush=True)
        for _ in range(300):
            if follow.poll() is not None:
                break
            time.sleep(0.1)
    writer.wait()
    later = [r for t, r in rows if t > 60]
    if later:
        print(
            f"after the first minute: RSS {min(later):.0f}-{max(later):.0f} MB "
            f"over {rows[-1][0] / 60:.1f} min"
        )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--rates", default="1000,7000")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--memory", type=float, default=None, metavar="MINUTES")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="ftlog-bench-live-") as folder:
        scratch = Path(folder)
        if args.memory:
            memory(args.memory, scratch)
            return
        print(f"{'rate':>6} {'reader':<22} {'median ms':>10} {'p99 ms':>8} {'sent':>7} {'passed':>7} "
              f"{'CPU s/1k':>9} {'peak MB':>8}")  # fmt: skip
        for rate in (int(r) for r in args.rates.split(",")):
            for anchor in (False, True):
                runs = [one(rate, args.seconds, scratch, anchor) for _ in range(args.repeat)]
                pick = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
                name = "rerun SDK loop (anchor)" if anchor else "ftlog record"
                print(f"{rate:>6} {name:<22} {pick['median_ms']:>10.1f} {pick['p99_ms']:>8.1f} "
                      f"{pick['sent']:>7.0f} {pick['passed']:>7.0f} {pick['cpu_per_1000']:>9.3f} "
                      f"{pick['peak_mb']:>8.0f}", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()

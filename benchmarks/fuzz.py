"""Seeded mutations of every reader's files: each case a clean error or balanced counts, never a silent loss.

Run: python benchmarks/fuzz.py [--cases 1000] [--seed 0] [--readers ros1,mcap,…]. For each reader it
writes one small recording with the real writers (rosbags, mcap, pandas), then mutates it N times
(truncations, byte flips, zeroed and repeated ranges, seeded) and reads each mutant in a forked
child under a time limit (20 s) and an address-space limit (2 GiB). Each case is counted as:

- clean error: an FtlogError that is no BugError (a one-line message);
- balanced: trials came out, every item read is written, merged or counted as dropped, and the
  samples are the original's;
- recovered: a file cut off (or its index lost) gave the first samples of the original, with a
  WARNING that says how much was read (a truncated MCAP scanned, a bag without its index walked);
- changed values: balanced, but some values differ from the original's: the format has no
  checksum over those bytes (ROS 1 bags, sqlite3 blobs, CSV text), so no reader can tell;
- silent loss: fewer samples than the original with nothing counted as dropped and no WARNING;
- other exception: anything else (an ftlog bug), and hang / out of memory.

A seeded slice runs in the test suite (tests/hostile/test_fuzz.py); the full run is this script.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import resource
import shutil
import signal
import sys
import tempfile
import time
import warnings
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import ftlog  # noqa: E402
from ftlog.errors import BugError, FtlogError  # noqa: E402
from tests.bags import (  # noqa: E402
    push,
    ros2_schema,
    typestore,
    wrench,
    write_ros1,
    write_ros2,
)
from tests.bags import signal as ft_signal  # noqa: E402

TIME_LIMIT = 20  # s per case
MEMORY_LIMIT = 2 << 30  # bytes of address space a case may map beyond what the harness had
OUTCOMES = (
    "clean error",
    "balanced",
    "recovered",
    "changed values",
    "silent loss",
    "other exception",
    "hang or out of memory",
)
FRAMED = {"ros1", "ros1-bz2", "ros1-lz4", "ros2-mcap", "mcap", "mcap-zstd"}  # formats with record framing


def _mcap(path: Path, *, compression: str) -> Path:
    from mcap.writer import CompressionType, Writer

    store = typestore(ros1=False)
    stamps, values = ft_signal(300)
    kind = "geometry_msgs/msg/WrenchStamped"
    with path.open("wb") as stream:
        packing = CompressionType.ZSTD if compression == "zstd" else CompressionType.NONE
        writer = Writer(stream, compression=packing, chunk_size=4096)
        writer.start()
        schema = writer.register_schema(name=kind, encoding="ros2msg", data=ros2_schema(kind))
        channel = writer.register_channel(topic="/ft", message_encoding="cdr", schema_id=schema)
        for k, (s, v) in enumerate(zip(stamps, values, strict=True)):
            data = bytes(store.serialize_cdr(wrench(store, int(s), v, ros1=False), kind))
            writer.add_message(
                channel_id=channel, log_time=int(s), data=data, publish_time=int(s), sequence=k
            )
        writer.finish()
    return path


def seed_file(reader: str, folder: Path) -> tuple[Path, Path]:
    """Write the recording a reader is fuzzed on; return (what to read, the file to mutate)."""
    folder.mkdir(parents=True, exist_ok=True)
    if reader.startswith("ros1"):
        messages, _, _ = push(300, ros1=True)
        compression = reader.split("-")[1] if "-" in reader else None
        path = write_ros1(folder / "seed.bag", messages, compression=compression)
        return path, path
    if reader.startswith("ros2"):
        messages, _, _ = push(300, ros1=False)
        bag = write_ros2(folder / "seed", messages, storage=reader.split("-")[1])
        return bag, next(p for p in bag.iterdir() if p.suffix in (".db3", ".mcap"))
    if reader.startswith("mcap"):
        path = _mcap(folder / "seed.mcap", compression="zstd" if reader == "mcap-zstd" else "none")
        return path, path
    if reader == "csv":
        path = folder / "seed.csv"
        rows = [
            f"{k / 100:.2f},{k % 7},{k % 5},-30.{k % 10},0.1,0.2,0.3,{k / 1000:.4f},0,0.01,0"
            for k in range(300)
        ]
        path.write_text("t,Fx,Fy,Fz,Mx,My,Mz,Px,Py,Pz,Az\n" + "\n".join(rows) + "\n")
        return path, path
    if reader == "dataset":
        messages, _, _ = push(300, ros1=True)
        bag = write_ros1(folder / "src.bag", messages)
        ftlog.convert([bag], folder / "ds")
        return folder / "ds", folder / "ds" / "index.parquet"
    msg = f"unknown reader {reader!r}"
    raise ValueError(msg)


def mutate(data: bytes, rng: random.Random) -> bytes:
    """Return one seeded mutation: a truncation, byte flips, a zeroed range or a repeated range."""
    raw = bytearray(data)
    kind = rng.randrange(4)
    if kind == 0:
        return bytes(raw[: rng.randrange(len(raw))])
    if kind == 1:
        for _ in range(rng.randint(1, 8)):
            raw[rng.randrange(len(raw))] ^= 1 << rng.randrange(8)
        return bytes(raw)
    start = rng.randrange(len(raw))
    stop = min(len(raw), start + rng.randint(1, 256))
    if kind == 2:
        raw[start:stop] = bytes(stop - start)
        return bytes(raw)
    return bytes(raw[:stop] + raw[start:stop] + raw[stop:])


def _summary(trials: list[Any]) -> dict[str, Any]:
    return {
        "samples": sum(len(t) for t in trials),
        "wrench": [t.wrench for t in trials],
        "balanced": all(t.meta.counts.balanced() for t in trials),
        "dropped": sum(sum(t.meta.counts.dropped.values()) for t in trials),
        "warned": any(n.startswith("WARNING") for t in trials for n in t.meta.source.notes),
    }


def classify(path: Path, original: dict[str, Any]) -> tuple[str, str]:
    """Read one mutant in this process; return (outcome, detail); its WARNINGs are in the notes."""
    warnings.simplefilter("ignore", ftlog.FtlogWarning)
    try:
        trials = ftlog.load(path)
    except BugError as exc:
        return "other exception", str(exc)[:200]
    except FtlogError as exc:
        return "clean error", type(exc).__name__
    except Exception as exc:  # noqa: BLE001 - what the harness is looking for
        return "other exception", f"{type(exc).__name__}: {exc}"[:200]
    got = _summary(trials)
    if not got["balanced"]:
        return "silent loss", "unbalanced counts"
    if got["samples"] < original["samples"] and not got["dropped"] and not got["warned"]:
        return "silent loss", f"{got['samples']} of {original['samples']} samples, nothing said"
    same = len(got["wrench"]) == len(original["wrench"]) and all(
        a.shape == b.shape and np.array_equal(a, b, equal_nan=True)
        for a, b in zip(got["wrench"], original["wrench"], strict=True)
    )
    if not same and got["warned"] and 0 < got["samples"] < original["samples"]:
        read, whole = np.concatenate(got["wrench"]), np.concatenate(original["wrench"])
        if np.array_equal(read, whole[: len(read)], equal_nan=True):
            return "recovered", f"{got['samples']} of {original['samples']} samples, said"
    return ("balanced", "") if same else ("changed values", "")


def _address_space() -> int:
    """Return the bytes of address space this process has mapped now (Linux /proc)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmSize:"):
            return int(line.split()[1]) * 1024
    return 0


def run_case(path: Path, original: dict[str, Any]) -> tuple[str, str]:
    """Read one mutant in a forked child under the time and memory limits."""
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: limits, read, report, exit
        os.close(read)
        try:
            limit = _address_space() + MEMORY_LIMIT  # on top of what the parent had mapped
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
            signal.alarm(TIME_LIMIT)
            outcome = classify(path, original)
        except MemoryError:
            outcome = ("hang or out of memory", "MemoryError")
        except BaseException as exc:  # noqa: BLE001 - nothing may escape the child
            outcome = ("other exception", f"{type(exc).__name__}: {exc}"[:200])
        os.write(write, json.dumps(outcome).encode())
        os._exit(0)
    os.close(write)
    deadline = time.monotonic() + TIME_LIMIT + 10
    chunks = []
    while time.monotonic() < deadline:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        time.sleep(0.005)
    else:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        os.close(read)
        return "hang or out of memory", "killed after the time limit"
    while part := os.read(read, 65536):
        chunks.append(part)
    os.close(read)
    if not chunks:
        return "hang or out of memory", f"child ended with status {status}"
    outcome, detail = json.loads(b"".join(chunks))
    return str(outcome), str(detail)


def fuzz(reader: str, cases: int, seed: int, log: Callable[[str], None] | None = None) -> Counter[str]:
    """Run `cases` seeded mutations of one reader's file; return how many came out how."""
    rng = random.Random(f"{reader}-{seed}")  # noqa: S311 - seeded mutations, not secrets
    counts: Counter[str] = Counter()
    # One path for every run: the seed files hold their own path (a dataset's index names its
    # source), so a random folder name changed their bytes, and so the figures, from run to run.
    work = Path(tempfile.gettempdir()) / f"ftlog-fuzz-{reader}-{seed}"
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir()
    try:
        target, victim = seed_file(reader, work / "seed")
        original = _summary(ftlog.load(target))
        pristine = victim.read_bytes()
        for k in range(cases):
            case = work / f"case{k}"
            shutil.copytree(work / "seed", case)
            mutant = case / victim.relative_to(work / "seed")
            mutant.write_bytes(mutate(pristine, rng))
            outcome, detail = run_case(case / target.relative_to(work / "seed"), original)
            counts[outcome] += 1
            if log is not None and outcome in ("silent loss", "other exception", "hang or out of memory"):
                log(f"{reader} case {k}: {outcome}: {detail}")
            shutil.rmtree(case)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return counts


READERS = ("ros1", "ros1-bz2", "ros1-lz4", "ros2-sqlite3", "ros2-mcap", "mcap", "mcap-zstd", "csv", "dataset")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--readers", default=",".join(READERS))
    args = parser.parse_args()
    print(f"{'reader':<14}" + "".join(f"{o:>22}" for o in OUTCOMES) + f"{'seconds':>10}")
    for reader in args.readers.split(","):
        began = time.perf_counter()
        counts = fuzz(reader, args.cases, args.seed, log=lambda line: print(f"  {line}", file=sys.stderr))
        print(
            f"{reader:<14}"
            + "".join(f"{counts[o]:>22}" for o in OUTCOMES)
            + f"{time.perf_counter() - began:>10.1f}"
        )


if __name__ == "__main__":
    main()

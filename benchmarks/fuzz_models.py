"""Fuzz model files: seeded mutations of their arrays and numbers, each loaded and used in a child process.

`python benchmarks/fuzz_models.py --cases 200 --seed 1` makes one small model of each of the eight
kinds ftlog trains, mutates them (one array value, a shape, a dtype, a truncation, one number of
the schema) and prints how each mutation ended. A child may crash (a segfault in compiled code)
or hang: the parent reads what it says case by case, restarts it after a crash, and kills it
past a case's time limit. Every outcome is one of refused (a one-line FtlogError), ok
(predicted), crash, hang or traceback (any other exception).
"""

from __future__ import annotations

import io
import json
import os
import random
import select
import subprocess
import sys
import time
import zipfile
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

INTS = (-1, -2, -(10**6), 10**6, 2**31 - 1, 0, 1, 3)
FLOATS = (float("nan"), float("inf"), -float("inf"), 1e308, -1e308, 0.0)

WORKER = r"""
import sys, warnings
warnings.simplefilter("ignore")
from ftlog.analysis.classify import load_model
from ftlog.errors import FtlogError
from ftlog.sim.synthetic import make_trial
trials = [make_trial(seed=s, duration=2.0) for s in range(3)]
for line in sys.stdin:
    path = line.strip()
    print("START", path, flush=True)
    try:
        model = load_model(path)
        model.predict(trials)
        outcome = "ok"
    except FtlogError as exc:
        outcome = "refused " + str(exc).replace("\n", "\\n")[:300]
    except BaseException as exc:
        outcome = "traceback " + (type(exc).__name__ + ": " + str(exc)).replace("\n", "\\n")[:300]
    print("DONE", outcome, flush=True)
"""


def _npy(data: bytes, rng: random.Random) -> bytes:
    array = np.load(io.BytesIO(data), allow_pickle=False)
    op = rng.choice(("value", "value", "value", "truncate", "reshape", "dtype", "empty"))
    if op == "value" and array.size:
        flat = array.reshape(-1).copy()
        i = rng.randrange(flat.size)
        if flat.dtype.names:
            field = rng.choice(flat.dtype.names)
            kind = flat.dtype[field].kind
            value = rng.choice(FLOATS if kind == "f" else INTS if kind in "iu" else (0,))
            flat[field][i] = np.array(value).astype(flat.dtype[field])  # wrapped into the field's type
        elif flat.dtype.kind == "f":
            flat[i] = rng.choice(FLOATS)
        elif flat.dtype.kind in "iu":
            flat[i] = np.array(rng.choice(INTS)).astype(flat.dtype)
        array = flat.reshape(array.shape)
    elif op == "truncate" and array.ndim:
        array = array[: max(0, len(array) - rng.choice((1, 2)))]
    elif op == "reshape" and array.size:
        array = rng.choice((array.reshape(-1), array[..., None], array.T))
    elif op == "dtype" and array.dtype.kind in "biuf":
        array = array.astype(rng.choice((np.float32, np.int32, np.int64, np.uint8, np.bool_)))
    elif op == "empty" and array.ndim:
        array = array[:0]
    out = io.BytesIO()
    np.save(out, array, allow_pickle=False)
    return out.getvalue()


def _numbers(node: Any, found: list[dict[str, Any]]) -> None:
    if isinstance(node, dict):
        if node.get("__loader__") == "JsonNode" and node.get("__class__") in ("int", "float"):
            found.append(node)
        for value in node.values():
            _numbers(value, found)
    elif isinstance(node, list):
        for value in node:
            _numbers(value, found)


def _schema(data: bytes, rng: random.Random) -> bytes:
    schema = json.loads(data)
    found: list[dict[str, Any]] = []
    _numbers(schema, found)
    if found:
        node = rng.choice(found)
        node["content"] = json.dumps(rng.choice((*INTS, 10**9, 2**40)))
    return json.dumps(schema).encode()


def mutate(data: bytes, rng: random.Random) -> bytes:
    """Return a model file with one array or one number of its schema changed."""
    with zipfile.ZipFile(io.BytesIO(data)) as archive:
        members = {info.filename: archive.read(info) for info in archive.infolist()}
    name = rng.choice(sorted(members))
    members[name] = _schema(members[name], rng) if name == "schema.json" else _npy(members[name], rng)
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as archive:
        for member, content in members.items():
            archive.writestr(member, content)
    return out.getvalue()


def make_cases(genuine: dict[str, Path], folder: Path, count: int, seed: int) -> list[Path]:
    """Write `count` mutated model files, spread over the genuine ones, the same for the same seed."""
    folder.mkdir(parents=True, exist_ok=True)
    names = sorted(genuine)
    cases = []
    for k in range(count):
        rng = random.Random(seed * 1_000_003 + k)  # noqa: S311 - seeded on purpose
        name = names[k % len(names)]
        path = folder / f"{k:04d}-{name}.skops"
        path.write_bytes(mutate(genuine[name].read_bytes(), rng))
        cases.append(path)
    return cases


def run_cases(cases: list[Path], *, timeout: float = 20.0) -> tuple[Counter[str], dict[str, str]]:
    """Load and predict every case in a child process; return the outcome counts and each case's."""
    outcomes: dict[str, str] = {}
    todo = [str(c) for c in cases]
    while todo:
        left = len(todo)
        child = subprocess.Popen(
            [sys.executable, "-c", WORKER], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL, env={**os.environ, "PYTHONFAULTHANDLER": ""},
        )  # fmt: skip
        assert child.stdin is not None
        assert child.stdout is not None
        child.stdin.write("".join(f"{c}\n" for c in todo).encode())
        child.stdin.close()
        current = None
        fd = child.stdout.fileno()
        buffer = ""
        started = time.monotonic()
        while True:
            ready, _, _ = select.select([fd], [], [], 0.05)
            chunk = os.read(fd, 1 << 16).decode() if ready else ""
            if chunk:
                buffer += chunk
                *lines, buffer = buffer.split("\n")
                for line in lines:
                    if line.startswith("START "):
                        current, started = line[6:], time.monotonic()
                    elif line.startswith("DONE ") and current is not None:
                        outcomes[current] = line[5:]
                        todo.remove(current)
                        current = None
            if child.poll() is not None and not chunk:
                if current is not None:  # it died inside a case
                    outcomes[current] = f"crash (exit {child.returncode})"
                    todo.remove(current)
                break
            if current is not None and time.monotonic() - started > timeout:
                child.kill()
                child.wait()
                outcomes[current] = "hang"
                todo.remove(current)
                break
        child.stdout.close()
        if len(todo) == left:  # the child died before its first case: nothing would ever run
            outcomes.update(dict.fromkeys(todo, "traceback (the worker did not start)"))
            todo.clear()
    counts = Counter(o.split(" ", 1)[0] for o in outcomes.values())
    return counts, outcomes


def genuine_models(folder: Path) -> dict[str, Path]:
    """Train and save one small model of every kind ftlog trains (10-sample frames, four labels)."""
    from ftlog.analysis.classify import MODELS, Model, pipeline, save_model
    from ftlog.analysis.features import FeatureParams

    params = FeatureParams(d=10, l=20, u=119)
    labels = ("move down", "move left", "move right", "move up")
    rng = np.random.default_rng(0)
    x = rng.normal(size=(8 * len(labels), 4 * params.frames))
    y = np.array(list(labels) * 8)
    folder.mkdir(parents=True, exist_ok=True)
    made = {}
    for name in MODELS:
        fitted = pipeline(name, params).fit(x, y)
        model = Model(task="t1", model=name, params=params, pipeline=fitted, classes=sorted(labels),
                      trained_on=len(y), rate=100.0, ftlog_version="fuzz")  # fmt: skip
        made[name] = save_model(model, folder / f"{name}.skops")
    return made


def fuzz_models(cases: int, seed: int, folder: Path) -> tuple[Counter[str], dict[str, str]]:
    """Make the genuine models, `cases` mutations of them, and run every one; return the outcomes."""
    genuine = genuine_models(folder / "genuine")
    return run_cases(make_cases(genuine, folder / "cases", cases, seed))


def main() -> None:
    import argparse
    import tempfile

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=200)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("-v", "--verbose", action="store_true", help="print every case that did not end well")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="ftlog-fuzz-models-") as scratch:
        started = time.monotonic()
        counts, outcomes = fuzz_models(args.cases, args.seed, Path(scratch))
        took = time.monotonic() - started
        print(f"model files, {args.cases} mutations, seed {args.seed}, {took:.0f} s")
        for kind in ("refused", "ok", "crash", "hang", "traceback"):
            print(f"  {kind:10s} {counts.get(kind, 0)}")
        if args.verbose:
            for path, outcome in sorted(outcomes.items()):
                if not outcome.startswith(("ok", "refused")):
                    print(f"  {Path(path).name}: {outcome}")


if __name__ == "__main__":
    main()

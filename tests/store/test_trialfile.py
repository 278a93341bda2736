"""A flipped byte in a trial file or an index is an error that names the file, never a changed value."""

from __future__ import annotations

import random
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest

import ftlog
from ftlog.errors import DatasetError
from ftlog.sim.synthetic import make_trial
from ftlog.store.dataset import INDEX, Dataset
from ftlog.store.trialfile import CHECK_KEY, read_trial


def _same(a: ftlog.Trial, b: ftlog.Trial) -> bool:
    left, right = a.to_dict(), b.to_dict()
    return (
        a.meta.to_dict() == b.meta.to_dict()
        and left.keys() == right.keys()
        and all(np.array_equal(left[k], right[k], equal_nan=True) for k in left)
    )


def _attempt(read: Callable[[], Any]) -> tuple[Any, str | None]:
    """Return (what `read` gave, None), or (None, the DatasetError's message)."""
    try:
        return read(), None
    except DatasetError as exc:
        return None, str(exc)


def _flipped(data: bytes, at: int) -> bytes:
    damaged = bytearray(data)
    damaged[at] ^= 1 << (at % 8)
    return bytes(damaged)


def test_every_flipped_byte_of_a_trial_file_is_an_error_or_changes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "ds"
    ftlog.save(make_trial(seed=1, duration=2.0, trial_id="a"), out)
    path = out / "a.parquet"
    data = path.read_bytes()
    reference = read_trial(path)
    assert CHECK_KEY in (pq.ParquetFile(path).metadata.metadata or {})
    outcomes = {"error": 0, "same": 0}
    for at in sorted(random.Random(1).sample(range(len(data)), 600)):  # noqa: S311 - seeded: the same bytes
        path.write_bytes(_flipped(data, at))
        trial, error = _attempt(lambda: read_trial(path))
        if error is not None:
            assert str(path) in error
            assert "\n" not in error
            outcomes["error"] += 1
            continue
        assert _same(trial, reference), f"byte {at} changed a value with no error"
        outcomes["same"] += 1  # a statistic or padding the reader does not use
    assert outcomes["error"] > 0.7 * sum(outcomes.values())


def test_a_flipped_byte_in_the_index_is_an_error_naming_it(tmp_path: Path) -> None:
    out = tmp_path / "ds"
    ftlog.save([make_trial(seed=s, duration=0.5, trial_id=f"t{s}") for s in range(3)], out)
    path = out / INDEX
    data = path.read_bytes()
    reference = Dataset(out).index().to_pylist()
    changed = 0
    for at in sorted(random.Random(2).sample(range(len(data)), 200)):  # noqa: S311
        path.write_bytes(_flipped(data, at))
        rows, error = _attempt(lambda: Dataset(out).index().to_pylist())
        if error is not None:
            assert str(path) in error
            continue
        changed += rows != reference
    assert changed == 0


def test_a_page_checksum_error_says_what_to_do(tmp_path: Path) -> None:
    out = tmp_path / "ds"
    ftlog.save(make_trial(seed=1, duration=2.0, trial_id="a"), out)
    path = out / "a.parquet"
    data = path.read_bytes()
    path.write_bytes(_flipped(data, 200))  # inside the first data page
    with pytest.raises(
        DatasetError, match=r"a\.parquet: damaged: a page does not match its checksum; restore"
    ):
        read_trial(path)

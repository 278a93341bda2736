"""The index sums up many trials: `info` from the index alone, and queries in DuckDB and polars."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from ftlog.inputs.describe import describe
from ftlog.sim.synthetic import make_trial
from ftlog.store.dataset import INDEX, Dataset

SHAPES = (3, 4, 5, 6, 200)


def _dataset(root: Path, n: int) -> Dataset:
    ds = Dataset.create(root)
    trials = []
    for i in range(n):
        trial = make_trial(shape_sides=SHAPES[i % len(SHAPES)], seed=i)
        trial = trial.with_meta(trial.meta.replaced(id=f"trial-{i:03d}"))
        if i == n - 1:  # the last one, beyond the 40 listed, carries a warning
            source = trial.meta.source
            source.notes.append("WARNING: force past 5 kN: check --units")
        trials.append(trial)
    ds.write(trials)
    return ds


def test_info_sums_every_trial_from_the_index_and_lists_forty(tmp_path: Path) -> None:
    ds = _dataset(tmp_path / "ds", 45)
    trials = list(ds)
    info = describe(ds.root, listed=40)
    assert info["trials"] == 45
    assert len(info["list"]) == 40
    assert info["samples"] == sum(len(t) for t in trials)
    assert info["shapes"] == {"3": 9, "4": 9, "5": 9, "6": 9, "200": 9}
    assert info["warned"] == 1
    for name in ("Fx", "Fz", "Pz"):  # the index's ranges are the samples' ranges
        values = np.concatenate([t[name] for t in trials])
        assert info["ranges"][name] == [float(np.nanmin(values)), float(np.nanmax(values))]
    command = [sys.executable, "-m", "ftlog", "info", str(ds.root)]
    shown = subprocess.run(command, capture_output=True, text=True, check=True)
    assert "... and 5 more trials (-v lists every one)" in shown.stdout
    assert "1 trials not listed carry a WARNING" in shown.stderr


def test_an_index_written_before_it_held_ranges_reads_them_from_the_footers(tmp_path: Path) -> None:
    ds = _dataset(tmp_path / "ds", 6)
    new = describe(ds.root)
    index = pq.read_table(ds.root / INDEX)
    old = index.drop_columns(
        [c for c in index.column_names if c.endswith(("_min", "_max")) or c == "warnings"]
    )
    pq.write_table(old.replace_schema_metadata(None), ds.root / INDEX)  # as an older ftlog wrote it
    before = describe(ds.root)
    assert before["ranges"] == new["ranges"]
    assert before["warned"] == new["warned"] == 1


def test_the_readmes_duckdb_and_polars_queries(tmp_path: Path) -> None:
    duckdb = pytest.importorskip("duckdb")
    pl = pytest.importorskip("polars")
    ds = _dataset(tmp_path / "ds", 20)
    index = str(ds.root / INDEX)
    query = (
        "SELECT shape_sides, count(*) AS trials, max(Fz_max) - min(Fz_min) AS fz_span FROM read_parquet(?) "
    )
    rows = duckdb.execute(query + "GROUP BY shape_sides ORDER BY shape_sides", [index]).fetchall()
    assert [(r[0], r[1]) for r in rows] == [(3, 4), (4, 4), (5, 4), (6, 4), (200, 4)]
    squares = (
        pl.scan_parquet(index)
        .filter(pl.col("shape_sides") == 4)
        .select("id", "file", "duration", "labels")
        .collect()
    )
    assert squares.height == 4
    for name in squares["file"]:  # each row names its trial file, which reads on its own
        assert pq.read_table(ds.root / name).num_rows > 0
    assert all(json.loads(labels) == {} for labels in squares["labels"])


def test_trial_files_read_alike_in_pyarrow_duckdb_and_polars(tmp_path: Path) -> None:
    """Trial files are LZ4 with byte-split doubles and delta-coded integers: other readers get every value."""
    duckdb = pytest.importorskip("duckdb")
    pl = pytest.importorskip("polars")
    ds = _dataset(tmp_path / "ds", 5)
    path = ds.root / pq.read_table(ds.root / INDEX)["file"][0].as_py()
    chunk = pq.ParquetFile(path).metadata.row_group(0)
    columns = {chunk.column(i).path_in_schema: chunk.column(i) for i in range(chunk.num_columns)}
    assert "BYTE_STREAM_SPLIT" in columns["Fx"].encodings
    assert "DELTA_BINARY_PACKED" in columns["stamp_ns"].encodings
    assert columns["Fx"].compression == "LZ4"
    reference = pq.read_table(path)
    by_duckdb = duckdb.execute("SELECT * FROM read_parquet(?)", [str(path)]).fetchnumpy()
    by_polars = pl.read_parquet(path)
    for name in ("t", "cont", "stamp_ns", "Fx", "Mz", "Px", "Az"):
        expected = reference[name].to_numpy()
        np.testing.assert_array_equal(np.asarray(by_duckdb[name]), expected, err_msg=name)
        np.testing.assert_array_equal(by_polars[name].to_numpy(), expected, err_msg=name)

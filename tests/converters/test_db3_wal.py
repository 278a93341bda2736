"""A rosbag2 sqlite3 bag whose rows are still in its write-ahead log (a recorder killed, a reader open)."""

from __future__ import annotations

import shutil
import sqlite3
from pathlib import Path

import numpy as np

import ftlog

from ..live.writer import START_NS, _reference_bag, samples


def test_rows_in_the_write_ahead_log_are_read(tmp_path: Path) -> None:
    stamps, wrench = samples(3, 2.0)
    reference = _reference_bag("sqlite3", stamps, wrench)  # rosbags' own bag: the rows to expect
    bag = tmp_path / "killed"
    bag.mkdir()
    source = next(reference.glob("*.db3"))
    live = bag / source.name
    db = sqlite3.connect(tmp_path / "scratch.db3", isolation_level=None)
    db.execute("PRAGMA journal_mode=WAL")
    db.execute("PRAGMA wal_autocheckpoint=0")  # as a recorder killed before its checkpoint leaves it
    old = sqlite3.connect(source)
    for (sql,) in old.execute("SELECT sql FROM sqlite_master WHERE sql IS NOT NULL"):
        db.execute(sql)
    for table in ("schema", "metadata", "topics", "message_definitions", "messages"):
        rows = old.execute(f"SELECT * FROM {table}").fetchall()  # noqa: S608 - the tables named above
        if rows:
            db.executemany(f"INSERT INTO {table} VALUES ({', '.join('?' * len(rows[0]))})", rows)  # noqa: S608
    old.close()
    for suffix in ("", "-wal", "-shm"):  # copied while the writer holds it: the rows are in the log
        shutil.copy(f"{tmp_path / 'scratch.db3'}{suffix}", f"{live}{suffix}")
    db.close()
    assert Path(f"{live}-wal").stat().st_size > 10 * live.stat().st_size
    shutil.copy(reference / "metadata.yaml", bag / "metadata.yaml")
    (trial,) = ftlog.load(bag)
    assert len(trial) == len(stamps)
    np.testing.assert_array_equal(trial["stamp_ns"], stamps)
    np.testing.assert_allclose(trial.wrench, wrench)
    assert stamps[0] == START_NS
    shutil.rmtree(reference.parent)

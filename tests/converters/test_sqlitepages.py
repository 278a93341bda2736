"""The page reader of ROS 2 sqlite3 files gives what sqlite3's queries give, or steps aside."""

from __future__ import annotations

import random
import sqlite3

import numpy as np
import pytest

from ftlog.converters import read
from ftlog.converters.bags.backends import sqlitepages
from ftlog.converters.bags.backends.db3 import Db3Recording
from ftlog.converters.bags.layout import Messages
from ftlog.errors import FtlogError

from ..bags import push, write_ros2

SCHEMA = """
CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
  serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);
CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL,
  data BLOB NOT NULL);
CREATE INDEX timestamp_idx ON messages (timestamp ASC);
"""
TOPICS = [(1, "/ft", "geometry_msgs/msg/WrenchStamped"), (2, "/camera", "sensor_msgs/msg/Image"),
          (3, "/peg", "geometry_msgs/msg/PoseStamped")]  # fmt: skip


def write_db3(path, rows, *, page_size=4096, ids=None, schema=SCHEMA):
    """Write a ROS 2-shaped sqlite3 file of (topic_id, timestamp, data) rows, ids given or 1, 2, …"""
    db = sqlite3.connect(path)
    db.execute(f"PRAGMA page_size = {page_size}")
    db.executescript(schema)
    db.executemany("INSERT INTO topics VALUES (?, ?, ?, 'cdr', '')", TOPICS)
    numbered = zip(ids or range(1, len(rows) + 1), rows, strict=True)
    insert = "INSERT INTO messages (id, topic_id, timestamp, data) VALUES (?, ?, ?, ?)"
    db.executemany(insert, [(i, *row) for i, row in numbered])
    db.commit()
    db.close()
    return path


def mixed_rows(n=3000, seed=0):
    """Rows of three topics, interleaved: small fixed F/T messages, pages-long images, odd-sized poses."""
    rng = random.Random(seed)  # noqa: S311 - test data
    rows = []
    for k in range(n):
        topic = rng.choice([1, 1, 1, 3, 2] if k % 50 else [2])
        size = {1: 84, 2: rng.choice([600, 5000, 70_000]), 3: rng.randrange(0, 300)}[topic]
        late = -3 * 10**7 if k % 97 == 5 else 0  # every 97th row logged before the one ahead of it
        rows.append((topic, 1_700_000_000 * 10**9 + k * 10**7 + late, rng.randbytes(size)))
    return rows


def both(path, monkeypatch):
    """The recording as the page reader reads it, and as sqlite3's queries read it."""
    pages = Db3Recording(path)
    assert all(table is not None for table in pages._tables.values()), "the page reader stepped aside"
    with monkeypatch.context() as patch:
        patch.setattr(sqlitepages.MessageTable, "open", _unavailable)
        queries = Db3Recording(path)
    return pages, queries


def _unavailable(*_):
    raise sqlitepages.PagesUnavailable("turned off by the test")


def same(a, b):
    assert len(a) == len(b)
    np.testing.assert_array_equal(a.log_ns, b.log_ns)
    np.testing.assert_array_equal(a.lengths, b.lengths)
    assert [a.raw(i) for i in range(len(a))] == [b.raw(i) for i in range(len(b))]


def check_alike(pages, queries):
    assert [(c.topic, c.msgtype, c.count) for c in pages.connections] == [
        (c.topic, c.msgtype, c.count) for c in queries.connections
    ]
    for c in queries.connections:
        same(pages.messages(c.topic, c.msgtype), queries.messages(c.topic, c.msgtype))
        streamed = Messages.concat(list(pages.blocks(c.topic, c.msgtype)))
        same(streamed, Messages.concat(list(queries.blocks(c.topic, c.msgtype))))
        assert pages.in_order(c.topic, c.msgtype) == queries.in_order(c.topic, c.msgtype)
        assert pages.first_time(c.topic, c.msgtype) == queries.first_time(c.topic, c.msgtype)


@pytest.mark.parametrize("page_size", [512, 4096, 65536])
def test_pages_give_what_queries_give_with_rows_that_overflow_their_pages(tmp_path, monkeypatch, page_size):
    monkeypatch.setattr(sqlitepages, "BLOCK_BYTES", 3 * page_size)  # blocks of a few pages
    path = write_db3(tmp_path / "mixed.db3", mixed_rows(), page_size=page_size)
    pages, queries = both(path, monkeypatch)
    check_alike(pages, queries)
    assert pages.in_order("/ft", TOPICS[0][2]) is False


def test_deleted_rows_large_ids_and_every_size_of_integer(tmp_path, monkeypatch):
    """Freed cells, row ids of up to 6 bytes, log times of serial types 1-6, 8 and 9 and negative ones."""
    times = [0, 1, -1, 127, -128, 300, 70_000, -(2**23), 2**31 - 1, 2**40, -(2**47), 2**62, -(2**63)]
    rows = [(1 + k % 3, times[k % len(times)], bytes([k % 256]) * (k % 40)) for k in range(2000)]
    ids = [1 + k * 2**29 for k in range(len(rows))]
    path = write_db3(tmp_path / "sizes.db3", rows, ids=ids)
    db = sqlite3.connect(path)
    db.execute("DELETE FROM messages WHERE id % 7 = 1")  # free cells in the middle of pages
    db.commit()
    db.close()
    pages, queries = both(path, monkeypatch)
    check_alike(pages, queries)


def test_null_and_text_values_read_as_the_careful_queries_read_them(tmp_path, monkeypatch):
    """A damaged row (NULL data, text time) gives no bytes and time 0 on either path."""
    loose = SCHEMA.replace("NOT NULL", "")
    rows = [(1, 10 * k, bytes(84)) for k in range(500)]
    rows[10] = (1, 100, None)
    rows[20] = (1, "late", bytes(84))
    rows[30] = (1, 300, "text where bytes belong")
    path = write_db3(tmp_path / "damaged.db3", rows, schema=loose)
    pages, queries = both(path, monkeypatch)
    check_alike(pages, queries)
    assert pages.messages("/ft", TOPICS[0][2]).lengths.tolist().count(0) == 2


def test_a_bag_written_by_rosbags_converts_alike_on_both_paths(tmp_path, monkeypatch):
    path = write_ros2(tmp_path / "bag", push(600, ros1=False)[0])
    (trial,) = read(path)
    with monkeypatch.context() as patch:
        patch.setattr(sqlitepages.MessageTable, "open", _unavailable)
        (reference,) = read(path)
    for column in reference.columns:
        np.testing.assert_array_equal(trial[column], reference[column], err_msg=column)
    assert trial.meta.counts.read == reference.meta.counts.read == {"/ft": 600, "/peg": 300}


def test_a_write_ahead_log_or_a_table_of_another_shape_takes_the_queries(tmp_path):
    path = write_db3(tmp_path / "wal.db3", mixed_rows(200))
    (tmp_path / "wal.db3-wal").write_bytes(b"\x00" * 32)
    recording = Db3Recording(path)
    assert list(recording._tables.values()) == [None]
    wider = SCHEMA.replace("data BLOB NOT NULL", "data BLOB NOT NULL, extra TEXT")
    other = write_db3(tmp_path / "other.db3", [(1, 5, b"x")], schema=wider)
    assert list(Db3Recording(other)._tables.values()) == [None]
    assert len(Db3Recording(other).messages("/ft", TOPICS[0][2])) == 1


def _interior_root(path):
    db = sqlite3.connect(path)
    root = db.execute("SELECT rootpage FROM sqlite_master WHERE name = 'messages'").fetchone()[0]
    size = db.execute("PRAGMA page_size").fetchone()[0]
    db.close()
    return root, size


def _walk_and_count(table, fd):
    """What MessageTable.open does after SQLite's count: walk the tree (a cycle is found here), then
    count the leaves' cells (a leaf past the file is found here)."""
    table.leaves = table._walk(fd)
    return table._leaf_cells(fd)


def test_a_cycle_or_a_wild_pointer_in_the_tree_never_hangs_and_never_reads_wrong(tmp_path, cli):
    """An interior page pointing at itself or past the file: the page walk refuses it (no loop, no read
    past the file), and the converter fails in one line (SQLite finds the file malformed too)."""
    for name, patch_child in [("cycle", lambda root: root), ("wild", lambda _: 10**6)]:
        path = write_db3(tmp_path / f"{name}.db3", [(1, 10 * k, bytes(84)) for k in range(3000)])
        root, size = _interior_root(path)
        data = bytearray(path.read_bytes())
        at = (root - 1) * size
        assert data[at] == sqlitepages.INTERIOR
        data[at + 8 : at + 12] = patch_child(root).to_bytes(4, "big")  # the rightmost child
        path.write_bytes(bytes(data))
        table = sqlitepages.MessageTable(path, root, expected=3000)
        with path.open("rb") as file:
            table._read_header(file.fileno())
            with pytest.raises(sqlitepages.PagesUnavailable, match=r"twice|out of the file"):
                _walk_and_count(table, file.fileno())
        run = cli("convert", path, "-o", tmp_path / f"{name}-out")
        assert run.code != 0
        (line,) = [x for x in run.err.splitlines() if "malformed" in x]
        assert str(path.name) in line
        assert not (tmp_path / f"{name}-out").exists() or not list(
            (tmp_path / f"{name}-out").glob("*.parquet")
        )


@pytest.mark.parametrize("where", [0.1, 0.3, 0.5, 0.7, 0.9])
def test_a_damaged_leaf_page_fails_in_one_line_or_is_counted(tmp_path, where):
    """Garbage over a leaf page: the page reader steps aside, and SQLite either refuses the file
    (one line, nothing written) or skips the page's rows, which the trial's notes then count."""
    bag = write_ros2(tmp_path / "bag", push(3000, ros1=False)[0])
    (db3,) = bag.glob("*.db3")
    _, size = _interior_root(db3)
    leaves = sqlitepages.MessageTable.open(db3, sqlite3.connect(db3)).leaves
    page = leaves[int(len(leaves) * where)]
    data = bytearray(db3.read_bytes())
    data[(page - 1) * size + 8 : page * size] = b"\xff" * (size - 8)
    db3.write_bytes(bytes(data))
    try:
        (trial,) = read(bag)
    except FtlogError as error:
        said = str(error)
    else:
        said = ""
    if said:
        assert "\n" not in said
        assert "malformed" in said
        return
    assert len(trial) < 3000
    assert any(f"the index lists 3000 messages on /ft but {len(trial)} were read" in note
               for note in trial.meta.source.notes)  # fmt: skip

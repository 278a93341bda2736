"""Split recordings read as a stream give the trials a whole read gives, chunk boundaries anywhere."""

from __future__ import annotations

import numpy as np
import pytest

from ftlog.converters import read
from ftlog.converters.bags import session as bagsession
from ftlog.converters.bags.backends import db3 as db3_files
from ftlog.converters.bags.backends import sqlitepages
from ftlog.core.schema import COLUMNS

from ..bags import START, pose, ros2_schema, signal, typestore, wrench, write_mcap, write_ros1, write_ros2

PUSHES = 4
N = 400  # samples per push
FT, POSE = "geometry_msgs/msg/WrenchStamped", "geometry_msgs/msg/PoseStamped"


def pushes(ros1: bool, *, markers: bool = False):
    """Messages of PUSHES pushes 3 s apart, F/T at 100 Hz and pose at 50 Hz (and a marker before each)."""
    store = typestore(ros1)
    stamps, values = signal(N)
    messages = []
    for k in range(PUSHES):
        shift = k * (N * 10**7 + 3 * 10**9)
        for i in range(N):
            s = int(stamps[i]) + shift
            messages.append(("/ft", FT, s + 500_000, wrench(store, s, values[i], seq=i, ros1=ros1)))
            if i % 2 == 0:
                at = s + 2_000_000
                where = (0.001 * i, 0.002, 0.01)
                messages.append(("/peg", POSE, at, pose(store, at, where, 0.01 * i, ros1=ros1)))
        if markers:
            string = store.types["std_msgs/msg/String"]
            marker = string(data=f"push {k}")
            messages.append(("/trial", "std_msgs/msg/String", START + shift - 10**8, marker))
    messages.sort(key=lambda m: m[2])
    return messages


def write(kind: str, path, messages):
    if kind == "ros1":
        return write_ros1(path / "p.bag", messages, chunk_bytes=4096)  # many small chunks
    return write_ros2(path / "p", messages, storage=kind)


def whole(monkeypatch, path, **options):
    """The trials as a whole read makes them (the streaming path turned off)."""
    with monkeypatch.context() as patch:
        patch.setattr(bagsession.Session, "_streamable", lambda *_: False)
        return list(read(path, **options))


@pytest.fixture(params=["pages", "queries"])
def db3(request, monkeypatch):
    """Read sqlite3 bags from their pages a page per block, or with sqlite3's queries."""
    if request.param == "pages":
        monkeypatch.setattr(sqlitepages, "BLOCK_BYTES", 1)  # a block per page: blocks end anywhere
    else:
        monkeypatch.setattr(sqlitepages.MessageTable, "open", _unavailable)
    return request.param


def _unavailable(*_):
    raise sqlitepages.PagesUnavailable("turned off by the test")


@pytest.fixture
def choices(monkeypatch):
    """Record whether each read took the streaming path."""
    seen: list[bool] = []
    original = bagsession.Session._streamable
    monkeypatch.setattr(bagsession.Session, "_streamable", lambda *a: seen.append(original(*a)) or seen[-1])
    return seen


def same_trials(streamed, reference):
    assert [t.meta.id for t in streamed] == [t.meta.id for t in reference]
    for a, b in zip(streamed, reference, strict=True):
        assert a.meta.counts.balanced(), a.meta.counts
        assert a.meta.user == b.meta.user
        for column in COLUMNS:
            if column in b:
                np.testing.assert_array_equal(a[column], b[column], err_msg=column)
            else:
                assert column not in a


@pytest.mark.parametrize("kind", ["ros1", "mcap", "sqlite3"])
def test_split_by_gap_as_a_stream_matches_the_whole_read(tmp_path, monkeypatch, choices, kind, db3):
    monkeypatch.setattr(db3_files, "PAGE", 97)  # sqlite3 pages that end anywhere in a push
    path = write(kind, tmp_path, pushes(kind == "ros1"))
    streamed = list(read(path, split_gap=1.0))
    assert choices == [True]
    assert len(streamed) == PUSHES
    assert all(len(t) == N for t in streamed)
    assert all(np.isfinite(t["Px"]).mean() > 0.95 for t in streamed)  # the pose of each push, its own
    same_trials(streamed, whole(monkeypatch, path, split_gap=1.0))
    total = sum(sum(t.meta.counts.read.values()) for t in streamed)
    assert total == PUSHES * (N + N // 2)  # every F/T and pose message counted once


@pytest.mark.parametrize("kind", ["ros1", "sqlite3"])
def test_split_by_markers_as_a_stream_matches_the_whole_read(tmp_path, monkeypatch, choices, kind, db3):
    monkeypatch.setattr(db3_files, "PAGE", 101)
    path = write(kind, tmp_path, pushes(kind == "ros1", markers=True))
    streamed = list(read(path, split_topic="/trial"))
    assert choices == [True]
    assert [t.meta.user["marker"] for t in streamed] == [f"push {k}" for k in range(PUSHES)]
    same_trials(streamed, whole(monkeypatch, path, split_topic="/trial"))


def test_a_message_stamped_in_the_trial_before_joins_it_or_is_counted(tmp_path, monkeypatch, choices, db3):
    """A late copy logged just after a split joins its trial; one logged chunks later is counted."""
    monkeypatch.setattr(db3_files, "PAGE", 50)
    store = typestore(ros1=False)
    stamps, values = signal(300)
    stamps[150:] += 5 * 10**9
    order = [*range(150), 10, *range(150, 300), 20]  # 10 again just after the pause; 20 again at the end
    messages = [("/ft", FT, START + k * 10**7, wrench(store, stamps[i], values[i], ros1=False))
                for k, i in enumerate(order)]  # fmt: skip
    path = write_ros2(tmp_path / "late", messages)
    first, second = read(path, split_gap=1.0)
    assert choices == [True]
    assert first.meta.counts.dropped == {"duplicate message (same time and values)": 1}
    np.testing.assert_array_equal(first["stamp_ns"], stamps[:150])
    np.testing.assert_array_equal(second["stamp_ns"], stamps[150:])  # nothing from the first push
    assert second.meta.counts.dropped == {
        "message stamped within an earlier trial but logged after it was written": 1
    }
    assert first.meta.counts.balanced()
    assert second.meta.counts.balanced()


def test_chunks_that_overlap_in_time_are_read_whole(tmp_path, choices):
    """An MCAP whose chunks overlap in log time is not streamed (the index says so), and reads right."""
    stamps, values = signal(600)
    stamps[300:] += 5 * 10**9
    store = typestore(ros1=False)
    raws = [(int(s) + 10**5, bytes(store.serialize_cdr(wrench(store, s, v, ros1=False),
             "geometry_msgs/msg/WrenchStamped"))) for s, v in zip(stamps, values, strict=True)]  # fmt: skip
    raws[100], raws[400] = raws[400], raws[100]  # two messages logged in each other's chunk
    schema = ros2_schema("geometry_msgs/msg/WrenchStamped")
    channels = [("/ft", "cdr", "geometry_msgs/msg/WrenchStamped", "ros2msg", schema, raws)]
    path = write_mcap(tmp_path / "overlap.mcap", channels, chunk_size=2048)
    first, second = read(path, split_gap=1.0)
    assert choices == [False]
    np.testing.assert_array_equal(first["stamp_ns"], stamps[:300])
    np.testing.assert_array_equal(second["stamp_ns"], stamps[300:])


def test_undecodable_and_unstamped_messages_are_counted_in_their_own_trial(tmp_path, monkeypatch, db3):
    monkeypatch.setattr(db3_files, "PAGE", 64)
    store = typestore(ros1=False)
    stamps, values = signal(300)
    stamps[150:] += 5 * 10**9
    messages = [("/ft", "geometry_msgs/msg/WrenchStamped", int(s) + 10**5, wrench(store, s, v, ros1=False))
                for s, v in zip(stamps, values, strict=True)]  # fmt: skip
    messages[200][3].header.stamp = type(messages[200][3].header.stamp)(0, 0)  # unset, in the second push
    path = write_ros2(tmp_path / "unset", messages)
    first, second = read(path, split_gap=1.0)
    assert len(first) == 150
    assert not first.meta.counts.dropped
    assert second.meta.counts.dropped == {
        "message without a header stamp (the stream's clock is its header stamps)": 1
    }
    assert second.meta.counts.balanced()
    assert any("header stamps" in n for n in second.meta.source.notes)


def test_mcap_split_reads_pose_from_another_channel(tmp_path):
    """A standalone MCAP with F/T and pose channels, split by gap: each push with its own pose."""
    path = write(
        "mcap", tmp_path, pushes(ros1=False)
    )  # a ROS 2 bag with MCAP storage: its .mcap read directly
    (mcap,) = path.glob("*.mcap")
    trials = list(read(mcap, split_gap=1.0))
    assert [len(t) for t in trials] == [N] * PUSHES
    for k, trial in enumerate(trials):
        assert trial.meta.id == f"{mcap.stem}-{k:03d}"
        assert np.nanmax(trial["Px"]) < 0.001 * N  # the pose of this push only

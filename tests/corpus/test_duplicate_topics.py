"""Class 7: a republished copy of the F/T topic: the upstream one chosen, in every file of a folder."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import ftlog

from ..bags import signal, typestore, wrench, write_ros1

DRIVER, RELAY = "/netft_data", "/forcetorque"


def _bag(path: Path, *, copy_extra: bool, offset: float = 0.0) -> Path:
    """The driver's topic and a relay's copy: same stamps and values, logged 3 ms later, seq from 1."""
    store = typestore(ros1=True)
    stamps, values = signal(200)
    values = values + offset
    topic_type = "geometry_msgs/msg/WrenchStamped"
    messages = []
    for i, (s, v) in enumerate(zip(stamps, values, strict=True)):
        if i > 0 or not copy_extra:  # the driver's first message was lost in this file; the relay has it
            messages.append((DRIVER, topic_type, s + 1_000_000, wrench(store, s, v, seq=i)))
        messages.append((RELAY, topic_type, s + 4_000_000, wrench(store, s, v, seq=i + 1)))
    return write_ros1(path, sorted(messages, key=lambda m: m[2]))


def test_the_upstream_topic_is_chosen_over_a_copy_with_one_message_more(tmp_path: Path) -> None:
    (trial,) = ftlog.load(_bag(tmp_path / "copy.bag", copy_extra=True))
    assert trial.meta.user["wrench_topic"] == DRIVER
    assert any("republished copy" in n and "upstream" in n for n in trial.meta.source.notes)
    assert len(trial) == 200  # the first sample, lost by the driver, taken from the relay (199 lost it)


def test_every_file_of_a_folder_gets_the_same_topic(tmp_path: Path, cli) -> None:
    lab = tmp_path / "lab"
    lab.mkdir()
    for k in range(4):
        _bag(lab / f"push{k}.bag", copy_extra=k == 2, offset=float(k))  # four pushes, no copies
    run = cli("convert", lab, "-o", tmp_path / "ds")
    assert run.code == 0, run.err
    topics = {t.meta.user["wrench_topic"] for t in ftlog.Dataset(tmp_path / "ds")}
    assert topics == {DRIVER}


def test_two_sensors_are_no_copies(tmp_path: Path) -> None:
    store = typestore(ros1=True)
    stamps, values = signal(100)
    kind = "geometry_msgs/msg/WrenchStamped"
    messages = [
        ("/left", kind, s, wrench(store, s, v, seq=i))
        for i, (s, v) in enumerate(zip(stamps, values, strict=True))
    ]
    messages += [("/right", kind, s + 10, wrench(store, s, v + 1.0, seq=i))
                 for i, (s, v) in enumerate(zip(stamps[:99], values[:99], strict=True))]  # fmt: skip
    (trial,) = ftlog.load(write_ros1(tmp_path / "two.bag", sorted(messages, key=lambda m: m[2])))
    assert trial.meta.user["wrench_topic"] == "/left"  # most messages, as before
    assert not any("republished copy" in n for n in trial.meta.source.notes)
    assert np.array_equal(trial.wrench, values)


def test_a_folder_takes_one_topic_where_the_ranking_would_flip(tmp_path: Path, cli) -> None:
    """Two sensors, no copies: /a has more messages in three files, /b in one; all four take /a."""
    store = typestore(ros1=True)
    kind = "geometry_msgs/msg/WrenchStamped"
    lab = tmp_path / "lab"
    lab.mkdir()
    for k in range(4):
        stamps, values = signal(100)
        sizes = {"/a": 100, "/b": 99} if k != 1 else {"/a": 99, "/b": 100}
        stamps = stamps + k * 10**10  # four pushes, one after the other (not copies of one)
        messages = [(topic, kind, s + j, wrench(store, s, v + j, seq=i))
                    for j, (topic, n) in enumerate(sizes.items())
                    for i, (s, v) in enumerate(zip(stamps[:n], values[:n], strict=True))]  # fmt: skip
        write_ros1(lab / f"run{k}.bag", sorted(messages, key=lambda m: m[2]))
    run = cli("convert", lab, "-o", tmp_path / "ds")
    assert run.code == 0, run.err
    assert {t.meta.user["wrench_topic"] for t in ftlog.Dataset(tmp_path / "ds")} == {"/a"}
    assert run.err.count("as for most files of its folder") == 1  # said once, for the one file


def _gappy(path: Path, *, missing_every: int) -> tuple[Path, np.ndarray, np.ndarray]:
    """The driver lost every `missing_every`-th message; the relay republished all of them."""
    store = typestore(ros1=True)
    stamps, values = signal(300)
    topic_type = "geometry_msgs/msg/WrenchStamped"
    messages = []
    for i, (s, v) in enumerate(zip(stamps, values, strict=True)):
        if i % missing_every:
            messages.append((DRIVER, topic_type, s + 1_000_000, wrench(store, s, v, seq=i)))
        messages.append((RELAY, topic_type, s + 4_000_000, wrench(store, s, v, seq=i + 1)))
    return write_ros1(path, sorted(messages, key=lambda m: m[2])), stamps, values


def test_samples_only_the_copy_holds_are_taken_from_it_and_counted(tmp_path: Path) -> None:
    """Every 10th driver message lost: 30 of 300 samples existed only in the copy and were dropped, unsaid."""
    path, stamps, values = _gappy(tmp_path / "gappy.bag", missing_every=10)
    (trial,) = ftlog.load(path)
    assert trial.meta.user["wrench_topic"].startswith(DRIVER)  # the upstream one is still the one chosen
    assert np.array_equal(trial["stamp_ns"], stamps)  # all 300, in order
    assert np.allclose(trial.wrench, values)
    counts = trial.meta.counts
    assert counts.balanced()
    assert counts.read == {DRIVER: 270, RELAY: 300}
    assert sum(counts.dropped.values()) == 270  # the copy's duplicates, counted with their reason
    note = next(n for n in trial.meta.source.notes if RELAY in n and DRIVER in n)
    assert "30" in note  # the numbers said

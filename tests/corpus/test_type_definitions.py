"""Class 2 and 3: the definitions inside a file are the truth for it; encodings without ROS fields."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import ftlog
from ftlog.errors import FormatError

from ..bags import push, ros2_schema, signal, typestore, write_mcap

OLD_SPLIT_EVENT = "string closed_file\nstring opened_file\n"  # older than rosbags' (no node_name)
SPLIT_TYPE = "rosbag2_interfaces/msg/WriteSplitEvent"
WRENCH = "geometry_msgs/msg/WrenchStamped"


def _cdr_wrenches(n: int = 200) -> tuple[list[tuple[int, bytes]], np.ndarray]:
    store = typestore(ros1=False)
    stamps, values = signal(n)
    from ..bags import wrench

    rows = [(int(s), bytes(store.serialize_cdr(wrench(store, int(s), v, ros1=False), WRENCH)))
            for s, v in zip(stamps, values, strict=True)]  # fmt: skip
    return rows, values


def _old_split_event_payload() -> bytes:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(OLD_SPLIT_EVENT, SPLIT_TYPE))
    message = store.types[SPLIT_TYPE](closed_file="a.mcap", opened_file="b.mcap")
    return bytes(store.serialize_cdr(message, SPLIT_TYPE))


def test_an_embedded_definition_older_than_the_builtin_one_loses_nothing(tmp_path: Path) -> None:
    messages, values = _cdr_wrenches()
    path = write_mcap(tmp_path / "split.mcap", [
        ("/ft", "cdr", WRENCH, "ros2msg", ros2_schema(WRENCH), messages),
        ("/events/write_split", "cdr", SPLIT_TYPE, "ros2msg", OLD_SPLIT_EVENT.encode(),
         [(messages[10][0], _old_split_event_payload())]),
    ])  # fmt: skip
    (trial,) = ftlog.load(path)
    assert np.array_equal(trial.wrench, values)
    assert trial.meta.counts.read["/ft"] == len(values)


def test_a_definition_that_cannot_be_parsed_drops_only_its_topic(tmp_path: Path) -> None:
    messages, values = _cdr_wrenches()
    path = write_mcap(tmp_path / "bad.mcap", [
        ("/ft", "cdr", WRENCH, "ros2msg", ros2_schema(WRENCH), messages),
        ("/junk", "cdr", "lab_msgs/msg/Broken", "ros2msg", b"this is ]] not a [[ definition\n" * 30,
         [(messages[0][0], b"\0\1\0\0")]),
    ])  # fmt: skip
    (trial,) = ftlog.load(path)
    assert np.array_equal(trial.wrench, values)
    notes = [n for n in trial.meta.source.notes if "lab_msgs/msg/Broken" in n and "cannot be read" in n]
    assert len(notes) == 1
    assert "\n" not in notes[0]
    assert len(notes[0]) < 400  # one line, not the 30 lines of the definition


def test_ros1_connections_with_clashing_definitions_of_one_type(tmp_path: Path) -> None:
    """A second connection defines std_msgs/Header with an extra field: /ft keeps its own definition."""
    from rosbags.rosbag1 import Writer

    messages, _, values = push(200, ros1=True)
    store = typestore(ros1=True)
    other_def = "std_msgs/Header header\nfloat64 level\n" + "=" * 80 + "\nMSG: std_msgs/Header\n" + \
        "uint32 seq\ntime stamp\nstring frame_id\nuint8 extra\n"  # fmt: skip
    path = tmp_path / "clash.bag"
    with Writer(path) as writer:
        ft = writer.add_connection("/ft", "geometry_msgs/msg/WrenchStamped", typestore=store)
        other = writer.add_connection("/other", "lab/msg/Level", msgdef=other_def, md5sum="0" * 32)
        for topic, msgtype, log, message in messages:
            if topic == "/ft":
                writer.write(ft, int(log), store.serialize_ros1(message, msgtype))
        payload = bytes(4) + bytes(8) + bytes(4) + bytes(1) + bytes(8)  # seq, stamp, '' frame, extra, level
        writer.write(other, int(messages[0][2]), payload)
    (trial,) = ftlog.load(path)
    assert np.array_equal(trial.wrench, values)
    assert trial.meta.counts.read["/ft"] == len(values)


def test_json_mcap_without_header_fields(tmp_path: Path) -> None:
    stamps, values = signal(150)
    rows = [
        (int(s), json.dumps({"wrench": {"force": dict(zip("xyz", v[:3], strict=True)),
                                        "torque": dict(zip("xyz", v[3:], strict=True))}}).encode())
        for s, v in zip(stamps, values, strict=True)
    ]  # fmt: skip
    path = write_mcap(tmp_path / "nohdr.mcap", [("/ft", "json", "Wrench", "jsonschema", b"{}", rows)])
    (trial,) = ftlog.load(path)
    assert np.allclose(trial.wrench, values)
    assert trial.meta.counts.read["/ft"] == 150
    assert any("log times" in n for n in trial.meta.source.notes)


def test_an_unexpected_exception_is_called_a_bug_not_damage(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    messages, _ = _cdr_wrenches(50)
    path = write_mcap(tmp_path / "ok.mcap", [
        ("/ft", "cdr", WRENCH, "ros2msg", ros2_schema(WRENCH), messages)])  # fmt: skip

    def broken(*_args, **_kwargs):
        raise ZeroDivisionError("boom")

    monkeypatch.setattr("ftlog.converters.bags.session.iter_trials", broken)
    with pytest.raises(FormatError) as caught:
        ftlog.load(path)
    assert "damaged" not in str(caught.value)
    assert "ftlog bug" in str(caught.value)
    assert "--debug" in str(caught.value)

"""Bags and MCAP files: real recordings of others, and files written here with rosbags' writers."""

import random

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from ftlog.converters import detect, read
from ftlog.errors import FormatError, FtlogError, OptionsError

from ..bags import FT_SENSOR_TYPE, START, ft_sensor, push, signal, typestore, wrench, write_ros1, write_ros2


def one(path, **options):
    (trial,) = read(path, **options)
    assert trial.meta.counts.balanced(), trial.meta.counts
    return trial


def rosbags_values(path, topic):
    """What a hand-written rosbags loop reads from a topic: header stamps and the wrench."""
    stamps, rows = [], []
    with AnyReader([path]) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        for connection, _, raw in reader.messages(connections=connections):
            message = reader.deserialize(raw, connection.msgtype)
            stamps.append(message.header.stamp.sec * 10**9 + message.header.stamp.nanosec)
            w = message.wrench
            rows.append([w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z])
    return np.array(stamps), np.array(rows)


@pytest.mark.parametrize(
    ("name", "samples", "chosen", "other"),
    [
        ("Test_metal_1.bag", 803, "/netft_data", "/forcetorque"),  # more messages
        # As many messages, and /forcetorque's first came first, but it is /netft_data's republished copy.
        ("Test_st_1.bag", 602, "/netft_data", "/forcetorque"),
        # (each copy also holds one sample its upstream lost: it is taken from the copy)
    ],
)
def test_real_ros1_bags_equal_rosbags(realdata, name, samples, chosen, other):
    path = realdata / "ros1" / name
    trial = one(path)
    assert trial.meta.user["wrench_topic"] == chosen
    stamps, values = rosbags_values(path, chosen)
    assert samples == len(stamps)
    copy_stamps, copy_values = rosbags_values(path, other)  # what only the copy holds is taken from it
    only = ~np.isin(copy_stamps, stamps)
    assert only.sum() == 1
    stamps, values = np.concatenate([stamps, copy_stamps[only]]), np.vstack([values, copy_values[only]])
    assert len(trial) == len(stamps)
    order = np.argsort(stamps, kind="stable")
    assert np.array_equal(trial["stamp_ns"], stamps[order])
    assert np.array_equal(trial.wrench, values[order])
    assert trial.meta.sensor_frame == "link_ft"
    assert trial.meta.counts.read[chosen] == samples
    assert trial.meta.counts.read[other] == len(copy_stamps)
    assert trial.meta.counts.balanced()
    notes = " | ".join(trial.meta.source.notes)
    assert (
        f"F/T topics {chosen} and {other} hold the same samples where both have one (a republished" in notes
    )
    assert "1 samples only the copy holds were taken from it" in notes
    assert trial.meta.user["pose_topic"].startswith("/vicon/")
    assert trial.has_pose
    assert 99 < trial.meta.sample_rate < 101


def test_real_bag_overrides(realdata):
    path = realdata / "ros1" / "Test_metal_1.bag"
    other = one(path, wrench_topic="/forcetorque", pose_topic="/tip_pose")
    assert len(other) == 442
    assert other.meta.user == {"wrench_topic": "/forcetorque", "pose_topic": "/tip_pose"}
    with pytest.raises(
        OptionsError,
        match="--wrench-topic '/nope': no such wrench stream; candidates: /forcetorque, /netft_data",
    ):
        one(path, wrench_topic="/nope")
    log = one(path, time_source="log")
    assert "time from log times" in log.meta.source.notes[0]


def test_real_bag_pose_from_tf(realdata):
    path = realdata / "ros1" / "Test_metal_1.bag"
    with AnyReader([path]) as reader:
        connection = next(c for c in reader.connections if c.topic == "/tf")
        _, _, raw = next(reader.messages(connections=[connection]))
        frame = reader.deserialize(raw, connection.msgtype).transforms[0].child_frame_id
    trial = one(path, pose_frame=frame)
    assert trial.meta.user["pose_topic"] == f"/tf[{frame}]"
    assert np.isfinite(trial["Px"]).sum() > 0
    with pytest.raises(OptionsError, match="is not a /tf child frame; frames: "):
        one(path, pose_frame="no_such_frame")


@pytest.mark.parametrize(
    "rel",
    ["ros1/test_bag.bag", "ros1/test_bag_multiple_connections.bag", "ros2/cdr_test_sqlite3",
     "ros2/cdr_test_mcap", "ros2/wbag_mcap", "ros2/compressed_bag", "ros2/cdr_test_mcap/cdr_test_0.mcap"],
)  # fmt: skip
def test_real_files_without_ft_say_what_they_have(realdata, rel):
    with pytest.raises(FormatError, match=r"no force/torque topic found .*; topics: ") as error:
        list(read(realdata / rel))
    with AnyReader([realdata / rel], default_typestore=typestore(ros1=False)) as reader:
        for connection in reader.connections:
            assert f"{connection.topic} ({connection.msgtype}" in str(error.value)
    assert str(error.value).count("/test_topic (std_msgs/msg/String") <= 1


def test_detects_each_format(realdata, tmp_path):
    assert detect(realdata / "ros1" / "test_bag.bag").name == "rosbag1"
    assert detect(realdata / "ros2" / "wbag_mcap").name == "rosbag2"
    assert detect(realdata / "ros2" / "cdr_test_mcap" / "cdr_test_0.mcap").name == "mcap"


@pytest.mark.parametrize("compression", [None, "bz2", "lz4"])
def test_ros1_round_trip(tmp_path, compression):
    messages, stamps, values = push()
    path = write_ros1(tmp_path / "push.bag", messages, compression=compression)
    trial = one(path)
    assert np.array_equal(trial["stamp_ns"], stamps)
    assert np.array_equal(trial.wrench, values)
    assert trial["cont"].tolist() == list(range(len(stamps)))
    assert trial.meta.sensor_frame == "ft_link"
    assert trial.meta.counts.read == {"/ft": 300, "/peg": 150}
    assert trial.meta.counts.merged == 150
    # pose 2 ms after every other F/T sample: linear in between, NaN before the first one
    assert np.isnan(trial["Px"][0])
    assert trial["Px"][3] == pytest.approx(0.001 * 2 + 0.001 * 2 * (10 - 2) / 20, abs=1e-9)
    assert trial["Az"][101] == pytest.approx(0.01 * 100 + 0.01 * 2 * (10 - 2) / 20, abs=1e-9)


@pytest.mark.parametrize(
    ("storage", "compression"),
    [("sqlite3", None), ("mcap", None), ("sqlite3", "message"), ("mcap", "file"), ("mcap", "message")],
)
def test_ros2_round_trip(tmp_path, storage, compression):
    messages, stamps, values = push(ros1=False)
    path = write_ros2(tmp_path / "bag", messages, storage=storage, compression=compression)
    assert detect(path).name == "rosbag2"
    trial = one(path)
    assert np.array_equal(trial["stamp_ns"], stamps)
    assert np.array_equal(trial.wrench, values)
    assert trial.meta.counts.read == {"/ft": 300, "/peg": 150}
    assert trial.meta.sensor_frame == "ft_link"
    assert "decoded one by one" not in " | ".join(trial.meta.source.notes)  # all in bulk


def test_odd_frame_id_lengths_take_the_one_by_one_path(tmp_path):
    """CDR aligns the wrench after frame_id: each string length gives another layout."""
    store = typestore(ros1=False)
    stamps, values = signal(40)
    frames = ["a", "ab", "abc", "abcd", "abcde"]
    topic, msgtype = "/ft", "geometry_msgs/msg/WrenchStamped"
    messages = [(topic, msgtype, s, wrench(store, s, v, frame=frames[i % 5], ros1=False))
                for i, (s, v) in enumerate(zip(stamps, values, strict=True))]  # fmt: skip
    trial = one(write_ros2(tmp_path / "bag", messages))
    assert np.array_equal(trial.wrench, values)
    assert "/ft: 32 of 40 messages decoded one by one" in " | ".join(trial.meta.source.notes)


def test_custom_message_type_from_the_bag(tmp_path):
    store = typestore(ros1=True)
    stamps, values = signal(50)
    values = values.astype(np.float32).astype(np.float64)
    messages = [
        ("/robotiq_ft_sensor", FT_SENSOR_TYPE, s, ft_sensor(store, v))
        for s, v in zip(stamps, values, strict=True)
    ]
    trial = one(write_ros1(tmp_path / "ft.bag", messages))
    assert np.array_equal(trial.wrench, values)
    assert "time from log times" in trial.meta.source.notes[0]  # no header: log times
    assert trial.meta.source.topics == {"/robotiq_ft_sensor": FT_SENSOR_TYPE}


def test_duplicates_out_of_order_and_gaps(tmp_path):
    store = typestore(ros1=True)
    stamps, values = signal(200)
    stamps[100:] += 5 * 10**9  # a 5 s pause: two pushes
    order = list(range(200))
    order[50], order[60] = 60, 50  # two messages stamped out of order
    order.append(10)  # and a duplicate of message 10, logged last
    topic, msgtype = "/ft", "geometry_msgs/msg/WrenchStamped"
    messages = [(topic, msgtype, START + k * 10**7, wrench(store, stamps[i], values[i], seq=i))
                for k, i in enumerate(order)]  # fmt: skip
    path = write_ros1(tmp_path / "messy.bag", messages)
    trial = one(path)
    assert trial.meta.counts.dropped == {"duplicate message (same time and values)": 1}
    assert np.array_equal(trial["stamp_ns"], stamps)
    assert np.array_equal(trial.wrench, values)
    assert any("3 of 201 messages moved to put them in time order" in n for n in trial.meta.source.notes)
    first, second = read(path, split_gap=1.0)
    assert (len(first), len(second)) == (100, 100)
    assert second["t"][0] == 0.0
    assert second["stamp_ns"][0] == stamps[100]
    assert sum(sum(t.meta.counts.read.values()) for t in (first, second)) == 201
    assert all(t.meta.counts.balanced() for t in (first, second))


def test_split_on_a_marker_topic(tmp_path):
    messages, stamps, _ = push(300)
    store = typestore(ros1=True)
    string = store.types["std_msgs/msg/String"]
    markers = [
        ("/trial", "std_msgs/msg/String", stamps[i] - 1, string(data=f"trial {k}"))
        for k, i in enumerate((100, 200))
    ]
    path = write_ros1(tmp_path / "three.bag", sorted(messages + markers, key=lambda m: m[2]))
    trials = list(read(path, split_topic="/trial"))
    assert [len(t) for t in trials] == [100, 100, 100]
    assert [t.meta.id for t in trials] == ["three-000", "three-001", "three-002"]
    assert [t.meta.user.get("marker") for t in trials] == ["", "trial 0", "trial 1"]


def test_options_for_bags_only(tmp_path):
    messages, _, _ = push(20)
    path = write_ros1(tmp_path / "p.bag", messages)
    with pytest.raises(OptionsError, match="--map does not apply to rosbag1 input"):
        list(read(path, column_map={"Fx": "a"}))


def test_standalone_mcap_equals_its_bag(tmp_path):
    messages, stamps, _ = push(ros1=False)
    folder = write_ros2(tmp_path / "bag", messages, storage="mcap")
    (mcap_file,) = folder.glob("*.mcap")
    assert detect(mcap_file).name == "mcap"
    alone, in_bag = one(mcap_file), one(folder)
    assert np.array_equal(alone.wrench, in_bag.wrench)
    assert np.array_equal(alone["Px"], in_bag["Px"], equal_nan=True)
    assert np.array_equal(alone["stamp_ns"], stamps)
    assert alone.meta.counts.read == {"/ft": 300, "/peg": 150}


@pytest.mark.parametrize("storage", ["mcap", "ros1", "ros1-lz4"])
def test_fuzzed_files_raise_ftlog_errors_only(tmp_path, storage):
    """Truncations and byte flips: each case converts (counts balanced) or fails with the file named."""
    messages, _, _ = push(60, ros1=storage != "mcap")
    if storage == "mcap":
        (path,) = write_ros2(tmp_path / "bag", messages, storage="mcap").glob("*.mcap")
    else:
        path = write_ros1(
            tmp_path / "good.bag", messages, compression="lz4" if storage == "ros1-lz4" else None
        )
    good = path.read_bytes()
    rng = random.Random(11)  # noqa: S311 - seeded cases, not cryptography
    for case in range(30):
        data = bytearray(good)
        if case % 3 == 0:
            data = data[: rng.randrange(9, len(data))]
        else:
            for _ in range(rng.randrange(1, 6)):
                data[rng.randrange(9, len(data))] = rng.randrange(256)
        broken = tmp_path / f"fuzz{case}{path.suffix}"
        broken.write_bytes(bytes(data))
        try:
            trials = list(read(broken, format="mcap" if storage == "mcap" else "rosbag1"))
        except FtlogError as exc:
            assert str(broken) in str(exc)  # noqa: PT017 - every case either raises or converts
        else:
            assert all(t.meta.counts.balanced() for t in trials)


def test_mcap_json_protobuf_and_a_broken_schema(tmp_path):
    import json

    from ..bags import protobuf_wrench, write_mcap

    stamps, values = signal(50)

    def as_dict(s, v):
        stamp = {"sec": int(s // 10**9), "nanosec": int(s % 10**9)}
        force, torque = dict(zip("xyz", v[:3], strict=True)), dict(zip("xyz", v[3:], strict=True))
        return {"header": {"stamp": stamp, "frame_id": "ft"}, "wrench": {"force": force, "torque": torque}}

    as_json = [(s, json.dumps(as_dict(s, v)).encode()) for s, v in zip(stamps, values, strict=True)]
    path = write_mcap(
        tmp_path / "json.mcap", [("/ft_json", "json", "lab/Wrench", "jsonschema", b"{}", as_json)]
    )
    trial = one(path)
    assert np.array_equal(trial.wrench, values)
    assert np.array_equal(trial["stamp_ns"], stamps)
    assert "time from header stamps" in trial.meta.source.notes[0]

    wrench_class, schema = protobuf_wrench()
    as_protobuf = []
    for s, v in zip(stamps, values, strict=True):
        message = wrench_class(stamp_ns=int(s), frame="ft")
        message.force.x, message.force.y, message.force.z = v[:3]
        message.torque.x, message.torque.y, message.torque.z = v[3:]
        as_protobuf.append((s, message.SerializeToString()))
    broken = [(s, b"\x00\x01\x00\x00garbage") for s in stamps[:5]]
    path = write_mcap(
        tmp_path / "mixed.mcap",
        [
            ("/ft_pb", "protobuf", "lab.Wrench", "protobuf", schema, as_protobuf),
            ("/service", "cdr", "lab/srv/Weird_Event", "ros2msg", b"int32[ x", broken),
        ],
    )
    trial = one(path)
    assert np.array_equal(trial.wrench, values)
    assert "time from log times" in trial.meta.source.notes[0]
    notes = " | ".join(trial.meta.source.notes)
    assert (
        "types that cannot be read (their topics are left out): lab/srv/msg/Weird_Event: TypesysError"
        in notes
    )
    assert "/ft_pb: 50 of 50 messages decoded one by one (protobuf)" in notes
    assert trial.meta.source.topics == {"/ft_pb": "lab.Wrench", "/service": "lab/srv/msg/Weird_Event"}


def test_mcap_with_ros_schemas_written_by_the_mcap_writer(tmp_path):
    from ..bags import ros2_schema, write_mcap

    store = typestore(ros1=False)
    stamps, values = signal(30)
    raw = [(s, store.serialize_cdr(wrench(store, s, v, ros1=False), "geometry_msgs/msg/WrenchStamped"))
           for s, v in zip(stamps, values, strict=True)]  # fmt: skip
    schema = ros2_schema("geometry_msgs/msg/WrenchStamped")
    path = write_mcap(
        tmp_path / "w.mcap", [("/wrench", "cdr", "geometry_msgs/msg/WrenchStamped", "ros2msg", schema, raw)]
    )
    trial = one(path)
    assert np.array_equal(trial.wrench, values)
    assert "decoded one by one" not in " | ".join(trial.meta.source.notes)


def test_pose_relative_to_a_hole_frame_and_a_hole_pose(tmp_path):
    store = typestore(ros1=True)
    t = store.types
    messages, _, _ = push(100)
    transform = t["geometry_msgs/msg/Transform"](
        translation=t["geometry_msgs/msg/Vector3"](0.5, 0.2, 0.01),
        rotation=t["geometry_msgs/msg/Quaternion"](
            0.0, 0.0, float(np.sin(np.pi / 4)), float(np.cos(np.pi / 4))
        ),
    )
    header = t["std_msgs/msg/Header"](
        seq=0, stamp=t["builtin_interfaces/msg/Time"](sec=1, nanosec=0), frame_id="world"
    )
    tf = t["tf2_msgs/msg/TFMessage"](
        transforms=[
            t["geometry_msgs/msg/TransformStamped"](header=header, child_frame_id="hole", transform=transform)
        ]
    )
    messages.append(("/tf", "tf2_msgs/msg/TFMessage", messages[0][2], tf))
    path = write_ros1(tmp_path / "hole.bag", sorted(messages, key=lambda m: m[2]))
    plain = one(path)
    relative = one(path, hole_frame="hole")
    i = 50
    dx, dy = plain["Px"][i] - 0.5, plain["Py"][i] - 0.2
    # the hole is turned 90 degrees: the world's +y is the hole's +x
    assert relative["Px"][i] == pytest.approx(dy)
    assert relative["Py"][i] == pytest.approx(-dx)
    assert relative["Pz"][i] == pytest.approx(plain["Pz"][i] - 0.01)
    assert relative["Az"][i] == pytest.approx(plain["Az"][i] - np.pi / 2)
    assert relative.meta.user["hole_pose"] == pytest.approx([0.5, 0.2, 0.01, np.pi / 2])
    with pytest.raises(OptionsError, match="--hole-frame 'cup' is not a /tf child frame; frames: hole"):
        one(path, hole_frame="cup")

    from ftlog.inputs.read import read_trials

    (same,) = read_trials(path, options={"hole_pose": (0.5, 0.2, 0.01, np.pi / 2)})
    assert np.allclose(same["Px"], relative["Px"], equal_nan=True)
    assert same.meta.user["hole_pose"] == pytest.approx([0.5, 0.2, 0.01, np.pi / 2])


def test_split_mcap_bag_reads_every_file(realdata):
    """wbag_mcap is split over 5 files: every message the metadata counts is read, equal to rosbags."""
    import yaml

    from ftlog.converters.bags.backends.mcapbulk import McapBulkRecording

    folder = realdata / "ros2" / "wbag_mcap"
    info = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    files = [folder / name for name in info["relative_file_paths"]]
    recording = McapBulkRecording(files)
    try:
        for entry in info["topics_with_message_count"]:
            topic = entry["topic_metadata"]["name"]
            messages = recording.messages(topic, "std_msgs/msg/String")
            assert len(messages) == entry["message_count"]
            decode = recording.deserializer("std_msgs/msg/String")
            ours = [decode(messages.raw(i)).data for i in range(len(messages))]
            with AnyReader([folder]) as reader:
                connections = [c for c in reader.connections if c.topic == topic]
                theirs = [
                    reader.deserialize(raw, c.msgtype).data
                    for c, _, raw in reader.messages(connections=connections)
                ]
            assert ours == theirs
    finally:
        recording.close()


def test_mcap_with_ros1_messages(tmp_path):
    from ..bags import write_mcap

    store = typestore(ros1=True)
    stamps, values = signal(40)
    text, _ = store.generate_msgdef("geometry_msgs/msg/WrenchStamped", ros_version=1)
    raw = [(s, store.serialize_ros1(wrench(store, s, v, seq=i), "geometry_msgs/msg/WrenchStamped"))
           for i, (s, v) in enumerate(zip(stamps, values, strict=True))]  # fmt: skip
    path = write_mcap(
        tmp_path / "r1.mcap", [("/ft", "ros1", "geometry_msgs/WrenchStamped", "ros1msg", text.encode(), raw)]
    )
    trial = one(path)
    assert np.array_equal(trial.wrench, values)
    assert trial["cont"].tolist() == list(range(40))
    assert "decoded one by one" not in " | ".join(trial.meta.source.notes)


def test_fewer_messages_than_the_index_says_is_a_warning(tmp_path):
    import yaml

    messages, _, _ = push(50, ros1=False)
    folder = write_ros2(tmp_path / "bag", messages)
    metadata = yaml.safe_load((folder / "metadata.yaml").read_text())
    for entry in metadata["rosbag2_bagfile_information"]["topics_with_message_count"]:
        if entry["topic_metadata"]["name"] == "/ft":
            entry["message_count"] += 7
    (folder / "metadata.yaml").write_text(yaml.safe_dump(metadata))
    trial = one(folder)
    assert len(trial) == 50
    warning = [n for n in trial.meta.source.notes if n.startswith("WARNING")]
    assert warning == [
        (
            "WARNING: the index lists 57 messages on /ft but 50 were read "
            "(a damaged file, or metadata that does not match its storage)"
        )
    ]


def test_units_of_a_custom_message(tmp_path):
    store = typestore(ros1=True)
    stamps, values = signal(20)
    values = values.astype(np.float32).astype(np.float64)
    messages = [("/ft", FT_SENSOR_TYPE, s, ft_sensor(store, v)) for s, v in zip(stamps, values, strict=True)]
    path = write_ros1(tmp_path / "kn.bag", messages)
    trial = one(path, units={"force": "kN", "torque": "Nmm"})
    assert np.allclose(trial.wrench[:, :3], values[:, :3] * 1000)
    assert np.allclose(trial.wrench[:, 3:], values[:, 3:] / 1000)
    assert trial.meta.source.units == {
        "force": "kN (option)",
        "torque": "Nmm (option)",
        "length": "m (assumed: ROS convention)",
    }
    assert one(path).meta.source.units["force"] == "N (assumed: ROS convention)"
    with pytest.raises(OptionsError, match="--units time does not apply to bags"):
        one(path, units={"time": "ms"})

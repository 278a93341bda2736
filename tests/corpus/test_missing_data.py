"""Class 9: what is said when data is missing: pose frames, pauses, .rrd output, failed runs, confidence."""

from __future__ import annotations

import json
from pathlib import Path

from rerun.chunk import RrdReader

from ..bags import signal, typestore, wrench, write_ros1


def _ft_only(path: Path, *, tf: bool = False, pause: bool = False) -> Path:
    store = typestore(ros1=True)
    stamps, values = signal(300)
    if pause:
        stamps[100:] += 3 * 10**9
        stamps[200:] += 4 * 10**9
    kind = "geometry_msgs/msg/WrenchStamped"
    messages = [
        ("/ft", kind, s, wrench(store, s, v, seq=i))
        for i, (s, v) in enumerate(zip(stamps, values, strict=True))
    ]
    if tf:
        tfm = store.types["tf2_msgs/msg/TFMessage"]
        ts = store.types["geometry_msgs/msg/TransformStamped"]
        tr = store.types["geometry_msgs/msg/Transform"]
        v3, q = store.types["geometry_msgs/msg/Vector3"], store.types["geometry_msgs/msg/Quaternion"]
        header = store.types["std_msgs/msg/Header"]
        time = store.types["builtin_interfaces/msg/Time"]
        pose = tr(translation=v3(x=0.1, y=0.0, z=0.0), rotation=q(x=0.0, y=0.0, z=0.0, w=1.0))
        for k, s in enumerate(stamps[::10]):
            stamp = header(seq=k, stamp=time(sec=int(s // 10**9), nanosec=int(s % 10**9)), frame_id="world")
            frames = [ts(header=stamp, child_frame_id=name, transform=pose) for name in ("tool0", "peg_link")]
            messages.append(("/tf", "tf2_msgs/msg/TFMessage", int(s), tfm(transforms=frames)))
    return write_ros1(path, sorted(messages, key=lambda m: m[2]))


def test_no_pose_lists_the_tf_frames_to_take_it_from(tmp_path: Path, cli) -> None:
    run = cli("convert", _ft_only(tmp_path / "tf.bag", tf=True), "-o", tmp_path / "ds")
    assert run.code == 0, run.err
    assert "no pose topic; /tf has the child frames peg_link, tool0: --pose-frame NAME" in run.err


def test_long_pauses_are_said_once_with_the_option(tmp_path: Path, cli) -> None:
    run = cli("convert", _ft_only(tmp_path / "pauses.bag", pause=True), "-o", tmp_path / "ds")
    assert run.code == 0, run.err
    assert run.err.count("pauses 2 times") == 1
    assert "--split-gap" in run.err


def test_convert_to_rrd_prints_the_table_and_notes(tmp_path: Path, cli) -> None:
    run = cli("convert", _ft_only(tmp_path / "pauses.bag", pause=True), "-o", tmp_path / "out.rrd")
    assert run.code == 0, run.err
    assert "ftlog convert ->" in run.out
    assert "pauses 2 times" in run.err
    assert len(RrdReader(tmp_path / "out.rrd").recordings()) == 1
    assert not list(tmp_path.glob(".ftlog-convert-*"))  # its scratch dataset is gone


def test_a_failed_convert_leaves_no_empty_dataset(tmp_path: Path, cli) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    run = cli("convert", bad, "-o", tmp_path / "ds")
    assert run.code == 1
    assert not (tmp_path / "ds").exists()
    missing = cli("convert", bad, "-o", tmp_path / "nowhere" / "x.rrd")
    assert missing.code == 2
    assert "does not exist" in missing.err


def test_info_takes_verbose(tmp_path: Path, cli) -> None:
    path = tmp_path / "extra.csv"
    path.write_text(
        "t,Fx,Fy,Fz,Mx,My,Mz,humidity\n" + "".join(f"{k / 100},1,2,3,4,5,6,40\n" for k in range(50))
    )
    quiet = cli("info", path)
    loud = cli("info", path, "-v")
    assert quiet.code == loud.code == 0
    assert "columns not used: 'humidity'" in loud.out
    assert "columns not used" not in quiet.out


def test_segment_says_low_confidence_without_check(realdata: Path, cli, tmp_path: Path) -> None:
    run = cli("segment", realdata / "ros1" / "Test_metal_1.bag", "--out", tmp_path / "phases.json")
    assert run.code == 0, run.err  # no --check: reported, not failed
    (row,) = json.loads((tmp_path / "phases.json").read_text())
    assert row["confidence"] < 0.5
    assert row["status"] == "low-confidence"
    assert "low-confidence" in run.out
    checked = cli("segment", realdata / "ros1" / "Test_metal_1.bag", "--check")
    assert checked.code == 1
    assert "confidence 0.16 < 0.50" in checked.out  # (0.17 before the copy's one sample was taken)

"""`ftlog record` from emulated sensors on 127.0.0.1: an ATI box over UDP (RDT), a Robotiq TCP stream."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from rerun.chunk import RrdReader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

import ftlog
from ftlog.errors import TrialWarning
from ftlog.live.recorder import TOPIC
from ftlog.sim.synthetic import make_trial
from ftlog.view.viewer import rerun_binary

from .servers import Faults, RdtBox, RobotiqServer, calibration_page

WRENCH = "geometry_msgs/msg/WrenchStamped"


def messages(path: Path) -> list:
    """Return the WrenchStamped messages of an MCAP file, decoded by rosbags (a standard reader)."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    with path.open("rb") as stream:
        reader = make_reader(stream)
        (schema,) = reader.get_summary().schemas.values()
        assert (schema.name, schema.encoding) == (WRENCH, "ros2msg")
        return [store.deserialize_cdr(m.data, WRENCH) for _, _, m in reader.iter_messages()]


def values(messages: list) -> np.ndarray:
    f, t = "force", "torque"
    return np.array([[getattr(getattr(m.wrench, q), a) for q in (f, t) for a in "xyz"] for m in messages])


def test_an_ati_box_recorded_with_its_losses_counted_and_its_faults_said(cli, tmp_path: Path) -> None:
    trial = make_trial(seed=5, duration=3.0)  # 300 samples at 100 Hz, sent at 1 kHz
    faults = Faults(lost={1040, 1041, 1042}, late={1120: 1140}, swapped={1200}, status={1250: 0x80010000})
    box = RdtBox(trial.wrench, rate=1000, faults=faults, first=1000)
    out = tmp_path / "box.mcap"
    try:
        run = cli("record", f"netft://127.0.0.1:{box.port}", "-o", out, "--rate", "100",
                  "--samples", len(trial) - 3, "--report", tmp_path / "report.json")  # fmt: skip
    finally:
        box.close()
    assert run.code == 0, run.err
    assert box.requests == [(0x1234, 2, len(trial) - 3)]  # the 8-byte start request, network order
    report = json.loads((tmp_path / "report.json").read_text())
    said = " ".join(report["lines"])
    assert "lost 3" in said
    assert "late 1" in said
    assert "status 0x80010000" in run.err + run.out
    assert "WARNING" in said
    got = messages(out)
    sent = np.array([k for k in range(len(trial) - 3) if (k + 1000) not in {1040, 1041, 1042, 1120}])
    assert len(got) == len(sent) == report["samples"]
    np.testing.assert_allclose(values(got), trial.wrench[sent], atol=1e-6)  # counts of 1e-6 N
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in got])
    np.testing.assert_allclose(np.diff(stamps)[:30], 1e7)  # 100 Hz by the box's sequence
    assert np.all(np.diff(stamps) > 0)  # the swapped pair put back in order
    (read,) = ftlog.load(out)  # and ftlog reads its own recording as any other MCAP
    np.testing.assert_allclose(read.wrench, trial.wrench[sent], atol=1e-6)


def test_counts_per_unit_from_the_boxs_calibration_page(cli, tmp_path: Path) -> None:
    trial = make_trial(seed=6, duration=1.0)
    # The box counts 1e6 per lbf and 1000 per N·mm, and says so on its page (units as its XML names them).
    box = RdtBox(trial.wrench, rate=500, cpf=1_000_000 / 4.4482216152605, cpt=1000 * 1000)
    with calibration_page(1_000_000, 1000, "lbf", "Nmm") as url:
        run = cli("record", f"netft://127.0.0.1:{box.port}", "-o", tmp_path / "c.mcap", "--calibration", url,
                  "--samples", len(trial))  # fmt: skip
    box.close()
    assert run.code == 0, run.err
    got = values(messages(tmp_path / "c.mcap"))
    np.testing.assert_allclose(got[:, :3], trial.wrench[:, :3], atol=1e-5)
    np.testing.assert_allclose(got[:, 3:], trial.wrench[:, 3:], atol=1e-5)


def test_a_box_that_does_not_answer_is_one_line(cli, tmp_path: Path) -> None:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as quiet:
        quiet.bind(("127.0.0.1", 0))
        run = cli("record", f"netft://127.0.0.1:{quiet.getsockname()[1]}", "-o", tmp_path / "n.mcap",
                  "--timeout", "0.5")  # fmt: skip
    assert run.code == 1
    assert "no RDT record in 0.5 s" in run.err
    assert len(run.err.strip().splitlines()) == 1
    assert not (tmp_path / "n.mcap").exists()  # no half-written output: nothing was recorded


def test_a_robotiq_stream_recorded_and_a_garbled_line_counted(cli, tmp_path: Path) -> None:
    trial = make_trial(seed=7, duration=2.5, contact_time=0.8)
    server = RobotiqServer(trial.wrench, rate=400, garbled={17})
    run = cli("record", f"robotiq://127.0.0.1:{server.port}", "-o", tmp_path / "r.mcap",
              "--rate", "100", "--report", tmp_path / "r.json")  # fmt: skip
    server.close()
    assert run.code == 0, run.err
    report = json.loads((tmp_path / "r.json").read_text())
    assert "malformed 1" in report["lines"][0]
    keep = np.array([k for k in range(len(trial)) if k != 17])
    np.testing.assert_allclose(values(messages(tmp_path / "r.mcap")), trial.wrench[keep], atol=5e-5)
    assert [c["phase"] for c in report["changes"]] == ["transient", "steady"]
    # A standard MCAP: rosbags' own reader and `rerun mcap convert` read every message of it.
    with AnyReader([tmp_path / "r.mcap"]) as reader:
        found = [(c.topic, c.msgtype, c.msgcount) for c in reader.connections]
    assert found == [(TOPIC, WRENCH, len(keep))]
    command = [rerun_binary(), "mcap", "convert", str(tmp_path / "r.mcap"), "-o", str(tmp_path / "r.rrd")]
    converted = subprocess.run(command, capture_output=True, text=True, check=False)
    assert converted.returncode == 0, converted.stderr[-400:]
    summary = RrdReader(tmp_path / "r.rrd").stream().collect().summary()
    assert f"{TOPIC} rows={len(keep)} static=False" in summary


def test_a_recorder_killed_leaves_a_file_read_up_to_its_last_chunk(tmp_path: Path) -> None:
    trial = make_trial(seed=8, duration=4.0)
    box = RdtBox(trial.wrench, rate=500, endless=True)
    out = tmp_path / "killed.mcap"
    env = {**os.environ, "PYTHONPATH": str(Path(ftlog.__file__).parent.parent)}
    command = [sys.executable, "-m", "ftlog", "record", f"netft://127.0.0.1:{box.port}", "-o", str(out),
               "--rate", "500"]  # fmt: skip
    recorder = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while len(box.sent) < 1500 and time.monotonic() < deadline:  # 3 s of samples sent
            time.sleep(0.05)
        os.killpg(recorder.pid, signal.SIGKILL)
        recorder.wait(timeout=30)
        sent = len(box.sent)
    finally:
        box.close()
    assert sent >= 1500
    with pytest.warns(TrialWarning, match="truncated"):
        (read,) = ftlog.load(out)  # no summary, no footer: read up to the last whole chunk
    assert sent - 0.5 * 500 - 100 <= len(read) <= sent  # at most FLUSH_SECONDS (+ the batch) lost
    k = np.arange(len(read)) % len(trial)
    np.testing.assert_allclose(read.wrench, trial.wrench[k], atol=1e-6)
    notes = " ".join(read.meta.source.notes)
    assert "summary" in notes.lower() or "footer" in notes.lower() or "truncat" in notes.lower(), notes


@pytest.mark.parametrize("option", ["--counts-per-force", "--calibration"])
def test_counts_per_unit_go_with_an_ati_box_only(cli, option: str) -> None:
    run = cli("record", "robotiq://127.0.0.1:1", "-o", "x.mcap", option, "5")
    assert run.code == 2
    assert "ATI box" in run.err

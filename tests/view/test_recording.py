"""Rerun recordings: read back what was written (entities, rows, values, timelines, blueprint)."""

import os
import re
import signal
import subprocess
import sys
import time
import urllib.request

import numpy as np
import pytest
from rerun.chunk import RrdReader

import ftlog
from ftlog.sim.synthetic import make_trial
from ftlog.view.entities import trial_application
from ftlog.view.rrdfiles import save_rrd

from ..conftest import SAMPLES
from ..webviewer import free_port


def frame(path, contents="/**"):
    return RrdReader(path).stream().collect().reader(index="time", contents=contents).to_pandas()


def test_trial_with_pose_phases_and_labels(tmp_path):
    trial = make_trial(shape_sides=6, offset=(0.003, 0.0, 0.1), seed=2, duration=2.0)
    phase = np.zeros(len(trial), dtype=np.int8)
    phase[60:90], phase[90:] = 1, 2
    trial = trial.with_columns(phase=phase)
    trial.meta.labels["t1"] = "move left"
    trial.meta.predictions["t1"] = [
        {"time": 0.5, "label": "move right", "confidence": 0.55, "model": "mlp"},
        {"time": 1.504, "label": "move left", "confidence": 0.9, "model": "mlp"},
    ]
    path = save_rrd(trial, tmp_path / "t.rrd")
    reader = RrdReader(path)
    (recording,) = reader.recordings()
    assert (recording.application_id, recording.recording_id) == (
        trial_application(trial.meta.id),
        trial.meta.id,
    )
    assert len(reader.blueprints()) == 1
    df = frame(path, "/ft/**")
    assert len(df) == len(trial)
    assert np.array_equal(df["time"].to_numpy().astype("int64"), np.round(trial["t"] * 1e9).astype("int64"))
    force = np.stack(df["/ft/force:Scalars:scalars"].to_numpy())
    torque = np.stack(df["/ft/torque:Scalars:scalars"].to_numpy())
    assert np.array_equal(force, trial.wrench[:, :3])
    assert np.array_equal(torque, trial.wrench[:, 3:])
    everything = frame(path)
    assert {"time", "sample", "stamp"} <= set(everything.columns)
    expected = [
        "/world/hole:Boxes3D:centers",
        "/world/peg:Transform3D:translation",
        "/world/peg/shape:Mesh3D:vertex_positions",
        "/world/peg/wrench:Arrows3D:vectors",
        "/phase:StateChange:state",
        "/labels/t1:StateChange:state",
        "/meta:TextDocument:text",
    ]
    assert set(expected) <= set(everything.columns)
    states = everything["/phase:StateChange:state"].dropna()
    assert [s[0] for s in states] == ["0", "1", "2"]  # one row per change
    lanes = ["time", "/predictions/t1:StateChange:state", "/confidence/t1:Scalars:scalars"]
    predicted = everything[lanes].dropna()
    lane = [s[0] for s in predicted["/predictions/t1:StateChange:state"]]
    assert lane == ["1: move right (0.55)", "2: move left (0.90)"]  # numbered: two bars, not one
    assert [float(c[0]) for c in predicted["/confidence/t1:Scalars:scalars"]] == [0.55, 0.9]
    assert list(predicted["time"].dt.total_seconds()) == [0.5, 1.51]  # on the first sample at or after
    peg = np.stack([row[0] for row in everything["/world/peg:Transform3D:translation"].dropna()])
    assert np.allclose(peg[:, 0], 0.003)  # stored as float32 by Rerun


def test_a_prediction_at_the_last_sample_spans_its_window_and_a_weak_one_says_so(tmp_path):
    """The README's defaults predict at the trial's last sample: the bar starts at the window's start."""
    trial = make_trial(seed=3, duration=2.0)
    end = float(trial["t"][-1])
    trial.meta.predictions["t2"] = [{"start": 0.25, "time": end, "label": "rotate left", "confidence": 0.4}]
    everything = frame(save_rrd(trial, tmp_path / "p.rrd"))
    bar = everything[["time", "/predictions/t2:StateChange:state"]].dropna()
    assert list(bar["time"].dt.total_seconds()) == [0.25]
    assert bar["/predictions/t2:StateChange:state"].iloc[0][0] == "rotate left (0.40), low confidence"
    steps = everything[["time", "/confidence/t2:Scalars:scalars"]].dropna()
    assert list(steps["time"].dt.total_seconds()) == [0.25, end]  # the confidence over the same span


def test_phases_of_a_low_confidence_segmentation_are_pale_and_say_so(tmp_path):
    trial = make_trial(seed=4, duration=2.0)
    phase = np.zeros(len(trial), dtype=np.int8)
    phase[100:] = 2
    trial = trial.with_columns(phase=phase)
    trial.meta.user["segmentation"] = {"method": "threshold", "status": "low-confidence", "confidence": 0.17}
    everything = frame(save_rrd(trial, tmp_path / "low.rrd"))
    labels = everything["/phase:StateConfiguration:labels"].dropna().iloc[0]
    assert list(labels) == [f"{name}? (confidence 0.17)" for name in ("non-contact", "transient", "steady")]
    text = everything["/meta:TextDocument:text"].dropna().iloc[0][0]
    assert "confidence 0.17 (low: the phase boundaries are a guess)" in text


def test_what_a_trial_lacks_is_left_out(tmp_path):
    trial = make_trial(seed=1, duration=1.0)
    columns = {k: v for k, v in trial.to_dict().items() if k not in ("Px", "Py", "Pz", "Az")}
    bare = type(trial)(columns, trial.meta)
    df = frame(save_rrd(bare, tmp_path / "bare.rrd"))
    assert not [c for c in df.columns if c.startswith(("/world", "/phase", "/labels"))]
    assert "/ft/force:Scalars:scalars" in df.columns


def test_convert_to_rrd_and_view_save(cli, tmp_path):
    bag = SAMPLES / "sim" / "sim-n4-x+3.0-y+0.0-a+0-s0.bag"
    run = cli("convert", bag, "-o", tmp_path / "one.rrd")
    assert run.code == 0, run.err
    assert len(frame(tmp_path / "one.rrd", "/ft/**")) == 400
    run = cli("convert", SAMPLES / "paper", "-o", tmp_path / "ds", "--rrd", tmp_path / "rrd")
    assert run.code == 0, run.err
    written = sorted((tmp_path / "rrd").glob("*.rrd"))
    assert [RrdReader(p).recordings()[0].recording_id for p in written] == [p.stem for p in written]
    assert [len(frame(p, "/ft/**")) for p in written] == [800] * 5
    run = cli("view", bag, "--save", tmp_path / "view.rrd")
    assert run.code == 0, run.err
    assert RrdReader(tmp_path / "view.rrd").recordings()[0].recording_id == "sim-n4-x+3.0-y+0.0-a+0-s0"
    run = cli("convert", SAMPLES / "paper", "-o", tmp_path / "many.rrd")
    assert run.code == 0, run.err
    ids = sorted(r.recording_id for r in RrdReader(tmp_path / "many.rrd").recordings())
    assert ids == sorted(p.stem for p in (SAMPLES / "paper").glob("*.csv"))
    assert cli("view", bag, "--blueprint", "nope", "--save", tmp_path / "x.rrd").code == 2


def test_view_serves_the_web_viewer_on_loopback(tmp_path):
    port = free_port()  # and the next one free too: the viewer serves its data there
    bag = SAMPLES / "sim" / "sim-n4-x+3.0-y+0.0-a+0-s0.bag"
    command = [sys.executable, "-m", "ftlog", "view", str(bag), "--web", "--port", str(port)]
    process = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        deadline = time.monotonic() + 120  # a bound for a loaded machine, not a speed check
        while time.monotonic() < deadline:
            if process.poll() is not None:  # it ended (a port taken meanwhile?): say why, at once
                pytest.fail(f"ftlog view ended with {process.returncode}: {process.stderr.read()}")
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=2) as page:
                    assert page.status == 200
                    assert b"rerun" in page.read().lower()
                    break
            except OSError:
                time.sleep(0.5)
        else:
            pytest.fail("the web viewer never answered")
    finally:
        os.killpg(process.pid, signal.SIGTERM)  # the viewer server runs in a child of ftlog
        out, _ = process.communicate(timeout=20)
    assert f"http://127.0.0.1:{port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{port + 1}%2Fproxy" in out


def test_log_trial_into_a_recording_of_ones_own(tmp_path):
    import rerun as rr

    import ftlog

    trial = make_trial(seed=5, duration=1.0)
    rec = rr.RecordingStream("my_notebook", recording_id="mine")
    rec.save(tmp_path / "mine.rrd")
    assert ftlog.log_trial(trial, rec) is rec
    rec.disconnect()
    (entry,) = RrdReader(tmp_path / "mine.rrd").recordings()
    assert entry.application_id == "my_notebook"
    assert len(frame(tmp_path / "mine.rrd", "/ft/**")) == len(trial)


def test_dataset_overview(cli, tmp_path):
    run = cli("view", SAMPLES, "--blueprint", "overview", "--save", tmp_path / "overview.rrd")
    assert run.code == 0, run.err
    reader = RrdReader(tmp_path / "overview.rrd")
    (recording,) = reader.recordings()
    assert recording.recording_id == "overview"
    assert len(reader.blueprints()) == 1
    df = frame(tmp_path / "overview.rrd")
    square = [c for c in df.columns if c.startswith("/overview/n4/Fx/") and c.endswith(":Scalars:scalars")]
    assert len(square) == 3  # the square pegs of the samples: two CSVs and the ROS 1 bag
    static = RrdReader(tmp_path / "overview.rrd").stream().collect().reader(index=None).to_pandas()
    dots_of = "/trials:Points2D:positions"
    maps = [c for c in static.columns if c.startswith("/offsets/") and c.endswith(dots_of)]
    assert sum(len(static[c].dropna().iloc[0]) for c in maps) == 8  # every known offset, shape by shape
    assert "/offsets/n4/trials:Points2D:positions" in maps  # one map per shape
    # A curve has the colour of its trial's point on the map: the T1 label's.
    (dots,) = static["/offsets/n4/trials:Points2D:colors"].dropna()
    (names,) = static["/offsets/n4/trials:Points2D:labels"].dropna()
    styled = [c for c in static.columns if c.endswith(":SeriesLines:colors")]
    curves = {c.split(":")[0].replace("\\", ""): c for c in styled}
    for trial_id, color in zip(names, dots, strict=True):
        (curve,) = static[curves[f"/overview/n4/Fx/{trial_id}"]].dropna()
        assert int(curve[0]) >> 8 == int(color) >> 8  # the same RGB (a curve is see-through: its alpha less)


def test_layouts_saved_as_blueprint_files(cli, tmp_path):
    run = cli("view", SAMPLES / "paper", "--save-blueprint", tmp_path / "trial.rbl")
    assert run.code == 0, run.err
    run = cli("view", SAMPLES, "--blueprint", "overview", "--save-blueprint", tmp_path / "overview.rbl")
    assert run.code == 0, run.err
    trial_apps = sorted(trial_application(p.stem) for p in (SAMPLES / "paper").glob("*.csv"))
    for name, applications in (("trial.rbl", trial_apps), ("overview.rbl", ["ftlog overview"])):
        reader = RrdReader(tmp_path / name)
        assert reader.recordings() == []
        # the applications whose recordings they lay out: each trial's own, the overview's
        assert sorted(b.application_id for b in reader.blueprints()) == applications


def test_export_to_rrd(cli, tmp_path):
    run = cli("export", SAMPLES / "paper", "--to", "rrd", "-o", tmp_path / "rrd")
    assert run.code == 0, run.err
    written = sorted((tmp_path / "rrd").glob("*.rrd"))
    assert len(written) == 5
    assert [len(frame(p, "/ft/**")) for p in written] == [800] * 5


def _views(container):
    for item in getattr(container, "contents", []):
        if hasattr(item, "contents") and not hasattr(item, "origin"):
            yield from _views(item)
        else:
            yield item


def test_a_tracked_pose_is_named_as_such_and_framed_on_its_path(realdata):
    """A real recording's pose is no peg over a hole: the 3D view says what it draws, framed on the path."""
    from ftlog.blueprints import trial_blueprint

    (real,) = ftlog.load(realdata / "ros1" / "Test_metal_1.bag")
    (view,) = [v for v in _views(trial_blueprint(real).root_container) if "3D" in type(v).__name__]
    assert view.name.startswith("Tracked pose")
    assert "EyeControls3D" in view.properties  # a camera on the path, not the default on the world's origin
    simulated = make_trial(seed=1, duration=1.0)
    (sim_view,) = [v for v in _views(trial_blueprint(simulated).root_container) if "3D" in type(v).__name__]
    assert sim_view.name == "Peg and hole"


def test_the_plots_legends_sit_in_room_kept_free_of_the_curves():
    """The legend in a corner covered the curves (a trial pushes from 0 to -30 N: every corner has data).

    Each F/T plot opens with room above its data, and its legend sits top-left in it.
    """
    import rerun.blueprint as rrb

    from ftlog.blueprints import trial_blueprint

    trial = make_trial(seed=2, duration=2.0)
    plots = {
        v.name: v for v in _views(trial_blueprint(trial).root_container) if "TimeSeries" in type(v).__name__
    }
    for name, channels in (("Force (N)", ("Fx", "Fy", "Fz")), ("Torque (N·m)", ("Mx", "My", "Mz"))):
        values = np.concatenate([np.asarray(trial[c]) for c in channels])
        low, high = float(values.min()), float(values.max())
        ((bottom, top),) = plots[name].properties["ScalarAxis"].range.as_arrow_array().to_pylist()
        assert bottom <= low
        assert top - high >= 0.25 * (top - bottom)  # the legend's three rows fit above the curves
        corner = plots[name].properties["PlotLegend"].corner.as_arrow_array().to_pylist()
        assert corner == [rrb.Corner2D.LeftTop.value]
    assert (
        "ScalarAxis"
        not in next(  # the layout for no trial in particular keeps Rerun's own range
            v for v in _views(trial_blueprint(None).root_container) if v.name == "Force (N)"
        ).properties
    )


def test_the_replay_plots_say_their_colours_instead_of_a_legend_over_the_curves():
    """Six names a plot made a legend as tall as half the plot, over the push; the titles say them."""
    from ftlog.blueprints import sim_blueprint

    plots = [v for v in _views(sim_blueprint().root_container) if "TimeSeries" in type(v).__name__]
    assert len(plots) == 3
    for view in plots:
        assert view.properties["PlotLegend"].visible.as_arrow_array().to_pylist() == [False]
        assert "green" in view.name  # the colour of y
        assert "dark" in view.name  # the simulated series


def test_a_file_of_several_recordings_keeps_their_order_and_verifies(tmp_path):
    """The recordings of one .rrd are in the order given (the viewer opens on the last), and the
    file passes `rerun rrd verify`; `rerun rrd merge` had put the recordings (not their layouts)
    in the order of its own hash."""
    from ftlog.view.rrdfiles import save_rrds
    from ftlog.view.viewer import rerun_binary

    ids = [f"trial-{k}" for k in (3, 1, 4, 0, 2)]
    trials = [make_trial(seed=k, duration=1.0, trial_id=i) for k, i in enumerate(ids)]
    path = save_rrds(trials, tmp_path / "five.rrd")
    assert sorted(r.recording_id for r in RrdReader(path).recordings()) == sorted(ids)
    printed = subprocess.run([rerun_binary(), "rrd", "print", str(path)], capture_output=True, text=True,
                             check=True).stdout  # fmt: skip
    found = re.findall(r'StoreId\(\s*Recording,\s*"ftlog:(trial-\d)"', printed)
    assert list(dict.fromkeys(found)) == ids  # the recordings, in file order
    verified = subprocess.run([rerun_binary(), "rrd", "verify", str(path)], capture_output=True, text=True,
                              check=False)  # fmt: skip
    assert verified.returncode == 0, verified.stderr[-500:]


def test_a_part_that_cannot_be_joined_fails_in_one_line_and_writes_nothing(tmp_path):
    """A part `rerun rrd filter` cannot decode fails the join in one line that says what it met
    (Rerun's ERROR line, without its terminal colours), not a file of the recordings before it."""
    from ftlog.errors import OptionsError
    from ftlog.view.rrdfiles import merge_rrds

    good = save_rrd(make_trial(seed=1, duration=1.0, trial_id="good"), tmp_path / "good.rrd")
    bad = tmp_path / "bad.rrd"
    bad.write_bytes(b"# a README, not a recording\n" * 100)
    out = tmp_path / "joined.rrd"
    with pytest.raises(OptionsError, match=r"joining the recordings\) failed: .*\S") as raised:
        merge_rrds([good, bad], out)
    assert "\n" not in str(raised.value)
    assert "\x1b" not in str(raised.value)
    assert "RRF2" in str(raised.value) or "RRD" in str(raised.value)  # what it found: not an RRD header
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.rrd", "good.rrd"]


def test_writing_many_recordings_leaves_no_thread_or_layout_behind(tmp_path):
    """Rerun's own default layout (`save(default_blueprint=…)`, `send_blueprint`) makes a stream
    its memory sink holds forever: two threads and about 1 MB per recording written, so 2 000
    trials to one .rrd had left 4 000 threads. Each layout's stream ends with its recording."""
    from pathlib import Path

    from ftlog.core.parts import Parts
    from ftlog.view.rrdfiles import save_rrd_parts

    def names():
        return sorted(task.joinpath("comm").read_text().strip() for task in Path("/proc/self/task").iterdir())

    def threads():
        return len(names())

    trial = make_trial(seed=3, duration=1.0)
    save_rrd(trial, tmp_path / "warm.rrd")  # Rerun's own threads, started once
    before = threads()
    for k in range(6):
        path = save_rrd(trial, tmp_path / f"t{k}.rrd")
    parts = Parts(iter([trial.rows(0, 50), trial.rows(50, len(trial))]))
    save_rrd_parts(parts, tmp_path, lambda _meta: "parts.rrd")
    assert threads() - before <= 1, names()
    for written in (path, tmp_path / "parts.rrd"):  # each with its recording and its layout
        reader = RrdReader(written)
        assert [r.recording_id for r in reader.recordings()] == [trial.meta.id]
        assert len(reader.blueprints()) == 1


def test_a_pool_forked_from_a_process_with_a_recording_writes_every_trial(tmp_path):
    """Workers forked from a process that has a recording of its own (a notebook, a script) must
    not flush the parent's: Rerun refuses ("Fork detected during flush") and each trial failed."""
    script = f"""
import sys
import rerun as rr
rec = rr.RecordingStream("parent", recording_id="parent")
rec.save({str(tmp_path / "parent.rrd")!r})
rec.log("/x", rr.Scalars([1.0]))
from ftlog.cli import run
sys.argv = ["ftlog", "convert", {str(SAMPLES / "paper")!r}, "-o", {str(tmp_path / "x.rrd")!r},
            "-q", "-j", "2"]
sys.exit(run())
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr[-800:]
    written = [r.recording_id for r in RrdReader(tmp_path / "x.rrd").recordings()]
    assert len(set(written)) == len(written) == len(list((SAMPLES / "paper").glob("*.csv")))
    assert "parent" not in written  # the parent's recording stayed its own

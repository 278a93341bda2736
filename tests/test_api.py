"""The Python API as a notebook user expects it: active recordings, str paths, deep copies, public names."""

from __future__ import annotations

import importlib
from pathlib import Path

import numpy as np
import rerun as rr
from rerun.chunk import RrdReader

import ftlog
from ftlog.export.writers import export
from ftlog.sim.synthetic import make_trial

from .conftest import SAMPLES


def test_log_trial_uses_the_active_recording_and_sends_the_layout(tmp_path: Path) -> None:
    trial = make_trial(seed=1, duration=1.0)
    path = tmp_path / "active.rrd"
    rec = rr.RecordingStream("notebook", recording_id="mine")
    rec.save(str(path))
    with rec:  # the active recording of this thread, as rr.init makes it
        used = ftlog.log_trial(trial)
    rec.disconnect()
    assert used.get_recording_id() == "mine"
    reader = RrdReader(path)
    (recording,) = reader.recordings()
    assert recording.recording_id == "mine"
    assert len(reader.blueprints()) == 1  # the trial layout was sent with the data
    frame = reader.stream().collect().reader(index="time", contents="/ft/force").to_pandas()
    assert len(frame) == len(trial)


def test_paths_may_be_str_everywhere(tmp_path: Path) -> None:
    trial = make_trial(seed=2, duration=0.5)
    assert Path(ftlog.save_rrd(trial, str(tmp_path / "t.rrd"))).is_file()
    ftlog.save([trial], str(tmp_path / "ds"))
    (back,) = ftlog.load(str(tmp_path / "ds"))
    assert np.array_equal(back.wrench, trial.wrench)
    (written,) = export([trial], str(tmp_path / "bags"), "rosbag1")  # type: ignore[arg-type]
    assert written.is_file()
    report = ftlog.convert([str(written)], str(tmp_path / "ds2"))
    assert report.ok
    assert ftlog.Dataset(str(tmp_path / "ds2")).ids() == ["synthetic-n4-s2"]


def test_load_reads_a_folder_as_convert_does() -> None:
    trials = ftlog.load(SAMPLES / "paper")  # wrench files with their sidecars, a folder of inputs
    assert len(trials) == 5
    assert {t.meta.shape_sides for t in trials} == {3, 4, 6, 200}


def test_metadata_copies_are_deep() -> None:
    trial = make_trial(seed=3, duration=0.5)
    copy = trial.meta.replaced(id="other")
    copy.labels["t1"] = "move up"
    copy.user["x"] = [1]
    copy.source.notes.append("changed")
    assert "t1" not in trial.meta.labels
    assert "x" not in trial.meta.user
    assert "changed" not in trial.meta.source.notes


def test_every_public_name_is_in_all_and_resolves() -> None:
    for name in ftlog.__all__:
        assert getattr(ftlog, name) is not None, name
    for name in ("log_trial", "save_rrd", "load", "save", "convert", "Dataset", "Trial"):
        assert name in ftlog.__all__
    for module in (
        "ftlog.inputs.read",
        "ftlog.converters.options",
        "ftlog.view.trial",
        "ftlog.view.compare",
        "ftlog.view.viewer",
    ):
        loaded = importlib.import_module(module)
        for name in loaded.__all__:
            assert hasattr(loaded, name), f"{module}.{name}"

"""The paper's loop, live: each push's prediction as soon as its feature window has landed, as offline."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import ftlog
from ftlog.analysis.classify import predict, save_model, train
from ftlog.analysis.features import FeatureParams
from ftlog.analysis.labels import label_trial
from ftlog.core.schema import TIME
from ftlog.live.samples import Batch, Tally
from ftlog.live.session import run
from ftlog.sim.synthetic import make_trial

from .servers import RdtBox

OFFSETS = [(dx, dy, 0.0) for dx in (-0.003, 0.0, 0.003) for dy in (-0.003, 0.0, 0.003)]


@pytest.fixture(scope="module")
def model_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    trials = [label_trial(make_trial(offset=o, seed=k, duration=4.0, contact_time=0.8))
              for k, o in enumerate(OFFSETS * 2)]  # fmt: skip
    model = train(trials, task="t1", model="lda", params=FeatureParams(d=10, l=100, u=299))
    return save_model(model, tmp_path_factory.mktemp("model") / "t1.skops")


def test_a_push_recorded_live_is_predicted_as_offline(cli, tmp_path: Path, model_file: Path) -> None:
    trial = make_trial(offset=(0.003, 0.0, 0.0), seed=40, duration=4.0, contact_time=0.8)
    box = RdtBox(trial.wrench, rate=1000)
    out = tmp_path / "push.mcap"
    try:
        run = cli("record", f"netft://127.0.0.1:{box.port}", "-o", out, "--rate", "100",
                  "--samples", len(trial),
                  "--model", model_file, "--report", tmp_path / "r.json")  # fmt: skip
    finally:
        box.close()
    assert run.code == 0, run.err
    report = json.loads((tmp_path / "r.json").read_text())
    (made,) = report["predictions"]
    (recorded,) = ftlog.load(out)
    (offline,) = predict(ftlog.analysis.classify.load_model(model_file), [recorded])
    (expected,) = offline.meta.predictions["t1"]
    assert made["label"] == expected["label"]
    assert made["confidence"] == pytest.approx(expected["confidence"], abs=1e-9)
    assert (made["start"], made["time"]) == pytest.approx((expected["start"], expected["time"]))
    assert made["decided"] - made["time"] <= 0.1  # said within a look (20 ms, more when looks cost more)
    assert f"t1: {made['label']}" in run.out


class Backlog:
    """A source whose samples all land at once, as after a stall: one batch of the whole push."""

    name = "backlog"

    def __init__(self, trial: ftlog.Trial) -> None:
        self.tally = Tally(read=len(trial))
        self.trial = trial

    def batches(self) -> list[Batch]:
        stamp = np.round(self.trial[TIME] * 1e9).astype(np.int64)
        return [Batch(stamp=stamp, wrench=self.trial.wrench, landed=0.0)]

    def stop(self) -> None:
        pass


def test_a_prediction_in_a_backlog_is_said_where_its_window_ends(model_file: Path) -> None:
    trial = make_trial(offset=(0.003, 0.0, 0.0), seed=40, duration=4.0, contact_time=0.8)
    report = run(Backlog(trial), model=ftlog.analysis.classify.load_model(model_file))
    (made,) = report.predictions
    # Looked at every 20 ms of the backlog, as it would have been live: not at its end (4 s).
    assert 0.0 <= made.decided - made.time <= 0.03
    assert [c.name for c in report.changes][:2] == ["transient", "steady"]  # the push's onset and settling
    assert all(c.latency < 1.0 for c in report.changes)


def test_a_model_of_another_rate_says_so_and_predicts_nothing(cli, tmp_path: Path, model_file: Path) -> None:
    trial = make_trial(seed=41, duration=4.0, contact_time=0.5)  # at 1 kHz: its window is in at 0.3 s
    box = RdtBox(trial.wrench, rate=1000)
    try:
        run = cli("record", f"netft://127.0.0.1:{box.port}", "-o", tmp_path / "fast.mcap", "--rate", "1000",
                  "--samples", len(trial), "--model", model_file,
                  "--report", tmp_path / "r.json")  # fmt: skip
    finally:
        box.close()
    assert run.code == 0, run.err
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["predictions"] == []
    assert any("WARNING: no predictions" in line and "100 Hz" in line for line in report["lines"])


def test_a_push_too_short_for_its_window_says_so(cli, tmp_path: Path, model_file: Path) -> None:
    trial = make_trial(seed=42, duration=2.5, contact_time=0.5)  # 250 samples; the window ends at 299
    box = RdtBox(trial.wrench, rate=1000)
    try:
        run = cli("record", f"netft://127.0.0.1:{box.port}", "-o", tmp_path / "short.mcap", "--rate", "100",
                  "--samples", len(trial), "--model", model_file)  # fmt: skip
    finally:
        box.close()
    assert run.code == 0, run.err
    assert "no t1 prediction for the last push: it ended before samples 100..299" in run.out

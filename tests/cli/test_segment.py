"""`ftlog segment`: tables, written trials, the --check / --baseline / --junit gate, errors."""

from __future__ import annotations

import json
from xml.etree import ElementTree as ET

import numpy as np
import pandas as pd
import pytest

from ftlog.analysis.gate import write_table
from ftlog.store.dataset import Dataset

from ..conftest import SAMPLES


def test_segments_the_samples_and_writes_every_table(cli, tmp_path):
    run = cli("segment", SAMPLES, "--check", "--out", tmp_path / "phases.csv", "-j", "2")
    assert run.code == 0, run.err
    assert "10 trials: 10 ok; 0 with problems" in run.out
    csv = pd.read_csv(tmp_path / "phases.csv")
    assert len(csv) == 10
    assert list(csv["trial"]) == sorted(csv["trial"])  # input order: the walk's sorted order
    assert (csv["contact"] < csv["settled"]).all()
    for suffix in (".json", ".parquet"):
        assert cli("segment", SAMPLES / "paper", "--out", tmp_path / f"phases{suffix}").code == 0
    assert len(json.loads((tmp_path / "phases.json").read_text())) == 5
    assert len(pd.read_parquet(tmp_path / "phases.parquet")) == 5
    assert cli("segment", SAMPLES / "paper", "--out", tmp_path / "phases.txt").code == 2


def test_writes_segmented_trials_aligned_and_as_recordings(cli, tmp_path):
    paper = SAMPLES / "paper"
    run = cli("segment", paper, "--dataset", tmp_path / "ds", "--align", "--rrd", tmp_path / "rrd")
    assert run.code == 0, run.err
    trials = list(Dataset(tmp_path / "ds"))
    assert len(trials) == 5
    for trial in trials:
        assert trial.meta.phase_boundaries["contact"] == 0.0
        onset = int(np.flatnonzero(trial["phase"] > 0)[0])
        assert trial["t"][onset] == pytest.approx(0.0)
        assert trial.meta.user["segmentation"]["method"] == "threshold"
    assert len(list((tmp_path / "rrd").glob("*.rrd"))) == 5


def test_baseline_drift_fails_and_junit_lists_every_trial(cli, tmp_path):
    assert cli("segment", SAMPLES / "paper", "--out", tmp_path / "base.csv").code == 0
    paper = SAMPLES / "paper"
    run = cli("segment", paper, "--baseline", tmp_path / "base.csv", "--junit", tmp_path / "ok.xml")
    assert run.code == 0, run.out
    base = pd.read_csv(tmp_path / "base.csv")
    base.loc[0, "contact"] += 0.05  # a boundary moved by 50 ms
    base = base.drop(index=4)  # and one trial the baseline does not know
    write_table(base.to_dict("records"), tmp_path / "drifted.csv")
    run = cli("segment", SAMPLES / "paper", "--baseline", tmp_path / "drifted.csv", "--tolerance", "20ms",
              "--junit", tmp_path / "report.xml")  # fmt: skip
    assert run.code == 1
    assert "contact drifted -0.050 s" in run.out
    assert "1 trials not in the baseline" in run.out
    suite = ET.parse(tmp_path / "report.xml").getroot().find("testsuite")  # noqa: S314 - our own file
    assert suite is not None
    assert suite.get("tests") == "5"
    assert suite.get("failures") == "1"
    (failure,) = suite.iter("failure")
    assert "drifted" in failure.get("message", "")
    assert cli("segment", paper, "--baseline", tmp_path / "drifted.csv", "--tolerance", "60ms").code == 0
    # A trial of the baseline that is gone fails the gate.
    run = cli("segment", SAMPLES / "paper" / "peg3_x+0.0_y+6.0_a-5.csv", "--baseline", tmp_path / "base.csv")
    assert run.code == 1
    assert "in the baseline but not among the inputs" in run.err


def test_check_fails_trials_without_contact(cli, tmp_path):
    from ftlog.export.writers import write_csv
    from ftlog.sim.synthetic import make_trial

    idle = make_trial(duration=3.0, contact_time=5.0, seed=2)  # the push never comes
    write_csv(idle, tmp_path / "idle.csv")
    assert cli("segment", tmp_path / "idle.csv").code == 0  # reported, not a failure
    run = cli("segment", tmp_path / "idle.csv", "--check", "--junit", tmp_path / "r.xml")
    assert run.code == 1
    assert "status no-contact" in run.out


def test_bad_options_and_inputs_are_one_line_errors(cli, tmp_path):
    run = cli("segment", SAMPLES / "paper", "--param", "k_onn=3")
    assert run.code == 2
    assert "threshold takes no parameter 'k_onn'" in run.err
    assert cli("segment", SAMPLES / "paper", "--param", "k_on=abc").code == 2
    assert cli("segment", SAMPLES / "paper", "--tolerance", "abc").code == 2
    (tmp_path / "broken.csv").write_text("a,b\n1,2\n")
    run = cli("segment", tmp_path / "broken.csv", "--out", tmp_path / "p.csv")
    assert run.code == 1
    assert run.err.count("\n") == 1
    assert "broken.csv" in run.err
    assert not (tmp_path / "p.csv").read_text().strip().splitlines()[1:]  # header only: nothing segmented


def test_the_real_recordings_segment(cli, realdata, tmp_path):
    run = cli("segment", realdata / "ros1" / "Test_metal_1.bag", realdata / "ros1" / "Test_st_1.bag",
              "--method", "ruptures", "--out", tmp_path / "real.json")  # fmt: skip
    assert run.code == 0, run.err
    rows = json.loads((tmp_path / "real.json").read_text())
    assert [r["trial"] for r in rows] == ["Test_metal_1", "Test_st_1"]
    assert all(r["contact"] is not None for r in rows)


def _biased_lab(folder, bias=10.0):
    """Three pushes from an untared sensor (+bias N on Fz), onsets at 1.0, 1.5 and 2.0 s."""
    folder.mkdir()
    rng = np.random.default_rng(4)
    for k, onset in enumerate((100, 150, 200)):
        fz = np.zeros(600)
        fz[onset : onset + 60] = np.linspace(0, -30, 60)
        fz[onset + 60 :] = -30
        fz += bias + rng.normal(0, 0.3, 600)
        rows = "".join(f"{i / 100},{rng.normal(0, 0.3)},0.1,{v},0,0,0\n" for i, v in enumerate(fz))
        (folder / f"push{k}.csv").write_text("t,Fx,Fy,Fz,Mx,My,Mz\n" + rows)
    return folder


def test_an_untared_sensor_is_tared_by_default_and_said(cli, tmp_path):
    lab = _biased_lab(tmp_path / "lab")
    run = cli("segment", lab, "--out", tmp_path / "phases.csv", "--dataset", tmp_path / "ds", "--check")
    assert run.code == 0, run.out + run.err
    table = pd.read_csv(tmp_path / "phases.csv")
    assert list(table["status"]) == ["ok"] * 3
    assert np.allclose(table["contact"], [1.0, 1.5, 2.0], atol=0.03)
    assert np.allclose(table["tare"], 10.0, atol=0.3)
    assert "3 trials tared" in run.out
    assert "tare N" in run.out
    stored = Dataset(tmp_path / "ds")["push0"]
    assert abs(float(np.mean(stored["Fz"][:80]))) < 0.3  # written with the bias subtracted
    off = cli("segment", lab, "--tare", "off", "--out", tmp_path / "off.csv", "--check")
    assert off.code == 1  # contact at the start, at low confidence: what --check fails
    kept = pd.read_csv(tmp_path / "off.csv")
    assert list(kept["status"]) == ["contact-at-start"] * 3
    assert (kept["confidence"] < 1.0).all()
    assert kept["tare"].isna().all()
    on = cli("segment", lab, "--tare", "--out", tmp_path / "on.csv")  # --tare alone: on
    assert on.code == 0, on.err
    assert np.allclose(pd.read_csv(tmp_path / "on.csv")["contact"], table["contact"])

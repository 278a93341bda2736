"""The CSV converter on other people's recordings in ../shared/data/csv (never copied here)."""

import numpy as np
import pytest

from ftlog.batch.conversion import convert
from ftlog.converters import read
from ftlog.errors import FormatError
from ftlog.store.dataset import Dataset


def test_sarafun_lab_recording(realdata):
    (trial,) = read(realdata / "csv" / "sarafun_Trial_3.csv")
    assert len(trial) == 7606
    assert trial.meta.sample_rate == 1000.0  # from the prose line 'Freq 1000 -->'
    assert trial["t"][-1] == pytest.approx(7.605)
    assert trial.meta.source.units == {
        "force": "N (header)",
        "torque": "N m (header)",
        "length": "m (header)",
        "angle": "radian (header)",
    }
    assert trial["Fx"][0] == 0.008
    assert trial["Px"][0] == -0.016291  # objectRightX(m) of the first row
    assert trial["Az"][0] == 0.00076324  # the yaw column
    assert any("'objectRight' chosen" in n for n in trial.meta.source.notes)
    (left,) = read(realdata / "csv" / "sarafun_Trial_3.csv", group="objectLeft")
    assert left["Px"][0] == -0.24315
    assert trial.meta.counts.balanced()


def test_ais2202_wrench_with_its_orientation_file(realdata):
    folder = realdata / "csv" / "ais2202"
    (trial,) = read(folder / "1-baseline_wrench.csv", pose_file=folder / "1-baseline_orientations.csv")
    assert len(trial) == 4375 + 1
    assert trial["stamp_ns"][0] == 1708857503929545 * 1000  # epoch µs, exactly
    assert "epoch microseconds (guessed from magnitude" in trial.meta.source.notes[0]
    assert 690 < trial.meta.sample_rate < 705
    assert trial["Fz"][0] == 10.1437
    # r11 ~ 0, r21 ~ -3.6e-6 in the first rows: yaw = atan2(r21, r11) ~ -pi/2
    assert trial["Az"][0] == pytest.approx(-np.pi / 2, abs=0.05)
    assert trial.meta.counts.read == {"1-baseline_wrench.csv": 4376, "1-baseline_orientations.csv": 627}
    assert trial.meta.counts.balanced()


def test_ais2202_orientation_alone_says_what_to_pass(realdata):
    with pytest.raises(
        FormatError, match=r"no force/torque columns found; it has pose columns .* --pose-file"
    ):
        list(read(realdata / "csv" / "ais2202" / "1-baseline_orientations.csv"))


def test_uci_blocks_need_columns_and_rate(realdata):
    path = realdata / "csv" / "uci" / "lp1.data"
    with pytest.raises(FormatError, match=r"no header row \(6 numeric columns\); name its 6 columns with"):
        list(read(path))
    trials = list(read(path, columns=["Fx", "Fy", "Fz", "Mx", "My", "Mz"], rate=1 / 0.021))
    labels = [line.strip() for line in path.read_text().splitlines() if line.strip()[:1].isalpha()]
    assert len(trials) == len(labels) == 88
    assert [t.meta.labels["class"] for t in trials] == labels
    assert all(len(t) == 15 for t in trials)
    assert trials[0]["Fz"][0] == 63.0
    assert all(t.meta.counts.balanced() for t in trials)


def test_folder_walk_pairs_pose_files_and_reports_the_rest(realdata, tmp_path):
    report = convert([realdata / "csv"], tmp_path / "ds", jobs=2)
    converted = {r.path.split("/")[-1] for r in report.results if r.ok}
    failed = {r.path.split("/")[-1]: r.error for r in report.failed}
    assert converted == {"1-baseline_wrench.csv", "3-vibrations-contact_wrench.csv", "sarafun_Trial_3.csv"}
    # A headerless F/T table is a recording that needs its column names: it fails, with the hint.
    assert list(failed) == ["lp1.data"]
    assert "--columns Fx,Fy,Fz,Mx,My,Mz" in failed["lp1.data"]
    skipped = {s.split(" (")[0].split("/")[-1]: s for s in report.skipped}
    assert sorted(skipped) == ["robotFailureInformation.txt"]  # prose: passed over, and said
    ds = Dataset(tmp_path / "ds")
    assert len(ds) == 3
    assert ds["1-baseline_wrench"].has_pose
    # The hint, followed for that file, adds it; its rate given to the whole folder is a WARNING on
    # the file that states its own, and --columns leaves the files with a header row alone.
    options = {"columns": ["Fx", "Fy", "Fz", "Mx", "My", "Mz"], "rate": 1 / 0.021}
    again = convert([realdata / "csv" / "uci" / "lp1.data"], tmp_path / "ds", options=options, jobs=2)
    assert not again.failed
    assert len(Dataset(tmp_path / "ds")) == 3 + 88  # lp1.data: 88 blocks of 15 samples
    folder = convert([realdata / "csv"], tmp_path / "ds2", options=options, jobs=2)
    assert not folder.failed
    sarafun = Dataset(tmp_path / "ds2")["sarafun_Trial_3"]
    notes = " ".join(sarafun.meta.source.notes)
    assert "WARNING: --rate 47.619 Hz overrides the rate the file gives (1000 Hz)" in notes
    assert "--columns not used: the file has a header row" in notes

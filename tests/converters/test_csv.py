"""The CSV converter on layouts written here: every rule of the sniffer and the column finder."""

from pathlib import Path

import numpy as np
import pytest

from ftlog.converters import detect, read
from ftlog.errors import FormatError, OptionsError, SchemaError

from ..conftest import SAMPLES, write_csv

WRENCH = "Fx,Fy,Fz,Mx,My,Mz"


def one(path: Path, **options):
    trials = list(read(path, **options))
    assert len(trials) == 1
    trial = trials[0]
    assert trial.meta.counts.balanced(), trial.meta.counts
    return trial


def rows(n: int, width: int = 6, start: float = 0.0, step: float = 0.01) -> list[list[float]]:
    return [[round(start + i * step, 6)] + [float(i + k) for k in range(width)] for i in range(n)]


def test_paper_layout_any_order_and_case_with_units(tmp_path):
    header = "CONT,t,fz,FX,Fy,mx,My,MZ,px,Py,PZ,az"
    body = "\n".join(f"{i},{i / 100:.2f},-30,1,2,0.1,0.2,0.3,1.5,-3,{10 - i},5" for i in range(10))
    path = write_csv(tmp_path / "trial.csv", header + "\n" + body + "\n")
    trial = one(path, units={"length": "mm", "angle": "deg"})
    assert trial["Fz"].tolist() == [-30.0] * 10
    assert trial["Fx"][0] == 1.0
    assert trial["Mz"][0] == 0.3
    assert trial["Px"][0] == pytest.approx(0.0015)
    assert trial["Pz"][3] == pytest.approx(0.007)
    assert trial["Az"][0] == pytest.approx(np.deg2rad(5))
    assert trial["cont"].tolist() == list(range(10))
    assert trial.meta.source.units["length"] == "mm (option)"
    assert trial.meta.sample_rate == 100.0


def test_rostopic_sample_prefers_header_stamp():
    trial = one(SAMPLES / "rostopic" / "push_rostopic_wrench.csv")
    assert trial["stamp_ns"][0] == 1_528_000_360_000_000_000
    assert trial["stamp_ns"][1] - trial["stamp_ns"][0] == 10_000_000
    assert trial.meta.sensor_frame == "ft_sensor_link"
    assert "field.header.stamp" in trial.meta.source.notes[0]
    assert trial["cont"].tolist()[:3] == [0, 1, 2]


def test_plotjuggler_sample_merges_pose_rows():
    trial = one(SAMPLES / "plotjuggler" / "push_plotjuggler.csv")
    counts = trial.meta.counts
    assert (counts.written, counts.merged) == (600, 300)
    assert trial["Px"][10] == pytest.approx(-0.003)
    assert trial["Az"][10] == pytest.approx(np.deg2rad(3.0), abs=1e-6)
    assert np.isnan(trial["Px"][0])  # before the first pose message: not extrapolated
    assert set(trial.meta.source.topics) == {"/ft_sensor", "/peg_pose"}


def test_prose_preamble_header_units_and_index_time(tmp_path):
    header = (
        "Freq 250 --> Features: time; armFx (N);armFy (N);armFz (N);armTx (N mm);armTy (N mm);armTz (N mm)"
    )
    body = "\n".join(f"{i};1;2;3;1000;2000;3000" for i in range(20))
    trial = one(write_csv(tmp_path / "lab.csv", header + "\n" + body + "\n"))
    assert trial.meta.sample_rate == 250.0
    assert trial["t"][4] == pytest.approx(4 / 250)
    assert trial["Mx"][0] == pytest.approx(1.0)
    assert trial.meta.source.units["torque"] == "N mm (header)"
    assert any(n.startswith("preamble: Freq 250") for n in trial.meta.source.notes)


def test_unknown_header_unit_is_an_error(tmp_path):
    text = "t,Fx (counts),Fy,Fz,Mx,My,Mz\n" + "\n".join(",".join(map(str, r)) for r in rows(3)) + "\n"
    with pytest.raises(
        SchemaError, match=r"column 'Fx \(counts\)' says its unit is 'counts'.*--units force="
    ):
        one(write_csv(tmp_path / "c.csv", text))
    trial = one(tmp_path / "c.csv", units={"force": "kN"})
    assert trial["Fx"][1] == 1000.0


def test_decimal_comma_and_trailing_delimiter(tmp_path):
    text = "t;Fx;Fy;Fz;Mx;My;Mz;\n" + "".join(f"{i},5;1,5;2;3;0,25;0;0;\n" for i in range(5))
    trial = one(write_csv(tmp_path / "eu.csv", text))
    assert trial["t"].tolist() == pytest.approx([0, 1, 2, 3, 4])
    assert trial["Fx"][0] == 1.5
    assert trial["Mx"][0] == 0.25


def test_every_row_is_accounted_for(tmp_path):
    lines = ["t,Fx,Fy,Fz,Mx,My,Mz"]
    lines += [f"{i / 100},{i},0,0,0,0,0" for i in range(10)]
    lines.insert(4, "0.02,2,0,0,0,0,0")  # a duplicate of the row before
    lines.append("0.5,1,2")  # too few cells
    lines.append("0.6,,,,,,")  # no F/T at all
    lines.append("0.7,1,x,3,4,5,6")  # unparseable
    lines.append("0.055,7,0,0,0,0,0")  # out of order
    trial = one(write_csv(tmp_path / "messy.csv", "\n".join(lines) + "\n"))
    counts = trial.meta.counts
    assert counts.read == {"messy.csv": 15}
    assert counts.written == 11
    assert counts.dropped == {
        "duplicate row (same time and values)": 1,
        "malformed row (wrong number of cells)": 1,
        "no F/T values in the row": 1,
        "incomplete or unparseable F/T values": 1,
    }
    assert np.all(np.diff(trial["t"]) >= 0)
    assert any("1 of 12 rows moved to put them in time order" in n for n in trial.meta.source.notes)


def test_groups_ranked_and_selectable(tmp_path):
    header = ",".join(["time"] + [f"{g}{c}" for g in ("left", "right") for c in WRENCH.split(",")])
    body = "\n".join(f"{i / 10},{','.join(['0'] * 6)},{i},0,0,0,0,0" for i in range(5))
    path = write_csv(tmp_path / "two.csv", header + "\n" + body + "\n")
    trial = one(path)
    assert trial["Fx"].tolist() == [0, 1, 2, 3, 4]  # 'right' moves: largest force range
    assert any("'right' chosen" in n for n in trial.meta.source.notes)
    assert one(path, group="left")["Fx"].tolist() == [0.0] * 5
    with pytest.raises(FormatError, match="no column group 'middle' for F/T; groups found: 'left', 'right'"):
        one(path, group="middle")


def test_column_map_and_errors_that_say_what_to_pass(tmp_path):
    text = "when,a,b,c,d,e,f\n" + "\n".join(",".join(map(str, r)) for r in rows(4)) + "\n"
    path = write_csv(tmp_path / "odd.csv", text)
    with pytest.raises(FormatError, match=r"no time column found.*pass --time-col NAME"):
        one(path, column_map=dict(zip(WRENCH.split(","), "abcdef", strict=True)))
    with pytest.raises(FormatError, match=r"no force/torque columns found.*'when', 'a'.*--map Fx=COL"):
        one(path)
    mapping = dict(zip(WRENCH.split(","), "abcdef", strict=True))
    trial = one(path, column_map=mapping, time_col="when")
    assert trial["Mz"][0] == 5.0
    with pytest.raises(OptionsError, match="--map gives some F/T channels but not Fy"):
        one(path, column_map={"Fx": "a"})
    with pytest.raises(FormatError, match="--map Fx=zz: no such column"):
        one(path, column_map={"Fx": "zz"})
    with pytest.raises(OptionsError, match="--map target 'Q' is not one of"):
        one(path, column_map={"Q": "a"})


def test_index_time_needs_a_rate(tmp_path):
    text = "sample,fx,fy,fz,tx,ty,tz\n" + "\n".join(f"{i},1,2,3,4,5,6" for i in range(5)) + "\n"
    path = write_csv(tmp_path / "idx.csv", text)
    with pytest.raises(FormatError, match=r"time column 'sample' counts samples .* pass --rate HZ"):
        one(path, time_col="sample")
    assert one(path, time_col="sample", rate=50.0)["t"][1] == 0.02


def test_headerless_file_needs_columns(tmp_path):
    path = write_csv(tmp_path / "raw.csv", "".join(f"{i},1,2,3,4,5\n" for i in range(5)))
    with pytest.raises(FormatError, match=r"no header row \(6 numeric columns\); name its 6 columns with"):
        one(path)
    trial = one(path, columns=["Fx", "Fy", "Fz", "Mx", "My", "Mz"], rate=10.0)
    assert trial["Fx"].tolist() == [0, 1, 2, 3, 4]
    assert trial["t"][-1] == pytest.approx(0.4)
    with pytest.raises(OptionsError, match=r"--columns names 2 columns but .* has 6"):
        one(path, columns=["a", "b"])


def test_trial_column_splits_a_file(tmp_path):
    lines = ["trial,t,Fx,Fy,Fz,Mx,My,Mz"]
    lines += [f"{k},{i / 100},{i},0,0,0,0,0" for k in ("a", "b") for i in range(5)]
    lines.append(",0.9,1,1,1,1,1,1")
    trials = list(read(write_csv(tmp_path / "many.csv", "\n".join(lines) + "\n")))
    assert [t.meta.id for t in trials] == ["many-a", "many-b"]
    assert [len(t) for t in trials] == [5, 5]
    assert trials[0].meta.counts.dropped == {"no trial id value": 1}
    assert sum(sum(t.meta.counts.read.values()) for t in trials) == 11


def test_epoch_units_are_guessed_and_exact(tmp_path):
    base = 1_700_000_000_000_000_000
    text = "stamp,Fx,Fy,Fz,Mx,My,Mz\n" + "".join(f"{base + i * 1_000_003},1,2,3,4,5,6\n" for i in range(4))
    trial = one(write_csv(tmp_path / "ns.csv", text))
    assert trial["stamp_ns"].tolist() == [base + i * 1_000_003 for i in range(4)]
    assert trial["t"][1] == pytest.approx(0.001000003)
    assert "epoch nanoseconds (guessed from magnitude" in trial.meta.source.notes[0]


def test_pose_file_alignment(tmp_path):
    ft = "t,fx,fy,fz,tx,ty,tz\n" + "".join(
        f"{1_700_000_000_000_000 + i * 10_000},1,2,3,4,5,6\n" for i in range(12)
    )
    pose = "t,yaw\n" + "".join(f"{1_700_000_000_000_000 + i * 50_000},{0.1 * i}\n" for i in range(3))
    write_csv(tmp_path / "p.csv", pose)
    trial = one(write_csv(tmp_path / "w.csv", ft), pose_file=tmp_path / "p.csv")
    assert trial["Az"][0] == pytest.approx(0.0)
    assert trial["Az"][5] == pytest.approx(0.1)
    assert trial["Az"][7] == pytest.approx(0.14)
    assert np.isnan(trial["Az"][-1])  # past the last pose: never extrapolated
    assert trial.meta.counts.read == {"w.csv": 12, "p.csv": 3}


def test_blocks_layout(tmp_path):
    text = "normal\n\t1\t2\t3\t4\t5\t6\n\t1\t2\t3\t4\t5\t6\ncollision\n\t9\t9\t9\t9\t9\t9\n"
    path = write_csv(tmp_path / "lp.data", text)
    with pytest.raises(FormatError, match="no header row"):
        list(read(path))
    trials = list(read(path, columns=WRENCH.split(","), rate=50.0))
    assert [t.meta.id for t in trials] == ["lp-000", "lp-001"]
    assert [t.meta.labels["class"] for t in trials] == ["normal", "collision"]
    assert [len(t) for t in trials] == [2, 1]


def test_probe_and_detect(tmp_path):
    assert detect(SAMPLES / "rostopic" / "push_rostopic_wrench.csv").name == "csv"
    binary = tmp_path / "x.csv"
    binary.write_bytes(b"\x00\x01\x02PK")
    with pytest.raises(FormatError, match="not a format ftlog reads"):
        detect(binary)
    with pytest.raises(FormatError, match="a binary file"):
        list(read(binary, format="csv"))
    empty = write_csv(tmp_path / "e.csv", "\n\n")
    with pytest.raises(FormatError, match="the file is empty"):
        list(read(empty, format="csv"))


def test_options_that_do_not_apply_are_refused(tmp_path, trial):
    from ftlog.store.dataset import write_trial

    write_trial(trial, tmp_path / "t.parquet")
    with pytest.raises(OptionsError, match=r"--map does not apply to parquet input"):
        list(read(tmp_path / "t.parquet", column_map={"Fx": "a"}))
    assert list(read(tmp_path / "t.parquet")) == [trial]


def test_iso_date_times_and_empty_time_cells(tmp_path):
    text = (
        "time,Fx,Fy,Fz,Mx,My,Mz\n2024-02-25 10:38:23.929,1,2,3,4,5,6\n2024-02-25 10:38:23.939,1,2,3,4,5,6\n"
    )
    trial = one(write_csv(tmp_path / "iso.csv", text))
    assert trial["stamp_ns"][0] == 1708857503929000000
    assert trial["t"][1] == pytest.approx(0.01)
    assert "(date-time text)" in trial.meta.source.notes[0]
    text = "t,Fx,Fy,Fz,Mx,My,Mz\n1700000000000000,1,1,1,1,1,1\n,2,2,2,2,2,2\n1700000000010000,3,3,3,3,3,3\n"
    trial = one(write_csv(tmp_path / "gap.csv", text))
    assert trial["Fx"].tolist() == [1.0, 3.0]
    assert trial["stamp_ns"].tolist() == [1700000000000000000, 1700000000010000000]
    assert trial.meta.counts.dropped == {"no time value": 1}


def test_latin1_header_with_units(tmp_path):
    header = "Zeit (s);Fx (N);Fy (N);Fz (N);Mx (N m);My (N m);Mz (N m);Px (µm)\n"
    body = "".join(f"{i / 10};1;2;3;4;5;6;1500\n" for i in range(3))
    path = tmp_path / "alt.csv"
    path.write_bytes((header + body).encode("latin-1"))
    trial = one(path)
    assert trial["Px"][0] == pytest.approx(0.0015)
    assert trial.meta.source.units["length"] == "µm (header)"

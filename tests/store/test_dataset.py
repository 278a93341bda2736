import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import ftlog
from ftlog.core.schema import Offset, Trial, TrialMeta
from ftlog.errors import DatasetError
from ftlog.sim.synthetic import make_trial
from ftlog.store import trialfile
from ftlog.store.dataset import INDEX, Dataset, file_name, read_meta, read_trial, write_trial
from ftlog.store.repair import repair


def awkward_trial() -> Trial:
    """Floats that a lossy path would change: subnormals, -0.0, huge, many digits; NaN pose."""
    rng = np.random.default_rng(0)
    n = 257
    cols = {
        "t": np.cumsum(rng.uniform(0.001, 0.02, n)),
        "cont": np.arange(n, dtype=np.int64) * 3,
        "stamp_ns": 1_700_000_000_123_456_789 + np.arange(n, dtype=np.int64) * 10_000_001,
    }
    for name in ("Fx", "Fy", "Fz", "Mx", "My", "Mz"):
        cols[name] = rng.normal(0, 10, n)
    cols["Fx"][:4] = [5e-324, -0.0, 1.7976931348623157e308, 0.1 + 0.2]
    cols["Px"] = np.where(np.arange(n) < 100, rng.normal(0, 1e-3, n), np.nan)
    cols["Az"] = np.full(n, np.nan)
    cols["phase"] = np.repeat(np.array([0, 1, 2], dtype=np.int8), [50, 50, n - 100])
    meta = TrialMeta(
        id="awkward trial/é",
        shape_sides=6,
        offset=Offset(0.0015, -0.0030000000000000001, 0.08726646259971647),
        clearance=0.0005,
        sensor_frame="ft150",
        sample_rate=100.0,
        phase_boundaries={"contact": 0.5, "steady": 1.0},
        labels={"t1": "move left", "shape": 6},
        user={"operator": "kim", "nested": {"a": [1, 2.5]}},
    )
    return Trial(cols, meta)


def test_round_trip_is_bit_exact(tmp_path):
    trial = awkward_trial()
    path = tmp_path / "t.parquet"
    write_trial(trial, path)
    back = read_trial(path)
    assert back == trial
    for name in trial.columns:
        assert back[name].dtype == trial[name].dtype
        assert back[name].tobytes() == trial[name].tobytes()
    assert read_meta(path) == trial.meta


def test_dataset_write_index_and_replace_one(tmp_path):
    trials = [make_trial(seed=s, offset=(s * 1e-3, 0.0, 0.0)) for s in range(3)]
    ds = ftlog.save(trials, tmp_path / "ds")
    assert ds.ids() == sorted(t.meta.id for t in trials)
    index = ds.index().to_pandas()
    assert list(index["samples"]) == [len(t) for t in trials]
    assert index["offset_x"].tolist() == pytest.approx([0.0, 0.001, 0.002])
    before = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "ds").iterdir()}
    changed = make_trial(seed=1, offset=(0.009, 0.0, 0.0), trial_id=trials[1].meta.id)
    ds.write([changed])
    after = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "ds").iterdir()}
    assert after[file_name(trials[0].meta.id)] == before[file_name(trials[0].meta.id)]
    assert after[file_name(trials[2].meta.id)] == before[file_name(trials[2].meta.id)]
    assert ds[trials[1].meta.id] == changed
    assert len(ds) == 3
    assert ds.index().to_pandas()["offset_x"].tolist() == pytest.approx([0.0, 0.009, 0.002])
    assert [t.meta.id for t in ds] == ds.ids()


def test_dataset_reads_without_ftlog(tmp_path):
    """The folder is usable with plain pandas and pyarrow: ftlog is made unimportable."""
    ftlog.save([make_trial(seed=s) for s in range(2)], tmp_path / "ds")
    script = f"""
import sys, json
sys.modules["ftlog"] = None
import pandas as pd, pyarrow.parquet as pq
index = pd.read_parquet({str(tmp_path / "ds" / INDEX)!r})
trial = pd.read_parquet({str(tmp_path / "ds")!r} + "/" + index["file"][0])
meta = json.loads(pq.read_schema({str(tmp_path / "ds")!r} + "/" + index["file"][0]).metadata[b"ftlog"])
print(json.dumps([len(index), len(trial), list(trial.columns), meta["id"], float(trial["Fz"].min())]))
"""
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    rows, samples, cols, trial_id, fz_min = json.loads(result.stdout)
    first = make_trial(seed=0)
    assert rows == 2
    assert samples == len(first)
    assert cols == list(first.columns)
    assert trial_id == first.meta.id
    assert fz_min == first["Fz"].min()


def test_write_is_atomic(tmp_path, monkeypatch):
    ds = ftlog.save(make_trial(seed=0), tmp_path / "ds")
    good = (tmp_path / "ds" / file_name("synthetic-n4-s0")).read_bytes()

    def crash(table, where, **kwargs):
        Path(where).write_bytes(b"PAR1 half a file")
        raise KeyboardInterrupt

    monkeypatch.setattr(trialfile.pq, "write_table", crash)
    with pytest.raises(KeyboardInterrupt):
        ds.write([make_trial(seed=0, offset=(0.005, 0, 0))])
    names = sorted(p.name for p in (tmp_path / "ds").iterdir())
    assert names == [INDEX, file_name("synthetic-n4-s0")]
    assert (tmp_path / "ds" / file_name("synthetic-n4-s0")).read_bytes() == good


def test_unsafe_ids_get_safe_unique_file_names():
    assert file_name("peg4_x+1.5") != file_name("peg4_x-1.5")
    assert file_name("a/b") != file_name("a_b")
    assert file_name("index").endswith(".parquet")
    assert file_name("index") != INDEX
    assert "/" not in file_name("../../etc/passwd")


def test_repair_lists_again_the_trials_of_a_lost_index(tmp_path):
    ds = ftlog.save([make_trial(seed=s, trial_id=f"t{s}") for s in range(3)], tmp_path / "ds")
    (tmp_path / "ds" / INDEX).unlink()
    assert len(ds) == 0  # a read does not adopt them
    findings = repair(ds)
    assert sorted(f.name for f in findings if f.action == "index") == [
        "t0.parquet",
        "t1.parquet",
        "t2.parquet",
    ]
    assert ds.ids() == ["t0", "t1", "t2"]


def test_errors_name_the_file(tmp_path):
    bad = tmp_path / "x.parquet"
    bad.write_bytes(b"not parquet")
    with pytest.raises(DatasetError, match=r"x\.parquet: not a readable Parquet file"):
        read_trial(bad)
    plain = tmp_path / "plain.parquet"
    pq.write_table(make_trial().to_pandas().pipe(__import__("pyarrow").Table.from_pandas), plain)
    with pytest.raises(DatasetError, match="without ftlog metadata"):
        read_trial(plain)
    with pytest.raises(DatasetError, match="no trial 'nope'"):
        ftlog.save(make_trial(), tmp_path / "ds")["nope"]


def test_create_refuses_a_foreign_folder(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(DatasetError, match="is not an ftlog dataset"):
        Dataset.create(tmp_path)


def test_a_trial_reads_back_without_pandas(tmp_path):
    """Reading a trial file takes its columns from Arrow's buffers: pyarrow's to_numpy would load pandas."""
    trial = make_trial()
    write_trial(trial, tmp_path / "t.parquet")
    code = (
        "import sys; from ftlog.store.dataset import read_trial; t = read_trial(sys.argv[1]); "
        "assert 'pandas' not in sys.modules; print(len(t), float(t['Fz'].sum()))"
    )
    done = subprocess.run([sys.executable, "-c", code, str(tmp_path / "t.parquet")],
                          capture_output=True, text=True, check=True)  # fmt: skip
    n, total = done.stdout.split()
    assert int(n) == len(trial)
    assert float(total) == pytest.approx(float(read_trial(tmp_path / "t.parquet")["Fz"].sum()))


def test_columns_of_several_chunks_and_with_nulls_come_back_whole():
    import pyarrow as pa

    from ftlog.core.arrow import to_numpy

    chunked = pa.chunked_array([pa.array([1.0, 2.0]), pa.array([3.0]).slice(0)])
    assert to_numpy(chunked).tolist() == [1.0, 2.0, 3.0]
    sliced = pa.array(np.arange(10, dtype=np.int64)).slice(3, 4)
    assert to_numpy(sliced).tolist() == [3, 4, 5, 6]
    with_null = to_numpy(pa.array([1.0, None]))
    assert with_null[0] == 1.0
    assert np.isnan(with_null[1])


def test_a_trial_reads_from_its_bytes_and_a_damaged_one_is_named_by_its_url(tmp_path):
    from ftlog.store.remote import read_trial_bytes

    trial = make_trial()
    write_trial(trial, tmp_path / "t.parquet")
    assert read_trial_bytes((tmp_path / "t.parquet").read_bytes(), "s3://lab/ds/t.parquet") == trial
    with pytest.raises(DatasetError, match=r"^s3://lab/ds/bad\.parquet: not a readable Parquet file"):
        read_trial_bytes(b"not parquet", "s3://lab/ds/bad.parquet")


def test_metadata_given_applies_to_a_datasets_trials_and_no_sidecar_is_looked_for(tmp_path):
    from ftlog.inputs.meta import REPLACED, MetaSpec
    from ftlog.inputs.read import read_all
    from ftlog.inputs.spec import ReadSpec

    (tmp_path / "ds").mkdir()
    ds = Dataset(tmp_path / "ds")
    ds.write([make_trial(shape_sides=4, trial_id="a")])
    (stored,) = ds.root.glob("a*.parquet")
    stored.with_suffix(".json").write_text(json.dumps({"shape_sides": 6}))  # beside it: not a sidecar
    (kept,) = read_all([ds.root])
    assert kept.meta.shape_sides == 4
    assert not [n for n in kept.meta.source.notes if n.startswith(REPLACED)]
    (given,) = read_all([ds.root], ReadSpec(meta=MetaSpec(values={"shape_sides": "5"})))
    assert given.meta.shape_sides == 5
    assert f"{REPLACED}: shape_sides 4 -> 5" in given.meta.source.notes

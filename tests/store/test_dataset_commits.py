"""A dataset never destroys what was committed: failed runs, read commands, stray copies, name clashes."""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
from pathlib import Path

import ftlog
from ftlog.sim.synthetic import make_trial
from ftlog.store.dataset import INDEX, Dataset
from ftlog.store.repair import repair

HEADER = "t,Fx,Fy,Fz,Mx,My,Mz\n"


def _csv(path: Path, k: int = 0, rows: int = 300) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(HEADER + "".join(f"{i / 100},{k},{i},-30,0,0,0\n" for i in range(rows)))
    return path


def _snapshot(folder: Path) -> dict[str, str]:
    """Every entry of a folder (hidden ones too) with a digest of its bytes."""
    return {
        p.name: hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "folder"
        for p in sorted(folder.iterdir())
    }


def test_a_failed_convert_never_removes_what_another_run_committed(tmp_path: Path) -> None:
    """Run A makes the folder and converts nothing; run B commits a trial there meanwhile: it stays."""
    out = tmp_path / "ds"
    bad = tmp_path / "bad" / "broken.csv"
    bad.parent.mkdir()
    bad.write_text("t,Fx\nnot,numbers\n")
    good = _csv(tmp_path / "good" / "good.csv")

    def meanwhile(_count: int) -> None:  # B runs to the end while A has started
        assert ftlog.convert([good], out).ok

    report = ftlog.convert([bad], out, on_start=meanwhile)
    assert not report.ok
    assert Dataset(out).ids() == ["good"]
    (trial,) = ftlog.load(out)
    assert trial.meta.id == "good"


def test_a_convert_that_wrote_nothing_still_leaves_no_folder_of_its_own(tmp_path: Path) -> None:
    bad = tmp_path / "broken.csv"
    bad.write_text("t,Fx\nnot,numbers\n")
    report = ftlog.convert([bad], tmp_path / "ds")
    assert not report.ok
    assert not (tmp_path / "ds").exists()


def _labelled_dataset(tmp_path: Path) -> Path:
    out = tmp_path / "ds"
    ftlog.save(make_trial(shape_sides=4, offset=(0.003, 0.0, 0.0), seed=1, trial_id="a"), out)
    return out


def test_info_never_swaps_in_a_stray_copy_nor_writes_anything(tmp_path, cli) -> None:
    """A copy made before `ftlog label`, left in the folder: `info` keeps the labelled trial, writes none."""
    out = _labelled_dataset(tmp_path)
    shutil.copy(out / "a.parquet", out / "a-before-label.parquet")
    assert cli("label", out).code == 0
    assert Dataset(out)["a"].meta.labels  # labelled
    before = _snapshot(out)
    run = cli("info", out)
    assert run.code == 0, run.err
    assert _snapshot(out) == before  # a read command writes nothing
    assert "a-before-label.parquet" in run.err  # said, not silently adopted
    assert "ftlog repair" in run.err
    assert Dataset(out)["a"].meta.labels  # still the labelled one
    shutil.copy(out / "a.parquet", out / "a-second-copy.parquet")
    before = _snapshot(out)
    for command in (("info", out), ("segment", out), ("view", out, "--save", tmp_path / "a.rrd")):
        run = cli(*command)
        assert run.code == 0, run.err  # two copies: the dataset is still readable
    assert _snapshot(out) == before
    (trial,) = ftlog.load(out)
    assert trial.meta.labels


def test_convert_into_a_dataset_does_not_adopt_stray_copies(tmp_path: Path) -> None:
    out = _labelled_dataset(tmp_path)
    shutil.copy(out / "a.parquet", out / "copy.parquet")
    assert ftlog.convert([_csv(tmp_path / "in" / "b.csv")], out).ok
    assert sorted(Dataset(out).ids()) == ["a", "b"]
    assert (out / "copy.parquet").exists()  # kept, not adopted, not removed


def test_repair_reports_a_conflict_keeps_both_files_and_dry_run_changes_nothing(tmp_path: Path, cli) -> None:
    out = _labelled_dataset(tmp_path)
    shutil.copy(out / "a.parquet", out / "a-copy.parquet")
    ftlog.save(make_trial(shape_sides=4, offset=(0.0, 0.0, 0.0), seed=2, trial_id="lost"), tmp_path / "other")
    shutil.copy(tmp_path / "other" / "lost.parquet", out / "lost.parquet")  # a trial the index lost
    before = _snapshot(out)
    run = cli("repair", out, "--dry-run")
    assert _snapshot(out) == before
    assert "would index lost.parquet" in run.out
    assert "a-copy.parquet" in run.out
    assert "conflict" in run.out
    run = cli("repair", out)
    assert run.code == 1  # a conflict is left for the user to decide
    assert "indexed lost.parquet" in run.out
    assert sorted(Dataset(out).ids()) == ["a", "lost"]
    assert (out / "a-copy.parquet").exists()
    assert (out / "a.parquet").exists()


def test_repair_rebuilds_a_damaged_index(tmp_path: Path, cli) -> None:
    out = _labelled_dataset(tmp_path)
    (out / INDEX).write_bytes(b"PAR1 garbage")
    run = cli("info", out)
    assert run.code != 0
    assert "ftlog repair" in run.err
    run = cli("repair", out)
    assert run.code == 0, run.out + run.err
    assert Dataset(out).ids() == ["a"]


def test_export_edit_and_convert_back_never_overwrites_the_original(tmp_path: Path, cli) -> None:
    """An unsafe id is stored as slug-hash.parquet; its export converted back must not take that file."""
    out = tmp_path / "ds"
    original = make_trial(shape_sides=4, offset=(0.003, 0.0, 0.0), seed=1, trial_id="lab/a")
    ftlog.save(original, out)
    (stored,) = [p.name for p in out.glob("lab_a-*.parquet")]
    assert cli("export", out, "-o", tmp_path / "csv", "--to", "csv").code == 0
    (exported,) = (tmp_path / "csv").glob("*.csv")
    assert exported.stem == Path(stored).stem  # the clash the issue found
    run = cli("convert", exported, "-o", out)
    assert run.code == 0, run.err
    index = Dataset(out).index().to_pylist()
    assert len(index) == 2
    assert len({row["file"] for row in index}) == 2  # no two rows share a file
    trials = {t.meta.id: t for t in ftlog.load(out)}
    assert sorted(trials) == sorted(["lab/a", exported.stem])
    assert trials["lab/a"].wrench.tolist() == original.wrench.tolist()


def test_save_of_an_id_whose_name_is_taken_gets_another_file(tmp_path: Path) -> None:
    out = tmp_path / "ds"
    first = make_trial(shape_sides=4, offset=(0.0, 0.0, 0.0), seed=1, trial_id="lab/a")
    ftlog.save(first, out)
    (stored,) = list(out.glob("lab_a-*.parquet"))
    second = make_trial(shape_sides=5, offset=(0.0, 0.0, 0.0), seed=2, trial_id=stored.stem)
    ftlog.save(second, out)
    files = {row["id"]: row["file"] for row in Dataset(out).index().to_pylist()}
    assert files["lab/a"] == stored.name
    assert files[stored.stem] != stored.name
    assert Dataset(out)["lab/a"].meta.shape_sides == 4
    assert Dataset(out)[stored.stem].meta.shape_sides == 5
    ftlog.save(second, out)  # saved again: it replaces its own file, not a third one
    assert sorted(p.name for p in out.glob("*.parquet")) == sorted([*files.values(), INDEX])


def test_a_commit_cut_short_is_finished_from_its_journal_and_nothing_else_is(
    tmp_path: Path, monkeypatch
) -> None:
    """A crash after the files moved in, before the index: the next writer lists what the journal names."""
    out = tmp_path / "ds"
    ftlog.save(make_trial(seed=1, trial_id="kept"), out)
    dataset = Dataset(out)

    def crash(_rows: list[dict]) -> None:
        raise KeyboardInterrupt  # the index write never happens

    monkeypatch.setattr(dataset, "_merge", crash)
    with contextlib.suppress(KeyboardInterrupt):
        dataset.write([make_trial(seed=2, trial_id="cut"), make_trial(seed=3, trial_id="changed")])
    monkeypatch.undo()
    (journal,) = out.glob(".ftlog-commit-*.json")
    dead = journal.with_name(journal.name.replace(f"-{os.getpid()}-", "-999999-"))
    journal.rename(dead)  # as if this process had died there
    assert sorted(Dataset(out).ids()) == ["kept"]
    ftlog.save(make_trial(seed=4, trial_id="changed"), tmp_path / "other")  # another trial under that name
    shutil.copy(tmp_path / "other" / "changed.parquet", out / "changed.parquet")
    before = _snapshot(out)
    assert "would list cut.parquet" in "\n".join(
        f.said(dry_run=True) for f in repair(Dataset(out), dry_run=True)
    )
    assert _snapshot(out) == before
    Dataset.create(out)  # any writer finishes the commit
    assert sorted(Dataset(out).ids()) == ["cut", "kept"]  # not 'changed': its file no longer holds the row
    assert not dead.exists()
    assert (out / "changed.parquet").exists()  # left for `ftlog repair` to report

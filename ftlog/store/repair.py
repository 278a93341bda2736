"""What a dataset folder holds beyond its index: said by `ftlog info` (a read), mended by `ftlog repair`.

Repair never chooses between two copies of a trial for the user: the file the index lists wins,
a copy beside it is a conflict that keeps both files. It lists a trial file the index lost only
when no other file or row claims its id, rebuilds a damaged index from the trial files' footers
(of two files with one id, the newer; the other is a conflict, kept), finishes the commits a
crash cut short (journals, see ftlog.store.journal) and removes the scratch of dead processes.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ftlog.core.arrow import table_from_rows
from ftlog.errors import DatasetError
from ftlog.store.dataset import INDEX, INDEX_SCHEMA, SUFFIX, Dataset, index_row
from ftlog.store.recovery import locked, remove_stale, stale_entries
from ftlog.store.trialfile import read_meta, read_trial, write_atomic

PAST = {"remove": "removed", "list": "listed", "index": "indexed", "drop": "dropped", "rebuild": "rebuilt"}


@dataclass(frozen=True)
class Finding:
    """One thing repair does (or would do): what, to which entry, and why."""

    action: str  # remove, list, index, drop, rebuild; conflict and foreign are only said
    name: str
    why: str

    def said(self, *, dry_run: bool) -> str:
        """Return the line that tells it: 'would index X (…)', 'indexed X (…)', 'conflict: …'."""
        if self.action in ("conflict", "foreign"):
            return f"{self.action}: {self.name} {self.why}"
        verb = f"would {self.action}" if dry_run else PAST[self.action]
        return f"{verb} {self.name} ({self.why})"


def _unlisted(root: Path, listed_files: set[str]) -> list[Path]:
    """Return the visible .parquet files of `root` that no index row names, newest first."""
    with os.scandir(root) as entries:
        names = [e.name for e in entries if e.name.endswith(SUFFIX) and not e.name.startswith(".")]
    paths = [root / n for n in names if n != INDEX and n not in listed_files]
    return sorted(paths, key=lambda p: (-p.stat().st_mtime_ns, p.name))


def unlisted_names(dataset: Dataset) -> list[str]:
    """Return the names of trial-like files the index does not list (names only: cheap, for `info`)."""
    files = {str(f) for f in dataset.index(columns=("file",)).column("file").to_pylist()}
    stale = [p.name for p in stale_entries(dataset.root)]
    return sorted(p.name for p in _unlisted(dataset.root, files)) + stale


def examine(dataset: Dataset) -> tuple[list[Finding], list[dict[str, Any]] | None]:
    """Return what repair would do, and the rows of a rebuilt index (None while the index reads)."""
    root = dataset.root
    findings = [Finding("remove", p.name, "scratch of a process that has ended") for p in stale_entries(root)]
    try:
        rows = dataset.index().to_pylist()
        for row in rows:
            _row_meta(row)
    except DatasetError as exc:
        findings.append(Finding("rebuild", INDEX, str(exc).removeprefix(f"{root / INDEX}: ")))
        rebuilt = _rebuilt(dataset, findings)
        return findings, rebuilt
    adopted = dataset.adopt_journals(dry_run=True)  # the one adoption rule, read-only
    findings += [Finding("list", str(r["file"]), "a commit cut short by a crash") for r in adopted]
    listed = {str(r["id"]): str(r["file"]) for r in rows}
    listed.update({str(r["id"]): str(r["file"]) for r in adopted})
    for row in rows:
        if not (root / str(row["file"])).is_file():
            findings.append(Finding("drop", str(row["id"]), f"its file {row['file']} is gone"))
    for path in _unlisted(root, set(listed.values())):
        trial_id = _claim(path, listed, findings)
        if trial_id is not None:
            findings.append(Finding("index", path.name, f"trial {trial_id!r}, not in the index"))
    return findings, None


def _claim(path: Path, listed: dict[str, str], findings: list[Finding]) -> str | None:
    """Give an unlisted file its trial's place in `listed` and return the id, unless another file has it.

    A file that is no trial, or a copy of a trial another file holds, is said in `findings` and kept.
    """
    trial_id = _id_of(path)
    if trial_id is None:
        findings.append(Finding("foreign", path.name, "is no ftlog trial; left as it is"))
        return None
    if trial_id in listed:
        findings.append(Finding("conflict", path.name, _copy_of(trial_id, listed[trial_id])))
        return None
    listed[trial_id] = path.name
    return trial_id


def _row_meta(row: dict[str, Any]) -> None:
    """Refuse an index row whose metadata column does not parse (the table reads, its values do not)."""
    try:
        json.loads(str(row.get("meta")))
    except ValueError:
        raise DatasetError(f"the row of {row['id']!r} holds damaged metadata") from None


def _copy_of(trial_id: str, file: str) -> str:
    return (
        f"holds trial {trial_id!r}, which the dataset lists in {file}; both kept "
        "(remove the one you do not want, or give it another id)"
    )


def _id_of(path: Path) -> str | None:
    try:
        return read_meta(path).id
    except DatasetError:
        return None


def _rebuilt(dataset: Dataset, findings: list[Finding]) -> list[dict[str, Any]]:
    """Return index rows from the trial files' footers (newest file of an id); say each conflict."""
    chosen: dict[str, str] = {}
    for path in _unlisted(dataset.root, set()):  # newest first: the first file of an id wins
        _claim(path, chosen, findings)
    return [{"id": i, "file": f} for i, f in sorted(chosen.items())]


def repair(dataset: Dataset, *, dry_run: bool = False) -> list[Finding]:
    """Mend what `examine` finds (under the commit lock), or only say it (`dry_run`); return the findings."""
    if not dataset.root.is_dir():
        raise DatasetError(f"{dataset.root}: no such dataset folder")
    if dry_run:
        return examine(dataset)[0]
    with locked(dataset.root):
        findings, rebuilt = examine(dataset)
        if rebuilt is not None:
            rows = [index_row(read_trial(dataset.root / r["file"]), r["file"]) for r in rebuilt]
            write_atomic(table_from_rows(rows, INDEX_SCHEMA), dataset.root / INDEX)
        else:
            dataset.adopt_journals()
            new = [
                index_row(read_trial(dataset.root / f.name), f.name) for f in findings if f.action == "index"
            ]
            gone = {f.name for f in findings if f.action == "drop"}
            if new or gone:
                kept = [r for r in dataset.index().to_pylist() if str(r["id"]) not in gone]
                merged = sorted(
                    [r for r in kept if r["id"] not in {n["id"] for n in new}] + new,
                    key=lambda r: str(r["id"]),
                )
                write_atomic(table_from_rows(merged, INDEX_SCHEMA), dataset.root / INDEX)
        remove_stale(dataset.root)
    return findings


__all__ = ["Finding", "examine", "repair", "unlisted_names"]

"""A dataset's commit: staged files given names no other trial holds, a journal naming them until listed.

The one way trial files enter a dataset folder, always under the commit lock (`recovery.locked`):

1. each staged file is given its final name: the name its trial already has in the index, or a
   name that neither another row of the index nor any file in the folder holds (a stray copy is
   never overwritten, and no two rows ever share a file);
2. a journal `.ftlog-commit-PID-….json` lists the rows about to be committed (with each file's
   size), written whole before any file moves;
3. the staged files are renamed into place, the index is merged, the journal is removed.

A crash between 2 and 3 leaves the journal of a dead process: a later writer (or `ftlog repair`)
lists the journal's rows whose files are in place and still hold what the journal says, and
nothing else. Recovery never adopts a file that no journal names.
"""

from __future__ import annotations

import json
import os
import re
import uuid
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ftlog.store.recovery import JOURNAL as JOURNAL_PREFIX
from ftlog.store.recovery import alive

_JOURNAL = re.compile(r"^\.ftlog-commit-(?P<pid>\d+)-[0-9a-f]+\.json$")


def is_journal(name: str) -> bool:
    """Return True for the name of a commit journal."""
    return _JOURNAL.match(name) is not None


def unique_name(wanted: str, taken: set[str], exists: Callable[[str], bool]) -> str:
    """Return `wanted`, or `STEM-2.SUFFIX`, `STEM-3.SUFFIX` …: the first not taken (in any case) nor there."""
    stem, dot, suffix = wanted.rpartition(".")
    if not dot:
        stem, suffix = wanted, ""
    name, k = wanted, 1
    while name.lower() in taken or exists(name):
        k += 1
        name = f"{stem}-{k}{dot}{suffix}"
    return name


def final_rows(
    rows: Sequence[dict[str, Any]], listed: Mapping[str, str], exists: Callable[[str], bool]
) -> list[dict[str, Any]]:
    """Return the rows with their final file names (`listed`: id -> file of the index as it is now).

    A trial already listed keeps its file (a re-convert replaces it); any other gets a name that no
    row and no file holds. Of two rows with one id, the last is kept.
    """
    last = {str(row["id"]): row for row in rows}
    taken = {file.lower() for file in listed.values()}
    out = []
    for trial_id, row in last.items():
        wanted = str(row["file"])
        own = listed.get(trial_id)
        if own is not None and Path(own).suffix == Path(wanted).suffix:
            name = own
        else:
            name = unique_name(wanted, taken, exists)
        taken.add(name.lower())
        out.append({**row, "file": name})
    return out


def commit(
    root: Path,
    staged: Sequence[tuple[Path, dict[str, Any]]],
    listed: Mapping[str, str],
    merge: Callable[[list[dict[str, Any]]], None],
) -> list[dict[str, Any]]:
    """Move staged (file, row) pairs into `root` and merge their rows; return the rows committed.

    The caller holds the commit lock and passes the index as it is now (`listed`: id -> file).
    """
    by_id = {str(row["id"]): path for path, row in staged}
    rows = final_rows([row for _, row in staged], listed, lambda name: (root / name).exists())
    if not rows:
        return []
    entries = [{"row": row, "size": by_id[str(row["id"])].stat().st_size} for row in rows]
    journal = root / f"{JOURNAL_PREFIX}{os.getpid()}-{uuid.uuid4().hex}.json"
    scratch = journal.with_name(journal.name + ".tmp")
    scratch.write_text(json.dumps(entries))
    scratch.replace(journal)  # whole or absent
    try:
        for row in rows:
            by_id[str(row["id"])].replace(root / str(row["file"]))
        merge(rows)
    except BaseException:
        if not any((root / str(row["file"])).exists() for row in rows):
            journal.unlink(missing_ok=True)  # nothing moved: nothing to recover
        raise
    journal.unlink()
    return rows


def dead_journals(root: Path) -> list[Path]:
    """Return the journals of `root` whose process has ended: commits a crash cut short."""
    with os.scandir(root) as entries:
        names = sorted(e.name for e in entries if e.name.startswith(JOURNAL_PREFIX))
    found = []
    for name in names:
        match = _JOURNAL.match(name)
        if match is not None and not alive(int(match["pid"])):
            found.append(root / name)
    return found


def journaled(journal: Path) -> list[tuple[dict[str, Any], int]]:
    """Return the (row, size) pairs a journal names; a damaged journal names none."""
    try:
        entries = json.loads(journal.read_text())
        return [(dict(e["row"]), int(e["size"])) for e in entries]
    except (OSError, ValueError, TypeError, KeyError):
        return []


__all__ = [
    "JOURNAL_PREFIX",
    "commit",
    "dead_journals",
    "final_rows",
    "is_journal",
    "journaled",
    "unique_name",
]

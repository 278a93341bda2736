"""What concurrent and interrupted writers leave in a dataset: one lock for commits, then clean-up.

Every commit of a dataset's index happens under an exclusive `flock` on the dataset folder
(as SQLite serializes its writers): the index is re-read, merged and renamed into place while the
lock is held, so eight converts into one folder lose nothing. Scratch entries (stage folders,
temporary files) carry the pid of the process that made them; one whose process is gone was left
by a crash and is removed, and a trial file that a crash left out of the index is put back in.
"""

from __future__ import annotations

import fcntl
import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

# Hidden scratch entries and the pid in their name: '.stage-PID-…', '.ftlog-KIND-PID-…', '.NAME.PID.….tmp'.
# A commit journal ('.ftlog-commit-PID-….json', see ftlog.store.journal) is no scratch: recovery reads it.
_SCRATCH = re.compile(
    r"^\.(?:stage-|ftlog-[a-z]+-)(?P<pid>\d+)-|^\..+\.ftlog-(?P<own>\d+)\.|^\..+\.(?P<tmp>\d+)\.[^.]*\.tmp$"
    r"|^\..+\.(?P<dir>\d+)\.[^.]+$"
)
# In a folder of the user's (beside an -o X.rrd, an export) only names no one else would give.
_OURS_ALONE = re.compile(r"^\.ftlog-[a-z]+-(?P<pid>\d+)-|^\..+\.ftlog-(?P<own>\d+)\.")


JOURNAL = ".ftlog-commit-"


STAGE = ".stage-"  # a writer's folder of trial files not yet committed: '.stage-PID-…'


def stage_folder(root: Path, kind: str = "") -> Path:
    """Make and return a stage folder of this process in the dataset folder `root`."""
    root.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f"{STAGE}{os.getpid()}-{kind}", dir=root))


def scratch_prefix(kind: str) -> str:
    """Return the prefix of a scratch entry this process makes: its pid is in it, for the clean-up."""
    return f".ftlog-{kind}-{os.getpid()}-"


def temp_prefix(name: str) -> str:
    """Return the prefix of a temporary sibling of `name` (written, then renamed to it)."""
    return f".{name}.ftlog-{os.getpid()}."


def scratch_folder(kind: str, parent: Path) -> tempfile.TemporaryDirectory[str]:
    """Return a scratch folder in `parent` (a user's folder), after removing what killed runs left there."""
    remove_stale(parent, ours_alone=True)
    return tempfile.TemporaryDirectory(prefix=scratch_prefix(kind), dir=parent)


def alive(pid: int) -> bool:
    """Return True while process `pid` runs (another user's included)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # someone else's process
    return True


@contextmanager
def locked(root: Path) -> Iterator[None]:
    """Hold the dataset's commit lock, a `flock` on the folder itself (blocking until others are done).

    The folder, not a file in it: the index is replaced by renames, and no lock file is left behind.
    """
    while True:
        root.mkdir(parents=True, exist_ok=True)
        fd = os.open(root, os.O_RDONLY)
        fcntl.flock(fd, fcntl.LOCK_EX)
        try:
            same = root.stat().st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # the folder was removed (and made again) while we waited: lock the one there now
    try:
        yield
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


def remove_if_empty(root: Path) -> bool:
    """Remove the folder `root` if, under the lock and without this process's scratch, it holds nothing.

    What a run that made the folder and committed nothing leaves: never a trial, an index or a
    stage of another run (a folder that holds anything is kept). Return True when removed.
    """
    if not root.is_dir():
        return False
    with locked(root):
        remove_own(root)
        try:
            root.rmdir()  # only an empty folder: the OS decides, with no window for another writer
        except OSError:
            return False
    return True


def stale_entries(root: Path, *, ours_alone: bool = False) -> list[Path]:
    """Return the scratch entries of `root` whose process has ended (a crash, a kill -9).

    In a dataset folder every hidden name of ftlog's patterns is ftlog's; with `ours_alone` (a
    user's folder) only the names that say ftlog are taken.
    """
    found = []
    try:
        with os.scandir(root) as entries:  # names only: a folder of 10^5 trial files is scanned in 20 ms
            hidden = [e.name for e in entries if e.name.startswith(".")]
    except OSError:
        return []
    pattern = _OURS_ALONE if ours_alone else _SCRATCH
    for name in hidden:
        match = pattern.match(name)
        if match is None or name.startswith(JOURNAL):
            continue
        pid = int(next(g for g in match.groups() if g is not None))
        if not alive(pid):
            found.append(root / name)
    return found


def remove_own(root: Path) -> None:
    """Remove this process's scratch entries of `root` (what an interrupted write of ours left)."""
    if not root.is_dir():
        return
    with os.scandir(root) as entries:
        hidden = [root / e.name for e in entries if e.name.startswith(".")]
    for entry in hidden:
        match = _SCRATCH.match(entry.name)
        if (
            match is None
            or entry.name.startswith(JOURNAL)
            or int(next(g for g in match.groups() if g is not None)) != os.getpid()
        ):
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            entry.unlink(missing_ok=True)


def remove_stale(root: Path, *, ours_alone: bool = False) -> list[str]:
    """Remove what crashed writers left in `root`; return the names removed."""
    removed = []
    for entry in stale_entries(root, ours_alone=ours_alone):
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            entry.unlink(missing_ok=True)
        removed.append(entry.name)
    return removed


__all__ = [
    "STAGE",
    "alive",
    "locked",
    "remove_if_empty",
    "remove_own",
    "remove_stale",
    "scratch_folder",
    "scratch_prefix",
    "stage_folder",
    "stale_entries",
    "temp_prefix",
]

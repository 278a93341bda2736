"""Files written whole or not at all: into a temporary sibling folder, then renamed into place."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

from ftlog.errors import OptionsError
from ftlog.store.recovery import remove_stale, temp_prefix

BAG_FILES = (".mcap", ".db3", ".yaml", ".zstd")  # what a ROS 2 bag folder ftlog writes may hold


def _replaceable(path: Path) -> bool:
    """Return True for a folder that holds only the files of a ROS 2 bag (nothing of the user's)."""
    return (path / "metadata.yaml").is_file() and all(
        child.is_file() and not child.is_symlink() and child.name.endswith(BAG_FILES)
        for child in path.iterdir()
    )


def write_atomically(path: Path, write: Callable[[Path], object]) -> Path:
    """Call `write(target)` on a temporary path beside `path`, then rename it to `path`.

    A file or a folder (a ROS 2 bag) may be written. An existing file under the name is replaced
    only once the new one is complete; an existing folder only when it holds nothing but a ROS 2
    bag's files, and it is moved aside before it is removed. Nothing half-written is left on an error.
    """
    path = Path(path)
    if path.name in {"", ".", ".."}:
        raise OptionsError(f"{path}: not a file name to write to")
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.is_symlink():
        raise OptionsError(
            f"{path} is a symbolic link; ftlog does not write through it: remove it or choose another -o"
        )
    remove_stale(path.parent, ours_alone=True)  # what runs killed while writing here left
    tmp = Path(tempfile.mkdtemp(prefix=temp_prefix(path.name), dir=path.parent))
    target = tmp / path.name
    try:
        write(target)
        if path.is_dir():
            if not target.is_dir() or not _replaceable(path):
                raise OptionsError(
                    f"{path} exists and is not a ROS 2 bag ftlog wrote; remove it or choose another -o"
                )
            path.replace(tmp / ".replaced")  # out of the way first: removed below, with tmp
        elif target.is_dir() and path.exists():
            raise OptionsError(f"{path} exists and is a file; remove it or choose another -o")
        target.replace(path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return path


def writable_file(path: Path) -> Path:
    """Refuse, in one line, an output file that cannot be written: a folder, a missing or read-only parent."""
    path = Path(path)
    if path.is_dir():
        raise OptionsError(f"{path} is a folder; give the name of a file to write")
    folder = path.parent
    if not folder.is_dir():
        raise OptionsError(f"{path}: the folder {folder} does not exist; make it or write elsewhere")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OptionsError(f"{path}: the folder {folder} is not writable")
    return path


__all__ = ["writable_file", "write_atomically"]

"""Files written whole or not at all: into a temporary sibling folder, then renamed into place."""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path


def write_atomically(path: Path, write: Callable[[Path], object]) -> Path:
    """Call `write(target)` on a temporary path beside `path`, then rename it to `path`.

    A file or a folder (a ROS 2 bag) may be written; an existing one under the name is replaced
    only once the new one is complete, and nothing half-written is left on an error.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    target = tmp / path.name
    try:
        write(target)
        if path.is_dir():
            shutil.rmtree(path)
        target.replace(path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return path


__all__ = ["write_atomically"]

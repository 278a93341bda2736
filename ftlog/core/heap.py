"""Memory a finished trial freed, handed back to the system (glibc keeps it for the process otherwise)."""

from __future__ import annotations

import ctypes
import ctypes.util
import sys
from functools import cache
from typing import Any


@cache
def _libc() -> Any:  # noqa: ANN401 - a ctypes library, or None
    """Return glibc when this process runs on it, else None."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        return libc if hasattr(libc, "malloc_trim") else None  # musl has none
    except OSError:
        return None


def release() -> None:
    """Give freed heap memory back to the system, where the C library allows it.

    Between the trials written as .rrd files (`rrdfiles.let_go`), the heap that a trial's columns and
    Rerun's encoding of them used stays with the process, so the next trial's peak sits on top
    of it: releasing it took ftlog's peak from 328 to 306 MB on a 16 M-message recording split
    in 32 trials.
    """
    libc = _libc()
    if libc is not None:
        libc.malloc_trim(0)


__all__ = ["release"]

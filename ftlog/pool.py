"""The local process pool of the batch commands, whose workers die with the process that made them."""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys
from concurrent.futures import ProcessPoolExecutor

PR_SET_PDEATHSIG = 1  # prctl: the signal a process gets when its parent dies (Linux)


def _die_with_parent() -> None:
    """Ask the kernel to end this worker when its parent ends, even by kill -9 (Linux only)."""
    if not sys.platform.startswith("linux"):
        return
    libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() == 1:  # the parent is already gone
        os._exit(1)


def process_pool(workers: int) -> ProcessPoolExecutor:
    """Return a pool of `workers` processes that never outlive ftlog."""
    return ProcessPoolExecutor(max_workers=max(1, workers), initializer=_die_with_parent)


__all__ = ["process_pool"]

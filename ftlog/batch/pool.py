"""The local process pool of the batch commands, whose workers die with the process that made them."""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys
import threading
from collections.abc import Iterator
from concurrent.futures import InvalidStateError, ProcessPoolExecutor
from contextlib import contextmanager

PR_SET_PDEATHSIG = 1  # prctl: the signal a process gets when its parent dies (Linux)


def _worker_start() -> None:
    """Set a worker up: Ctrl-C is the parent's to handle, and the worker dies with its parent.

    The terminal sends Ctrl-C to the whole process group. A worker that took it would print
    multiprocessing's KeyboardInterrupt traceback (one caught while unpickling its next job showed
    Python's internals to the user); so workers ignore it and the parent ends them (`stop`).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if not sys.platform.startswith("linux"):
        return
    libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL)  # even when the parent is killed with -9
    if os.getppid() == 1:  # the parent is already gone
        os._exit(1)


def process_pool(workers: int) -> ProcessPoolExecutor:
    """Return a pool of `workers` processes that never outlive ftlog."""
    return ProcessPoolExecutor(max_workers=max(1, workers), initializer=_worker_start)


def stop(pool: ProcessPoolExecutor) -> None:
    """End a pool now: kill its workers, wait until they are gone, drop the queued work."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    manager = getattr(pool, "_executor_manager_thread", None)
    previous = threading.excepthook

    def quiet(args: threading.ExceptHookArgs) -> None:
        # Python 3.11's pool manager, finding its workers gone, marks every queued future broken,
        # and raises on those already cancelled (as Ctrl-C did): nothing is lost, nothing to say
        if not (args.thread is manager and args.exc_type is InvalidStateError):
            previous(args)

    threading.excepthook = quiet
    try:
        for process in processes:
            if process.is_alive():
                process.kill()
        for process in processes:
            process.join()
        if manager is not None:
            manager.join(timeout=10)
    finally:
        threading.excepthook = previous
    pool.shutdown(wait=False, cancel_futures=True)


@contextmanager
def pool_of(workers: int) -> Iterator[ProcessPoolExecutor]:
    """Open a process pool for a `with` block: waited for at its end, killed on Ctrl-C or error."""
    pool = process_pool(workers)
    try:
        yield pool
    except BaseException:
        stop(pool)
        raise
    pool.shutdown(cancel_futures=True)


__all__ = ["pool_of", "process_pool", "stop"]

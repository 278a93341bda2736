"""The batch commands' process pool: Ctrl-C ends its workers quietly, and they never outlive ftlog."""

from __future__ import annotations

import subprocess
import sys

SCRIPT = """
import os, signal, time
from ftlog.pool import process_pool

def slow(seconds):
    time.sleep(seconds)
    return seconds

def _restore(seconds):  # unpickling the job takes a while: Ctrl-C lands in the worker's queue read
    time.sleep(seconds)
    return seconds

class Slow:
    def __reduce__(self):
        return (_restore, (3.0,))

pool = process_pool(1)
pool.submit(slow, 0.0).result()  # the worker is up
(pid,) = list(pool._processes)
future = pool.submit(slow, Slow())
time.sleep(1.0)
os.kill(pid, signal.SIGINT)  # what Ctrl-C does to every process of the terminal's group
time.sleep(0.5)
print("worker alive:", pool._processes.get(pid) is not None and pool._processes[pid].is_alive())
pool.shutdown(wait=True, cancel_futures=True)
"""


def test_ctrl_c_in_a_worker_reading_its_next_job_prints_no_traceback() -> None:
    done = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=60,
                          check=False)  # fmt: skip
    assert "Traceback" not in done.stderr, done.stderr
    assert "KeyboardInterrupt" not in done.stderr
    assert "worker alive: False" in done.stdout  # it did stop

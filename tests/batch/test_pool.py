"""The batch commands' process pool: Ctrl-C is the parent's, which ends the workers at once."""

from __future__ import annotations

import subprocess
import sys

WORKER_SIGINT = """
import os, signal, time
from ftlog.batch.pool import process_pool

def slow(seconds):
    time.sleep(seconds)
    return seconds

def _restore(seconds):  # unpickling the job takes a while: Ctrl-C lands in the worker's queue read
    time.sleep(seconds)
    return seconds

class Slow:
    def __reduce__(self):
        return (_restore, (1.5,))

pool = process_pool(1)
pool.submit(slow, 0.0).result()  # the worker is up
(pid,) = list(pool._processes)
future = pool.submit(slow, Slow())
time.sleep(0.5)
os.kill(pid, signal.SIGINT)  # what Ctrl-C does to every process of the terminal's group
print("result:", future.result(timeout=30))
print("worker alive:", pool._processes[pid].is_alive())
pool.shutdown(wait=True)
"""

PARENT_SIGINT = """
import os, signal, threading, time
from ftlog.batch.pool import pool_of

def slow(seconds):
    time.sleep(seconds)
    return seconds

started = time.monotonic()
threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT)).start()
try:
    with pool_of(2) as pool:
        workers = None
        futures = [pool.submit(slow, 60.0) for _ in range(4)]
        time.sleep(0.3)
        workers = list(pool._processes.values())
        for future in futures:
            future.result()
except KeyboardInterrupt:
    print("interrupted after", round(time.monotonic() - started, 1))
    print("workers alive:", sum(p.is_alive() for p in workers))
"""


def _run(script: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=90,
                          check=False)  # fmt: skip


def test_a_worker_ignores_ctrl_c_even_while_reading_its_next_job() -> None:
    done = _run(WORKER_SIGINT)
    assert "Traceback" not in done.stderr, done.stderr
    assert "result: 1.5" in done.stdout  # the job went on: Ctrl-C is the parent's to act on
    assert "worker alive: True" in done.stdout


def test_ctrl_c_in_the_parent_kills_the_workers_at_once() -> None:
    done = _run(PARENT_SIGINT)
    assert "Traceback" not in done.stderr, done.stderr
    assert "workers alive: 0" in done.stdout, done.stdout + done.stderr
    seconds = float(done.stdout.split("interrupted after")[1].split()[0])
    assert seconds < 30.0  # not after the 60 s jobs (a bound on the event, not on the machine's speed)

"""One place chooses where a batch's tasks run: here, this machine's pool, or an executor."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import pytest

from ftlog.batch.engine import run_all


def _square(x: int) -> int:
    return x * x


def _pid(_: int) -> int:
    return os.getpid()


def _die_on_three(x: int) -> int:
    if x == 3:
        os._exit(1)  # the worker process dies, as an OOM kill does
    return x


def _lost(item: int, why: str) -> str:
    return f"{item}: {why}"


def test_one_job_runs_here_and_raises_as_a_call_does() -> None:
    assert list(run_all(_square, range(5), _lost, jobs=1)) == [0, 1, 4, 9, 16]
    assert set(run_all(_pid, range(3), _lost, jobs=1)) == {os.getpid()}
    with pytest.raises(ZeroDivisionError):
        list(run_all(lambda x: 1 // x, [1, 0], _lost, jobs=1))


def test_a_pool_gives_results_in_item_order_from_other_processes() -> None:
    assert list(run_all(_square, range(20), _lost, jobs=2)) == [x * x for x in range(20)]
    assert os.getpid() not in set(run_all(_pid, range(4), _lost, jobs=2))


def test_a_task_whose_worker_died_is_that_items_loss_not_the_batchs() -> None:
    got = list(run_all(_die_on_three, range(5), _lost, jobs=2))
    assert got[:3] == [0, 1, 2]
    assert isinstance(got[3], str)
    assert got[3].startswith("3: ")


def test_an_executor_given_runs_every_task() -> None:
    with ThreadPoolExecutor(2) as pool:
        assert list(run_all(_square, range(6), _lost, executor=pool)) == [x * x for x in range(6)]
    with pytest.raises(Exception, match="cannot run tasks on a str"):
        list(run_all(_square, range(2), _lost, executor="local"))

"""Where a batch's tasks run, chosen in one place: here, this machine's process pool, or a Dask cluster."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar

from ftlog.batch.cluster import engine_of, results_in_order
from ftlog.batch.pool import pool_of

T = TypeVar("T")


def run_all(
    task: Callable[[T], Any],
    items: Iterable[T],
    on_lost: Callable[[T, str], Any],
    *,
    jobs: int | None = None,
    executor: object | None = None,
    size: Callable[[T], int] | None = None,
) -> Iterator[Any]:
    """Yield `task(item)` for every item, in item order, wherever the options say it runs.

    With `executor` (a `concurrent.futures.Executor` or a Dask `distributed.Client`) each item is
    its task there; else in this process when one job or one item, else in a pool of `jobs`
    processes (None: every core). A task lost on a pool or a cluster (its worker died) yields
    `on_lost(item, why)`; in this process a task's error is raised, as any call's is.
    """
    work = list(items)
    if executor is not None:
        yield from results_in_order(engine_of(executor), task, work, on_lost, size)
    elif len(work) <= 1 or jobs == 1:
        yield from map(task, work)
    else:
        with pool_of(min(jobs or os.cpu_count() or 1, len(work))) as pool:
            yield from results_in_order(pool, task, work, on_lost, size)


__all__ = ["run_all"]

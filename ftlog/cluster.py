"""Where the batch commands run: this machine's process pool, or a Dask cluster (--scheduler, --cluster)."""

from __future__ import annotations

import logging
import re
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor, Future
from contextlib import contextmanager
from typing import Any, TypeVar

from ftlog.errors import OptionsError

T = TypeVar("T")
INSTALL = "pip install 'ftlog[cluster]'"
LOCAL = re.compile(r"local:(\d+)")
CONNECT_TIMEOUT = "10s"  # a scheduler that does not answer within this is an error, not a hang


def _distributed() -> Any:  # noqa: ANN401 - the module
    try:
        import distributed  # noqa: PLC0415 - the cluster engine loads only when asked for
    except ImportError:
        raise OptionsError(f"running on a Dask cluster needs Dask distributed: {INSTALL}") from None
    return distributed


def workers_of(cluster: str) -> int:
    """Return N of a --cluster value `local:N`."""
    match = LOCAL.fullmatch(cluster.strip())
    if match is None or int(match.group(1)) < 1:
        raise OptionsError(
            f"--cluster {cluster!r}: give local:N, N worker processes on this machine (e.g. local:4)"
        )
    return int(match.group(1))


def engine_of(engine: object) -> object:
    """Return `engine` if tasks can run on it (a `concurrent.futures.Executor`, a `distributed.Client`)."""
    if isinstance(engine, Executor) or _is_client(engine):
        return engine
    kind = type(engine).__name__
    raise OptionsError(f"cannot run tasks on a {kind}: give an Executor or a distributed.Client")


def _is_client(engine: object) -> bool:
    return all(callable(getattr(engine, name, None)) for name in ("map", "gather", "submit", "get_executor"))


@contextmanager
def engine(scheduler: str | None = None, cluster: str | None = None) -> Iterator[object | None]:
    """Yield where the options say tasks run: None (the local pool), or a Client of a Dask cluster."""
    if scheduler and cluster:
        raise OptionsError("give --scheduler (an existing cluster) or --cluster (a new one), not both")
    if not scheduler and not cluster:
        yield None
        return
    distributed = _distributed()
    if cluster:
        workers = workers_of(cluster)
        with (
            distributed.LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                dashboard_address=None, silence_logs=logging.ERROR,
            ) as local,
            distributed.Client(local) as client,
        ):  # fmt: skip
            yield client
        return
    try:
        client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError) as exc:
        raise OptionsError(
            f"--scheduler {scheduler}: no Dask scheduler answered ({type(exc).__name__}); start one "
            "with `dask scheduler` or check the address (tcp://HOST:PORT)"
        ) from None
    with client:
        yield client


def lost(exc: BaseException) -> str:
    """Say why a task's result did not come back (its worker died too often, the cluster went away)."""
    name = type(exc).__name__
    if name == "KilledWorker":
        return "its worker died every time it ran (the task was retried on others); see the workers' logs"
    if name == "CancelledError":
        return "its task was cancelled (the cluster shut down or restarted)"
    if name == "BrokenProcessPool":
        return "a worker process died (out of memory?), and the pool with it; run it again with -j 1"
    return f"its task failed: {name}: {exc}"


def results_in_order(
    engine: object, task: Callable[[T], Any], items: Iterable[T], on_lost: Callable[[T, str], Any]
) -> Iterator[Any]:
    """Yield `task(item)` for every item, in item order, run on `engine`; a result lost gives `on_lost`.

    Tasks left when the caller stops early (Ctrl-C, an error) are cancelled.
    """
    work = list(items)
    if not isinstance(engine, Executor):
        yield from _on_dask(engine, task, work, on_lost)
        return
    futures: list[Future[Any]] = [engine.submit(task, item) for item in work]
    try:
        for item, future in zip(work, futures, strict=True):
            try:
                yield future.result()
            except Exception as exc:  # noqa: BLE001 - a lost task is that item's error, not the batch's
                yield on_lost(item, lost(exc))
    finally:
        for future in futures:
            future.cancel()


GATHER_AT_MOST = 256  # results fetched from the workers in one round trip


def _on_dask(
    client: Any,  # noqa: ANN401 - a distributed.Client
    task: Callable[[T], Any],
    work: list[T],
    on_lost: Callable[[T, str], Any],
) -> Iterator[Any]:
    """Yield the results of one Dask task per item, in item order.

    The tasks go in as one `map`; the results come back in runs: the next one waited for, and
    with it every following one already done, in one `gather` (a round trip per result would
    cost more than a small task).
    """
    distributed = _distributed()
    futures: list[Any] = client.map(task, work, pure=False)
    try:
        at = 0
        while at < len(futures):
            distributed.wait(futures[at])
            end = at + 1
            while end < len(futures) and end - at < GATHER_AT_MOST and futures[end].done():
                end += 1
            run = futures[at:end]
            good = [f for f in run if f.status == "finished"]
            got = iter(client.gather(good) if good else [])
            for item, future in zip(work[at:end], run, strict=True):
                if future.status == "finished":
                    yield next(got)
                else:
                    yield on_lost(item, lost(_exception_of(future)))
            futures[at:end] = [None] * (end - at)  # results let go on the workers
            at = end
    finally:
        client.cancel([f for f in futures if f is not None])


def _exception_of(future: Any) -> BaseException:  # noqa: ANN401 - a distributed.Future
    try:
        return future.exception() or RuntimeError(f"task {future.status}")
    except Exception as exc:  # noqa: BLE001 - a cancelled future raises its CancelledError here
        return exc


__all__ = ["engine", "engine_of", "lost", "results_in_order", "workers_of"]

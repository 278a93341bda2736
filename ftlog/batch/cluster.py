"""Where the batch commands run: this machine's process pool, or a Dask cluster (--scheduler, --cluster)."""

from __future__ import annotations

import logging
import re
import sys
import threading
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import Executor, Future
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, TypeVar

from ftlog.errors import FtlogError, OptionsError

T = TypeVar("T")
INSTALL = "pip install 'ftlog[cluster]'"
LOCAL = re.compile(r"local:(\d+)")
CONNECT_TIMEOUT = "10s"  # a scheduler that does not answer within this is an error, not a hang
ANSWER_WITHIN = 15.0  # s: connected and shaken hands with, or something else listens there
_tls: dict[str, str] = {}  # --tls-ca, --tls-cert, --tls-key: the Security given to --scheduler


def set_tls(ca: str | None = None, cert: str | None = None, key: str | None = None) -> None:
    """Use these TLS files (a CA, this client's certificate and key) for the cluster of --scheduler."""
    _tls.clear()
    _tls.update({k: v for k, v in (("ca", ca), ("cert", cert), ("key", key)) if v})


def _security(distributed: Any) -> Any:  # noqa: ANN401 - a distributed.Security
    """Return the Security for --scheduler: the TLS files given, else Dask's config (distributed.comm.tls)."""
    if not _tls:
        return distributed.Security()
    if "ca" not in _tls or ("cert" in _tls) != ("key" in _tls):
        raise OptionsError("--tls-ca is needed with TLS, and --tls-cert and --tls-key go together")
    return distributed.Security(
        tls_ca_file=_tls["ca"], tls_client_cert=_tls.get("cert"), tls_client_key=_tls.get("key"),
        require_encryption=True,
    )  # fmt: skip


def _connect(distributed: Any, scheduler: str) -> Any:  # noqa: ANN401 - the module, a Client
    """Return a Client of the scheduler at `scheduler`, or one line within ANSWER_WITHIN s.

    Dask's connect timeout ends at the TCP connection: a server that accepts and never speaks
    Dask's protocol (a web server, another program on the port) hangs the handshake for minutes.
    """
    security = _security(distributed)
    box: dict[str, Any] = {}

    def attempt() -> None:
        try:
            box["client"] = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT, security=security)
        except Exception as exc:  # noqa: BLE001 - said below, in one line
            box["error"] = exc

    thread = threading.Thread(target=attempt, name="ftlog-connect", daemon=True)
    thread.start()
    thread.join(ANSWER_WITHIN)
    if thread.is_alive():
        raise OptionsError(
            f"--scheduler {scheduler}: something listens there but did not answer as a Dask scheduler "
            f"within {ANSWER_WITHIN:.0f} s (another program on the port, or TLS needed: --tls-ca …)"
        )
    if "error" in box:
        exc = box["error"]
        raise OptionsError(
            f"--scheduler {scheduler}: no Dask scheduler answered ({type(exc).__name__}); start one "
            "with `dask scheduler` or check the address (tcp://HOST:PORT, tls://HOST:PORT with --tls-ca)"
        ) from None
    return box["client"]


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
        security = distributed.Security.temporary()  # TLS both ways: no other user can join or submit
        with (
            _local_cluster(distributed, workers_of(cluster), security) as local,
            distributed.Client(local, security=security) as client,
        ):
            yield client
        return
    for name in ("", ".client", ".core", ".comm", ".utils"):  # ftlog says what went wrong, in one line
        logging.getLogger(f"distributed{name}").setLevel(logging.CRITICAL)
    with _connect(distributed, str(scheduler)) as client:
        yield client


@contextmanager
def _local_cluster(distributed: Any, workers: int, security: Any) -> Iterator[Any]:  # noqa: ANN401
    """Start a LocalCluster of `workers` single-threaded processes on loopback, over TLS; stop it after.

    Its scheduler and workers listen on 127.0.0.1 only, speak TLS with certificates made for
    this run (`Security.temporary()`), and serve no dashboard: another user of the machine can
    neither connect a Client nor run code in ftlog's workers. (Dask opens an HTTP port in every
    process whatever it is told; here each has no route at all, every page a 404.)

    On Linux its first workers are forked from this process, which has ftlog imported: a worker
    is ready in 0.1 s where a spawned one takes a second (1000 small inputs: 1.2-1.3x the pool's
    time, not 1.7x). Only this process's main thread runs meanwhile, blocked in the start, so
    no lock is held across the fork; a worker restarted later (after a crash) is spawned.
    """
    import dask  # noqa: PLC0415

    method = "fork" if sys.platform.startswith("linux") else "spawn"
    settings = {
        "distributed.worker.multiprocessing-method": method,
        "distributed.worker.profile.enabled": False,  # a thread sampling the stack 100 times a second
        "distributed.scheduler.http.routes": [],  # no dashboard, no metrics, no info pages
        "distributed.worker.http.routes": [],
    }
    with dask.config.set(settings):
        local = distributed.LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
            dashboard_address="127.0.0.1:0", scheduler_kwargs={"dashboard": False},
            silence_logs=logging.CRITICAL, security=security, protocol="tls",
        )  # fmt: skip
    with local:
        yield local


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
    engine: object,
    task: Callable[[T], Any],
    items: Iterable[T],
    on_lost: Callable[[T, str], Any],
    size: Callable[[T], int] | None = None,
) -> Iterator[Any]:
    """Yield `task(item)` for every item, in item order, run on `engine`; a result lost gives `on_lost`.

    On an Executor each item is a task. On Dask small items go in packs (see `packs`; `size`
    gives an item's bytes), since a Dask task costs milliseconds of the scheduler's and
    workers' time. Tasks left when the caller stops early (Ctrl-C, an error) are cancelled.
    """
    work = list(items)
    if not isinstance(engine, Executor):
        yield from _on_dask(engine, task, work, on_lost, size)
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


PACK_BYTES = 16 << 20  # inputs smaller than this together go in one Dask task ...
PACK_AT_MOST = 32  # ... of this many at most
PACKS_PER_WORKER = 8  # and never so few tasks that a worker idles while another has a long queue
GATHER_AT_MOST = 64  # tasks whose results are fetched from the workers in one round trip


def packs(sizes: Sequence[int], workers: int) -> list[range]:
    """Split items (their sizes in bytes) into runs of consecutive ones, each one Dask task.

    A big item is a task of its own; small ones are packed up to PACK_BYTES or PACK_AT_MOST
    items, fewer when there are few items per worker. A pack is retried whole when its worker
    dies: its items' writes are idempotent (each to its own stage).
    """
    limit = max(1, min(PACK_AT_MOST, len(sizes) // (PACKS_PER_WORKER * max(1, workers))))
    out, start, total = [], 0, 0
    for i, item in enumerate(sizes):
        if i > start and (i - start >= limit or total + item > PACK_BYTES):
            out.append(range(start, i))
            start, total = i, 0
        total += item
    if start < len(sizes):
        out.append(range(start, len(sizes)))
    return out


@dataclass(frozen=True)
class _Raised:
    """An item's task raised inside its pack: the others of the pack still count."""

    error: str


def _run_pack(task: Callable[[T], Any], items: list[T]) -> list[Any]:
    out: list[Any] = []
    for item in items:
        try:
            out.append(task(item))
        except Exception as exc:  # noqa: BLE001 - reported as that item's error
            out.append(_Raised(f"its task failed: {type(exc).__name__}: {exc}"))
    return out


def _on_dask(
    client: Any,  # noqa: ANN401 - a distributed.Client
    task: Callable[[T], Any],
    work: list[T],
    on_lost: Callable[[T, str], Any],
    size: Callable[[T], int] | None,
) -> Iterator[Any]:
    """Yield the results of the items, in item order, from Dask tasks of packs of them.

    The tasks go in as one `map`; the results come back in runs: the next one waited for, and
    with it every following one already done, in one `gather` (a round trip per task would
    cost more than a small task). A pack lost to KilledWorker is submitted once more (`_killed`).
    """
    distributed = _distributed()
    workers = sum(client.nthreads().values()) or 1
    runs = packs([size(item) if size else 0 for item in work], workers)
    futures: list[Any] = client.map(_run_pack, [task] * len(runs), [[work[i] for i in r] for r in runs],
                                    pure=False)  # fmt: skip
    retried: set[int] = set()  # packs given a second try after a KilledWorker
    try:
        at = 0
        while at < len(futures):
            try:
                distributed.wait(futures[at])
            except (distributed.client.FuturesCancelledError, OSError) as exc:
                if client.status == "running":
                    raise
                raise FtlogError(
                    f"the Dask scheduler went away mid-run ({type(exc).__name__}); what had come back is "
                    "committed: start the scheduler again and run the same command, which does the rest"
                ) from None
            statuses = [f.status for f in futures[at : at + GATHER_AT_MOST]]  # one look: they change
            run = 0
            while run < len(statuses) and statuses[run] in TERMINAL:
                run += 1
            for j in range(run):  # a task killed with its workers, which may have been another's doing
                if statuses[j] == "error" and at + j not in retried and _killed(futures[at + j]):
                    again = [work[i] for i in runs[at + j]]
                    futures[at + j] = client.submit(_run_pack, task, again, pure=False)
                    retried.add(at + j)
                    run = j
                    break
            if run == 0:  # its worker died after it finished, or it goes again: wait for it
                continue
            batch, kinds = futures[at : at + run], statuses[:run]
            results = _gathered(client, [f for f, k in zip(batch, kinds, strict=True) if k == "finished"])
            for packed, future, kind in zip(runs[at : at + run], batch, kinds, strict=True):
                got = next(results) if kind == "finished" else None
                why = lost(got) if isinstance(got, BaseException) else None
                if kind != "finished":
                    why = lost(_exception_of(future))
                for k, i in enumerate(packed):
                    item = got[k] if why is None and got is not None else None
                    if why is not None:
                        yield on_lost(work[i], why)
                    elif isinstance(item, _Raised):
                        yield on_lost(work[i], item.error)
                    else:
                        yield item
            futures[at : at + run] = [None] * run  # results let go on the workers
            at += run
    finally:
        client.cancel([f for f in futures if f is not None])


TERMINAL = ("finished", "error", "cancelled")  # a Dask future's states that do not change again


def _gathered(client: Any, futures: list[Any]) -> Iterator[Any]:  # noqa: ANN401 - a distributed.Client
    """Yield the results of finished futures: one round trip, or one each (an exception for one lost)."""
    if not futures:
        return iter(())
    try:
        gathered: list[Any] = client.gather(futures)
        return iter(gathered)
    except Exception:  # noqa: BLE001 - a result lost with its worker: each future on its own, waited for
        out: list[Any] = []
        for future in futures:
            try:
                out.append(future.result())
            except Exception as exc:  # noqa: BLE001 - that pack's error
                out.append(exc)
        return iter(out)


def _killed(future: Any) -> bool:  # noqa: ANN401 - a distributed.Future
    """Return whether a task failed because the workers it ran on died (Dask's KilledWorker).

    Dask blames every task running on a worker when it dies: one that runs beside a task that
    kills its workers can reach the limit of deaths with it. Such a task gets one more try, on
    its own; the one that kills its workers dies again and is that item's error.
    """
    return type(_exception_of(future)).__name__ == "KilledWorker"


def _exception_of(future: Any) -> BaseException:  # noqa: ANN401 - a distributed.Future
    try:
        return future.exception() or RuntimeError(f"task {future.status}")
    except Exception as exc:  # noqa: BLE001 - a cancelled future raises its CancelledError here
        return exc


__all__ = ["engine", "engine_of", "lost", "packs", "results_in_order", "set_tls", "workers_of"]

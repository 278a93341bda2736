"""Batch conversion: walk inputs, read each through its converter in an Executor, write one dataset."""

from __future__ import annotations

import json
import os
import tempfile
import time
import traceback
import uuid
from collections.abc import Callable, Iterable, Iterator, Mapping
from concurrent.futures import Executor
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Any

from ftlog.batch.engine import run_all
from ftlog.converters import registry
from ftlog.converters.options import ReadOptions
from ftlog.core.parts import Parts
from ftlog.core.sameness import Seen, Signature, signature
from ftlog.core.schema import Trial
from ftlog.errors import FormatError, FtlogError
from ftlog.inputs import meta as metadata
from ftlog.inputs.folders import folder_topics
from ftlog.inputs.read import Input, find_inputs, passed_over, passes_over, stream_input_parts
from ftlog.inputs.spec import ReadSpec
from ftlog.store.dataset import RRD, SUFFIX, Dataset, file_name, index_row
from ftlog.store.location import open_dataset
from ftlog.store.recovery import STAGE as LOCAL_STAGE
from ftlog.store.recovery import remove_if_empty, remove_own
from ftlog.store.remote import STAGE, RemoteDataset, StoreError, filesystem, is_url, run_host

COMMIT_EVERY = 1.0  # s: finished inputs are committed together (an index rewrite each), this often


@dataclass
class InputResult:
    """What became of one input: the trials written (their index rows) or the error."""

    path: str
    rows: list[dict[str, Any]] = field(default_factory=list)
    error: str | None = None
    detail: str | None = None  # a traceback, for --debug, when the error is a bug
    passed_over: str | None = None  # a folder's .txt that is no recording: why, in the skipped list
    signatures: list[Signature] = field(default_factory=list)  # of its trials: to tell copies (sameness)
    same_as: str | None = None  # an earlier input of the run holds its samples: nothing written for it
    fatal: bool = False  # the object store the run writes to failed: no later input can be committed

    @property
    def ok(self) -> bool:
        """Return True when the input was converted."""
        return self.error is None


@dataclass
class ConvertReport:
    """The outcome of a conversion: one result per input, plus files passed over in folders."""

    out: Path | str  # a folder, or a URL
    results: list[InputResult] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)  # about the run as a whole, printed once

    @property
    def ok(self) -> bool:
        """Return True when every input was converted."""
        return all(r.ok for r in self.results)

    @property
    def failed(self) -> list[InputResult]:
        """Return the inputs that failed."""
        return [r for r in self.results if not r.ok]

    def rows(self) -> list[dict[str, Any]]:
        """Return the index rows of every trial written."""
        return [row for r in self.results for row in r.rows]


@dataclass(frozen=True)
class Job:
    """One input to convert: everything a worker process needs, picklable."""

    source: Input
    stage: Path  # a hidden folder inside the dataset where the worker writes its trial files
    spec: ReadSpec
    sink: str = "parquet"  # what each trial becomes: a Parquet trial file, or a Rerun recording (rrd)
    store: str | None = None  # a dataset at a URL: `stage` is a key prefix in its object store

    @property
    def path(self) -> Path:
        """Return the input's path."""
        return self.source.path


def convert(
    paths: Iterable[Path | str],
    out: Path | str,
    *,
    format: str | None = None,  # noqa: A002 - the option is called --format
    options: ReadOptions | Mapping[str, Any] | None = None,
    meta: metadata.MetaSpec | None = None,
    executor: Executor | object | None = None,  # or a distributed.Client
    jobs: int | None = None,
    on_start: Callable[[int], None] | None = None,
    on_result: Callable[[InputResult], None] | None = None,
    sink: str = "parquet",
) -> ConvertReport:
    """Convert inputs (files, folders) into the dataset folder `out`; return what happened.

    Each input is read and written by one task of `executor`: a local process pool by default,
    or any `concurrent.futures.Executor`, or a Dask `distributed.Client` (whose workers must see
    the inputs and `out` at the same paths). A task whose worker died is run again elsewhere.
    One bad input does not stop the others: its error is in the report. Workers write into
    hidden stage folders; their files are moved into place as each input finishes, and the
    index is updated at the end. `on_start(n)` is told the number of inputs, `on_result` each
    result as it comes. With `sink="rrd"` each trial becomes a Rerun recording `ID.rrd` in
    `out` instead (the index lists them): the workers log them as they read, so no trial is
    written twice.
    """
    if format is not None:
        registry.get(format)  # an unknown format is a usage error, before any work
    spec = ReadSpec(format=format, options=ReadOptions.of(options), meta=meta or metadata.MetaSpec())
    found, skipped = find_inputs(paths, spec)
    remote = is_url(out)
    if not remote:
        target = Path(out).resolve()
        found = [s for s in found if s.url or not s.path.resolve().is_relative_to(target)]  # not the output
    created = not remote and not Path(out).exists()
    dataset = open_dataset(out, create=True)
    report = ConvertReport(out=dataset.root, skipped=skipped)
    if not found:
        if created and isinstance(dataset, Dataset):
            remove_if_empty(dataset.root)
        return report
    existing = {str(r["id"]): str(r["source_file"]) for r in dataset.index().to_pylist()}
    run = f"{os.getpid()}-{uuid.uuid4().hex[:8]}-"
    if isinstance(dataset, RemoteDataset):
        dataset.remove_stale_stages()  # what killed runs of this machine left in the store
        run = f"{run_host()}-{run}"
        todo = [Job(source, Path(f"{dataset.path}/{STAGE}/{run}{i}"), spec, sink, store=dataset.url)
                for i, source in enumerate(found)]  # fmt: skip
    else:
        todo = [
            Job(source, dataset.root / f"{LOCAL_STAGE}{run}{i}", spec, sink) for i, source in enumerate(found)
        ]
    if on_start is not None:
        on_start(len(todo))
    made: dict[str, str] = {}
    pending: list[tuple[Job, InputResult]] = []
    held = Seen()  # each trial taken so far: its input, its samples

    def commit() -> (
        None
    ):  # the inputs' trial files and their index rows, under the lock: what is listed is whole
        _commit(pending, dataset, existing, made)
        report.results.extend(result for _, result in pending)
        pending.clear()

    try:
        last = time.monotonic()
        for job, result in zip(todo, _run(todo, executor, jobs), strict=True):
            if result.passed_over is not None:
                report.skipped.append(result.passed_over)
            elif _copy_of_earlier(result, held, report):
                report.results.append(result)
            else:
                pending.append((job, result))
            if on_result is not None:
                on_result(result)
            if result.fatal:
                raise StoreError(str(result.error))
            if time.monotonic() - last > COMMIT_EVERY:  # at most this much work is lost to a crash
                commit()
                last = time.monotonic()
        commit()
        _same_topic_per_folder(todo, report, dataset, existing, made)
    finally:
        for job in todo:
            _discard(job)
        if isinstance(dataset, Dataset):
            remove_own(dataset.root)  # an index write cut short by Ctrl-C leaves no temporary file
            if created and not report.rows():  # nothing converted: no empty folder of ours left behind
                remove_if_empty(dataset.root)  # (never what another run committed there meanwhile)
    return report


def _copy_of_earlier(result: InputResult, held: Seen, report: ConvertReport) -> bool:
    """Return True (and say so once) when an earlier input of the run holds every sample of this one."""
    if not result.ok:
        return False
    earlier = held.copy_of(result.signatures)
    if earlier is None:
        held.add(result.path, result.signatures)
        return False
    samples = sum(int(numbers[0]) for _, numbers in result.signatures)
    report.notes.append(
        f"{Path(result.path).name} holds the same {samples} samples as {Path(earlier).name} (an export or "
        f"copy of it): written once, from {Path(earlier).name}; convert it on its own to keep both"
    )
    result.rows, result.same_as = [], earlier
    return True


def _same_topic_per_folder(
    todo: list[Job],
    report: ConvertReport,
    dataset: Dataset | RemoteDataset,
    existing: dict[str, str],
    made: dict[str, str],
) -> None:
    """Re-convert the bags of a folder whose F/T topic differs from the one most of the folder's took."""
    jobs = {str(job.path): job for job in todo}
    chosen = {}
    for r in report.results:
        if r.ok and r.rows and jobs[str(r.path)].source.options.wrench_topic is None:
            topic = json.loads(r.rows[0]["meta"])["user"].get("wrench_topic")
            if topic is not None:  # a bag's choice (a CSV has none)
                chosen[str(r.path)] = str(topic)
    switch = folder_topics(chosen)
    for result_index, result in enumerate(list(report.results)):
        topic = switch.get(result.path)
        if topic is None:
            continue
        job = jobs[result.path]
        options = job.source.options.but(wrench_topic=topic)
        redo = replace(job, source=replace(job.source, options=options),
                       stage=job.stage.with_name(job.stage.name + "-topic"))  # fmt: skip
        again = convert_one(redo)
        if not again.ok:
            continue  # the topic is not in this file (or not readable): the file keeps its own choice
        for row in result.rows:
            made.pop(row["id"], None)
        _commit([(redo, again)], dataset, existing, made)
        _discard(redo)
        report.results[result_index] = again
        report.notes.append(
            f"{Path(result.path).name}: F/T topic {topic} taken, as for most files of its folder "
            f"(the ranking alone chose {chosen[result.path]})"
        )


def _commit(
    pending: list[tuple[Job, InputResult]],
    dataset: Dataset | RemoteDataset,
    existing: dict[str, str],
    made: dict[str, str],
) -> None:
    """Commit the workers' staged files into the dataset, unless their ids clash with others'.

    Each result's rows come back with the file names they were committed under (a name another
    trial of the dataset holds is never taken: see ftlog.store.journal).
    """
    root = dataset.root
    staged: list[tuple[Any, dict[str, Any]]] = []
    for job, result in pending:
        if result.ok:
            for row in result.rows:
                source = str(row["source_file"])
                if row["id"] in made:
                    result.error = (
                        f"{job.path}: trial id {row['id']!r} was also made from "
                        f"{made[row['id']]}; convert this input on its own with --meta id=NEW, or rename "
                        "one file"
                    )
                elif existing.get(row["id"], source) != source:
                    result.error = (
                        f"{job.path}: trial id {row['id']!r} is already in {root} "
                        f"from {existing[row['id']]}; pass --meta id=NEW or convert "
                        "into another folder"
                    )
        if not result.ok:
            result.rows = []
            continue
        for row in result.rows:
            staged.append(
                (job.stage / row["file"] if job.store is None else f"{job.stage}/{row['file']}", row)
            )
            made[row["id"]] = str(job.path)
    if not staged:
        return
    committed = {str(row["id"]): row for row in dataset.commit(staged)}
    for _, result in pending:
        result.rows = [committed.get(str(row["id"]), row) for row in result.rows]


def _discard(job: Job) -> None:
    """Remove what is left of a job's stage (its files not moved: clashes, an interrupted run)."""
    if job.store is not None:
        fs, _ = filesystem(job.store)
        if fs.exists(str(job.stage)):
            fs.rm(str(job.stage), recursive=True)
        return
    if job.stage.is_dir():
        for child in job.stage.iterdir():
            child.unlink()
        job.stage.rmdir()


def _run(todo: list[Job], executor: Executor | object | None, jobs: int | None) -> Iterable[InputResult]:
    def gone(job: Job, why: str) -> InputResult:
        return InputResult(path=str(job.path), error=f"{job.path}: {why}")

    yield from run_all(convert_one, todo, gone, jobs=jobs, executor=executor, size=_bytes)  # in input order


def _bytes(job: Job) -> int:
    """Return an input's size on disk (a bag folder's files summed), what packs small ones into a task."""
    try:
        files = [p for p in job.path.rglob("*") if p.is_file()] if job.path.is_dir() else [job.path]
        return sum(p.stat().st_size for p in files)
    except OSError:
        return 0


def _write_rrd(stage: Path, trial: Trial | Parts) -> dict[str, Any]:
    """Write one trial as a Rerun recording in the stage folder; return its index row."""
    from ftlog.view.rrdfiles import save_rrd, save_rrd_parts  # noqa: PLC0415 - rerun loads only for this sink

    if isinstance(trial, Parts):
        path = save_rrd_parts(trial, stage, lambda meta: file_name(meta.id).removesuffix(SUFFIX) + RRD)
        return index_row(trial.summary, path.name, samples=trial.samples)
    name = file_name(trial.meta.id).removesuffix(SUFFIX) + RRD
    save_rrd(trial, stage / name)
    return index_row(trial, name)


@contextmanager
def _stage_of(job: Job) -> Iterator[Path]:
    """Yield the local folder a job writes trial files into: its stage, or a scratch one to upload from."""
    if job.store is None:
        job.stage.mkdir(exist_ok=True)
        yield job.stage
        return
    with tempfile.TemporaryDirectory(prefix="ftlog-stage-") as scratch:
        yield Path(scratch)


def convert_one(job: Job) -> InputResult:
    """Convert one input into trial files in its stage folder; never raises."""
    result = InputResult(path=str(job.path))
    try:
        with _stage_of(job) as stage:
            write = Dataset(stage).write_file if job.sink == "parquet" else partial(_write_rrd, stage)
            for trial in stream_input_parts(
                job.source, job.spec
            ):  # one by one, none held while the next is made
                result.rows.append(row := write(trial))  # a long trial in parts: written as they are read
                if not job.source.in_dataset:  # a dataset's trials are all its own: never taken for copies
                    result.signatures.append(signature(trial))
                del trial
                if job.store is not None:  # up into the store's stage, the local copy let go
                    RemoteDataset(job.store).put_file(stage / row["file"], f"{job.stage}/{row['file']}")
                    (stage / row["file"]).unlink()
    except FormatError as exc:
        if passes_over(job.source, exc):
            result.passed_over = passed_over(job.source, exc)
        else:
            result.error = str(exc)
    except StoreError as exc:  # the store is gone: the run stops (the inputs after it would fail alike)
        result.error = str(exc)
        result.fatal = True
    except FtlogError as exc:
        result.error = str(exc)
    except Exception as exc:  # noqa: BLE001 - a bug in one input must not stop the batch
        result.error = f"internal error on {job.path}: {type(exc).__name__}: {exc}"
        result.detail = traceback.format_exc()
    return result


__all__ = ["COMMIT_EVERY", "ConvertReport", "InputResult", "Job", "convert", "convert_one"]

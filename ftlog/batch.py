"""Batch conversion: walk inputs, read each through its converter in an Executor, write one dataset."""

from __future__ import annotations

import os
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ftlog import meta as metadata
from ftlog.converters import registry
from ftlog.dataset import INDEX, Dataset
from ftlog.errors import FtlogError, OptionsError
from ftlog.pose import relative_to_hole
from ftlog.schema import Trial

# Files beside recordings that are no recordings: sidecars, docs, scripts; passed over quietly.
QUIET = {".json", ".yaml", ".yml", ".md", ".rst", ".py"}
STAGE_PREFIX = ".stage-"
# Endings shared with prose and other data: in folders, such files must pass a probe first.
WEAK_SUFFIXES = {".txt", ".dat", ".data"}
# Name endings of a wrench file and of the pose file recorded beside it.
WRENCH_WORDS = ("wrench", "wrenches", "ft", "forcetorque", "force_torque", "forces")
POSE_WORDS = ("pose", "poses", "orientation", "orientations", "position", "positions", "tf")


@dataclass
class InputResult:
    """What became of one input: the trials written (their index rows) or the error."""

    path: str
    rows: list[dict[str, Any]] = field(default_factory=list)
    error: str | None = None
    detail: str | None = None  # a traceback, for --debug, when the error is a bug

    @property
    def ok(self) -> bool:
        """Return True when the input was converted."""
        return self.error is None


@dataclass
class ConvertReport:
    """The outcome of a conversion: one result per input, plus files passed over in folders."""

    out: Path
    results: list[InputResult] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)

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

    path: Path
    stage: Path  # a hidden folder inside the dataset where the worker writes its trial files
    id_base: str
    format: str | None
    options: Mapping[str, Any]
    meta: metadata.MetaSpec


def walk(paths: Iterable[Path | str]) -> tuple[list[Path], list[str]]:
    """Expand folders into the files a converter claims; return (inputs, files passed over)."""
    inputs: list[Path] = []
    skipped: list[str] = []
    for raw in paths:
        path = Path(raw)
        if not path.exists():
            raise OptionsError(f"{path}: no such file or folder")
        if path.is_file() or _is_folder_format(path):
            inputs.append(path)
            continue
        _walk_folder(path, inputs, skipped)
    return list(dict.fromkeys(inputs)), skipped


def _walk_folder(folder: Path, inputs: list[Path], skipped: list[str]) -> None:
    """Add the recordings below `folder`; a folder that is a recording (a ROS 2 bag) is one input."""
    for child in sorted(folder.iterdir()):
        if child.name.startswith("."):
            continue
        if child.is_dir():
            if _is_folder_format(child):
                inputs.append(child)
            else:
                _walk_folder(child, inputs, skipped)
            continue
        if child.name == INDEX and Dataset.is_dataset(child.parent):
            continue
        if registry.claims(child) and (
            child.suffix.lower() not in WEAK_SUFFIXES or registry.recognized(child)
        ):
            inputs.append(child)
        elif child.suffix.lower() not in QUIET:
            skipped.append(str(child))


def _is_folder_format(path: Path) -> bool:
    """Return True for a folder that is one recording itself (e.g. a ROS 2 bag)."""
    return path.is_dir() and any(c.probe(path) for c in registry.converters().values() if not c.suffixes)


def _root(stem: str, words: Sequence[str]) -> str | None:
    for word in words:
        for sep in ("_", "-", "."):
            if stem.lower().endswith(sep + word):
                return stem[: -len(word) - 1]
    return None


def pair_pose_files(inputs: Sequence[Path]) -> tuple[list[Path], dict[Path, Path]]:
    """Find pose files recorded beside wrench files ('x_wrench.csv' + 'x_orientations.csv').

    Return the inputs left to convert and, for each wrench file, its pose file.
    """
    pose_files: dict[tuple[Path, str], Path] = {}
    for path in inputs:
        root = _root(path.stem, POSE_WORDS)
        if root is not None and path.is_file():
            pose_files[(path.parent, root.lower())] = path
    pairs: dict[Path, Path] = {}
    for path in inputs:
        root = _root(path.stem, WRENCH_WORDS)
        if root is None:
            continue
        pose = pose_files.get((path.parent, root.lower()))
        text = registry.get("csv").suffixes
        if pose is not None and path.suffix.lower() in text and pose.suffix.lower() in text:
            pairs[path] = pose
    used = set(pairs.values())
    return [p for p in inputs if p not in used], pairs


def trial_ids(inputs: Sequence[Path]) -> list[str]:
    """Return the id base of each input: its stem, qualified by its folders where stems clash."""
    stems = [p.stem if p.is_file() else p.name for p in inputs]
    ids = list(stems)
    for i, stem in enumerate(stems):
        if stems.count(stem) > 1:
            parts = inputs[i].resolve().parts
            ids[i] = "-".join([*parts[-3:-1], stem])
    return ids


def convert(
    paths: Iterable[Path | str],
    out: Path | str,
    *,
    format: str | None = None,  # noqa: A002 - the option is called --format
    options: Mapping[str, Any] | None = None,
    meta: metadata.MetaSpec | None = None,
    executor: Executor | None = None,
    jobs: int | None = None,
    on_start: Callable[[int], None] | None = None,
    on_result: Callable[[InputResult], None] | None = None,
) -> ConvertReport:
    """Convert inputs (files, folders) into the dataset folder `out`; return what happened.

    Each input is read and written by one task of `executor` (a local process pool by default;
    any `concurrent.futures.Executor` such as a cluster's works). One bad input does not stop
    the others: its error is in the report. Workers write into hidden stage folders; their
    files are moved into place as each input finishes, and the index is updated at the end.
    `on_start(n)` is told the number of inputs, `on_result` each result as it comes.
    """
    if format is not None:
        registry.get(format)  # an unknown format is a usage error, before any work
    inputs, skipped = walk(paths)
    target = Path(out).resolve()
    inputs = [p for p in inputs if not p.resolve().is_relative_to(target)]  # never re-read the output
    dataset = Dataset.create(out)
    report = ConvertReport(out=dataset.root, skipped=skipped)
    if not inputs:
        return report
    existing = {str(r["id"]): str(r["source_file"]) for r in dataset.index().to_pylist()}
    spec = meta or metadata.MetaSpec()
    given = dict(options or {})
    pairs: dict[Path, Path] = {}
    if given.get("pose_file") is None and format in (None, "csv"):
        inputs, pairs = pair_pose_files(inputs)
    todo = []
    for i, (path, base) in enumerate(zip(inputs, trial_ids(inputs), strict=True)):
        job_options = {**given, "pose_file": pairs[path]} if path in pairs else given
        stage = dataset.root / f"{STAGE_PREFIX}{os.getpid()}-{i}"
        todo.append(Job(path, stage, base, format, job_options, spec))
    if on_start is not None:
        on_start(len(todo))
    made: dict[str, str] = {}
    try:
        for job, result in zip(todo, _run(todo, executor, jobs), strict=True):
            _commit(job, result, dataset.root, existing, made)
            report.results.append(result)
            if on_result is not None:
                on_result(result)
    finally:
        for job in todo:
            _discard(job.stage)
    dataset.update_index(report.rows())
    return report


def _commit(
    job: Job, result: InputResult, root: Path, existing: dict[str, str], made: dict[str, str]
) -> None:
    """Move a worker's staged files into the dataset, unless their ids clash with others'."""
    if result.ok:
        for row in result.rows:
            source = str(row["source_file"])
            if row["id"] in made:
                result.error = (
                    f"{job.path}: trial id {row['id']!r} was also made from "
                    f"{made[row['id']]}; pass --meta id=NEW or rename one file"
                )
            elif existing.get(row["id"], source) != source:
                result.error = (
                    f"{job.path}: trial id {row['id']!r} is already in {root} "
                    f"from {existing[row['id']]}; pass --meta id=NEW or convert "
                    "into another folder"
                )
    if not result.ok:
        result.rows = []
        return
    for row in result.rows:
        (job.stage / row["file"]).replace(root / row["file"])
        made[row["id"]] = str(job.path)


def _discard(stage: Path) -> None:
    if stage.is_dir():
        for child in stage.iterdir():
            child.unlink()
        stage.rmdir()


def _run(todo: list[Job], executor: Executor | None, jobs: int | None) -> Iterable[InputResult]:
    if executor is None and (len(todo) == 1 or jobs == 1):
        yield from (convert_one(job) for job in todo)
        return
    own = executor is None
    pool = executor or ProcessPoolExecutor(max_workers=min(jobs or os.cpu_count() or 1, len(todo)))
    try:
        futures: list[Future[InputResult]] = [pool.submit(convert_one, job) for job in todo]
        for future in futures:  # in input order: deterministic reports
            yield future.result()
    finally:
        if own:
            pool.shutdown(cancel_futures=True)


def read_trials(
    path: Path,
    *,
    format: str | None = None,  # noqa: A002 - the option is called --format
    options: Mapping[str, Any] | None = None,
    meta: metadata.MetaSpec | None = None,
    id_base: str | None = None,
) -> list[Trial]:
    """Read all trials of one input, with ids and user metadata applied."""
    fields = (meta or metadata.MetaSpec()).fields_for(path)
    given = dict(options or {})
    hole = given.pop("hole_pose", None)
    source_units = fields.pop("units", None)
    if isinstance(source_units, dict) and not given.get("units"):
        given["units"] = metadata.unit_map(source_units)
    raw = list(registry.read(path, format, **given))
    stem = path.stem if path.is_file() else path.name
    base = str(fields.pop("id", id_base or stem))
    trials = []
    for trial in raw:
        suffix = trial.meta.id[len(stem) :] if trial.meta.id.startswith(stem) else ("-" + trial.meta.id)
        changed = metadata.apply(trial.meta, fields).replaced(id=base + suffix)
        if changed.source.file == str(path):
            changed.source.file = str(path.resolve())
        if hole is not None:
            changed.user["hole_pose"] = list(hole)
            changed.source.notes.append(f"pose made relative to the hole at x,y,z,yaw = {hole}")
            trials.append(trial.with_columns(**relative_to_hole(trial.to_dict(), hole)).with_meta(changed))
        else:
            trials.append(trial.with_meta(changed))
    return trials


def convert_one(job: Job) -> InputResult:
    """Convert one input into trial files in its stage folder; never raises."""
    result = InputResult(path=str(job.path))
    try:
        trials = read_trials(
            job.path, format=job.format, options=job.options, meta=job.meta, id_base=job.id_base
        )
        job.stage.mkdir(exist_ok=True)
        result.rows = [Dataset(job.stage).write_file(trial) for trial in trials]
    except FtlogError as exc:
        result.error = str(exc)
    except Exception as exc:  # noqa: BLE001 - a bug in one input must not stop the batch
        result.error = f"internal error on {job.path}: {type(exc).__name__}: {exc}"
        result.detail = traceback.format_exc()
    return result

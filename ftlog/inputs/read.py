"""The one input layer: paths (files, folders, datasets) walked into sources, each read into trials.

Every command and `ftlog.load` read their inputs here, so whatever `convert` accepts the others
accept the same way: folders are walked (each real folder once, links to folders already seen
passed over), a dataset folder gives its trial files, a pose file recorded beside a wrench file
is paired with it, and clashing file stems get their folders in the trial id.
"""

from __future__ import annotations

import tempfile
import warnings
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ftlog.converters import registry
from ftlog.converters.options import ReadOptions
from ftlog.core.names import printable, without_userinfo
from ftlog.core.parts import Parts
from ftlog.core.plausible import checked
from ftlog.core.pose import relative_to_hole
from ftlog.core.sameness import Seen, signature
from ftlog.core.schema import Trial
from ftlog.errors import (
    BugError,
    DuplicateInputWarning,
    FormatError,
    FtlogError,
    NeedsOptionsError,
    OptionsError,
)
from ftlog.inputs import meta as metadata
from ftlog.inputs.folders import WEAK_SUFFIXES, folder_topics, pair_pose_files, trial_ids, walk
from ftlog.inputs.spec import ReadSpec
from ftlog.store.dataset import Dataset
from ftlog.store.remote import RemoteDataset, download, filesystem, is_url, list_inputs, read_trial_bytes
from ftlog.store.trialfile import read_trial


def read_trials(
    path: Path,
    *,
    format: str | None = None,  # noqa: A002 - the option is called --format
    options: ReadOptions | Mapping[str, Any] | None = None,
    meta: metadata.MetaSpec | None = None,
    id_base: str | None = None,
) -> list[Trial]:
    """Read all trials of one input, with ids and user metadata applied."""
    return list(stream_trials(path, format=format, options=options, meta=meta, id_base=id_base))


def stream_trials(
    path: Path,
    *,
    format: str | None = None,  # noqa: A002 - the option is called --format
    options: ReadOptions | Mapping[str, Any] | None = None,
    meta: metadata.MetaSpec | None = None,
    id_base: str | None = None,
) -> Iterator[Trial]:
    """Yield the trials of one input as the converter makes them, with ids and user metadata applied."""
    for trial in _stream(path, format, options, meta, id_base, parts=False):
        assert isinstance(trial, Trial)
        yield trial


def stream_parts(
    path: Path,
    *,
    format: str | None = None,  # noqa: A002 - the option is called --format
    options: ReadOptions | Mapping[str, Any] | None = None,
    meta: metadata.MetaSpec | None = None,
    id_base: str | None = None,
) -> Iterator[Trial | Parts]:
    """Yield the trials of one input as `stream_trials` does, a long one in parts (for a sink of parts)."""
    return _stream(path, format, options, meta, id_base, parts=True)


def _stream(
    path: Path,
    format: str | None,  # noqa: A002
    options: ReadOptions | Mapping[str, Any] | None,
    meta: metadata.MetaSpec | None,
    id_base: str | None,
    *,
    parts: bool,
) -> Iterator[Trial | Parts]:
    fields = (meta or metadata.MetaSpec()).fields_for(path)
    given = ReadOptions.of(options)
    hole = given.hole_pose  # the input layer's own: applied below, to every format
    source_units = fields.pop("units", None)
    if isinstance(source_units, dict) and not given.units:
        given = given.but(units=metadata.unit_map(source_units))
    raw = registry.read_parts(path, format, given) if parts else registry.read(path, format, given)
    stem = path.stem if path.is_file() else path.name
    base = str(fields.pop("id", id_base or stem))

    def finished(trial: Trial) -> Trial:
        suffix = trial.meta.id[len(stem) :] if trial.meta.id.startswith(stem) else ("-" + trial.meta.id)
        changed = metadata.apply(trial.meta, fields).replaced(id=printable(base + suffix))
        if changed.source.file == str(path):
            changed.source.file = str(path.resolve())
        changed.source.file = printable(changed.source.file)
        if hole is None:
            return trial.with_meta(changed)
        changed.user["hole_pose"] = list(hole)
        changed.source.notes.append(f"pose made relative to the hole at x,y,z,yaw = {hole}")
        return trial.with_columns(**relative_to_hole(trial.to_dict(), hole)).with_meta(changed)

    for trial in raw:
        if isinstance(trial, Parts):  # checked as a whole, from its summary, once every part has passed
            yield trial.map(finished, finish=lambda whole: checked(whole.summary, whole.samples).meta)
        else:
            yield checked(finished(trial))
        del trial  # not held while the next one is made (a long recording's trials one at a time)


@dataclass(frozen=True)
class Input:
    """One thing to read: a trial file of a dataset, or an input with its own options and id base."""

    path: Path
    in_dataset: bool = False
    id_base: str | None = None
    options: ReadOptions = field(default_factory=ReadOptions)  # the spec's, plus a paired pose file
    # Found in a folder with an ending prose and tables share (.txt, .dat): when it turns out to be no
    # recording, it is passed over and counted; a file named on the command line fails the run.
    optional: bool = False
    url: str | None = None  # on object storage: read from there (`path` is its key, for ids)
    beside: tuple[str, ...] = ()  # URLs of what its reading takes from its folder: its sidecar
    pose_url: str | None = None  # the pose file recorded beside it, on object storage


def find_inputs(paths: Iterable[Path | str], spec: ReadSpec | None = None) -> tuple[list[Input], list[str]]:
    """Return what to read of some paths, in order, and the files passed over in their folders."""
    spec = spec or ReadSpec()
    given = spec.options
    found: list[Input] = []
    skipped: list[str] = []
    plain: list[Path] = []
    named: set[Path] = set()

    def flush() -> None:
        inputs = list(plain)
        pairs: dict[Path, Path] = {}
        if given.pose_file is None and spec.format in (None, "csv"):
            inputs, pairs = pair_pose_files(inputs)
        for path, base in zip(inputs, trial_ids(inputs), strict=True):
            options = given.but(pose_file=pairs[path]) if path in pairs else given
            weak = path.suffix.lower() in WEAK_SUFFIXES and path not in named
            found.append(Input(path, id_base=base, options=options, optional=weak))
        plain.clear()

    for raw in paths:
        if is_url(raw):
            flush()
            found.extend(_remote_inputs(str(raw), given))
            continue
        path = Path(raw)
        if Dataset.is_dataset(path):
            flush()
            files = Dataset(path).index().column("file").to_pylist()
            found.extend(Input(Dataset(path).file_path(str(f)), in_dataset=True) for f in files)
            continue
        inputs, passed = walk([path])
        if path.is_file():
            named.add(path)
        seen = set(plain)  # an input named twice (a file and its folder) is read once
        plain.extend(i for i in dict.fromkeys(inputs) if i not in seen)
        skipped += passed
    flush()
    return found, skipped


def _remote_inputs(url: str, options: ReadOptions) -> list[Input]:
    """Return the inputs at a URL: a dataset's trials, or the recordings under it."""
    if RemoteDataset.is_dataset(url):
        dataset = RemoteDataset(url)
        files = dataset.index(columns=("file",)).column("file").to_pylist()
        return [Input(Path(str(f)), in_dataset=True, url=f"{dataset.url}/{f}") for f in files]
    urls, around = list_inputs(url, with_keys=True)
    if not urls:
        raise OptionsError(f"{without_userinfo(url)}: no recordings ftlog reads there")
    keys = {Path(without_userinfo(k).split("://", 1)[1]): k for k in around}
    by_path = {Path(without_userinfo(u).split("://", 1)[1]): u for u in urls}  # ids and names: no password
    paths = list(by_path)
    pairs: dict[Path, Path] = {}
    if options.pose_file is None:  # as in a local folder: 'x_wrench.csv' takes 'x_pose.csv'
        paths, pairs = pair_pose_files(paths, is_file=registry.claims)
    bases = trial_ids(paths, is_file=registry.claims)  # a key a converter claims is a file; else a bag folder
    found = []
    for path, base in zip(paths, bases, strict=True):
        candidates = metadata.sidecar_candidates(path, folder=not registry.claims(path))
        sidecar = next((keys[c] for c in candidates if c in keys), None)
        pose = by_path[pairs[path]] if path in pairs else None
        found.append(Input(path, id_base=base, options=options, url=by_path[path],
                           beside=(sidecar,) if sidecar else (), pose_url=pose))  # fmt: skip
    return found


def read_input(source: Input, spec: ReadSpec | None = None) -> list[Trial]:
    """Read the trials of one source (a dataset's trial as it is stored)."""
    return list(stream_input(source, spec))


def stream_input(source: Input, spec: ReadSpec | None = None) -> Iterator[Trial]:
    """Yield the trials of one source one at a time (a long recording's trials are never all held)."""
    if source.url is not None:
        yield from _stream_remote(source, spec)
        return
    if source.in_dataset:
        yield _given(read_trial(source.path), source.path, spec)
        return
    spec = spec or ReadSpec()
    yield from stream_trials(source.path, format=spec.format, options=source.options, meta=spec.meta,
                             id_base=source.id_base)  # fmt: skip


def stream_input_parts(source: Input, spec: ReadSpec | None = None) -> Iterator[Trial | Parts]:
    """Yield the trials of one source as `stream_input` does, a long local recording's in parts."""
    if source.url is not None or source.in_dataset:
        yield from stream_input(source, spec)
        return
    spec = spec or ReadSpec()
    yield from stream_parts(source.path, format=spec.format, options=source.options, meta=spec.meta,
                            id_base=source.id_base)  # fmt: skip


def _given(trial: Trial, path: Path, spec: ReadSpec | None) -> Trial:
    """Return a dataset's trial with the metadata the user gave applied (a replaced value is a WARNING).

    Only what was given: a stored trial carries its metadata, so no sidecar is looked for beside it
    (nor, on object storage, beside its key on this machine).
    """
    if spec is None or spec.meta is None or not spec.meta.given:
        return trial
    fields = spec.meta.fields_for(path, discover=False)
    fields.pop("id", None)  # a dataset's trials keep their ids (one id for all would clash)
    fields.pop("units", None)  # a reader's option: the stored trial is in SI units already
    return trial.with_meta(metadata.apply(trial.meta, fields)) if fields else trial


def _stream_remote(source: Input, spec: ReadSpec | None) -> Iterator[Trial]:
    """Read an input on object storage: a dataset's trial in place, a recording through a local copy."""
    assert source.url is not None
    if source.in_dataset:
        fs, key = filesystem(source.url)
        yield _given(read_trial_bytes(fs.cat_file(key), source.url), source.path, spec)
        return
    yielded, url = False, source.url
    with tempfile.TemporaryDirectory(prefix="ftlog-input-") as scratch:
        if source.pose_url is not None:  # the pose file beside it: read from a copy, as the option names one
            pose, _ = download(source.pose_url, Path(scratch) / "pose", ranged=False)
            source = replace(source, options=source.options.but(pose_file=pose))
        local, ranged = download(url, Path(scratch) / "ranged")
        _beside(source, local)
        try:
            for trial in _read_copy(source, local, spec, [s.note() for s in ranged]):
                yielded = True
                yield trial
        except FormatError:
            if not ranged or yielded:
                raise
            # the ranged copy lacked something the reader wanted: the whole object, once more
            local, _ = download(url, Path(scratch) / "whole", ranged=False)
            _beside(source, local)
            yield from _read_copy(source, local, spec, [])


def _beside(source: Input, local: Path) -> None:
    """Copy what an input at a URL takes from its folder (its sidecar) beside its local copy."""
    for url in source.beside:
        download(url, local if local.is_dir() else local.parent, ranged=False)


def _read_copy(source: Input, local: Path, spec: ReadSpec | None, notes: list[str]) -> Iterator[Trial]:
    """Read the local copy of an input at a URL; the trials name the URL as their source file."""
    assert source.url is not None
    for trial in stream_input(replace(source, path=local, url=None), spec):
        meta = trial.meta
        said = replace(meta.source, file=without_userinfo(source.url), notes=[*meta.source.notes, *notes])
        yield trial.with_meta(meta.replaced(source=said))


def iter_trials(paths: Iterable[Path | str], spec: ReadSpec | None = None) -> Iterator[Trial]:
    """Yield every trial of some paths (datasets, files, folders), one source at a time."""
    found, _ = find_inputs(paths, spec)
    for source in found:
        yield from read_input(source, spec)


def read_all(paths: Iterable[Path | str], spec: ReadSpec | None = None) -> list[Trial]:
    """Return every trial of some paths, in order; refuse paths that hold none."""
    paths = list(paths)
    found, skipped = find_inputs(paths, spec)
    by_input: dict[str, tuple[Input, list[Trial]]] = {}
    for source in found:
        try:
            by_input[str(source.path)] = (source, read_input(source, spec))
        except FormatError as exc:
            if not passes_over(source, exc):
                raise
            skipped.append(passed_over(source, exc))
    chosen = {
        path: str(got[0].meta.user.get("wrench_topic"))
        for path, (source, got) in by_input.items()
        if got and "wrench_topic" in got[0].meta.user and source.options.wrench_topic is None
    }
    switch = folder_topics(chosen)
    for path, (source, _) in list(by_input.items()):
        topic = switch.get(path)
        if topic is None:
            continue
        redo = replace(source, options=source.options.but(wrench_topic=topic))
        try:
            again = read_input(redo, spec)
        except FtlogError:
            continue  # the topic is not in this file: it keeps its own choice
        for trial in again:
            trial.meta.source.notes.append(
                f"F/T topic {topic} taken, as for most files of the folder "
                f"(the ranking alone chose {chosen[path]})"
            )
        by_input[path] = (redo, again)
    trials: list[Trial] = []
    held = Seen()
    for path, (source, got) in by_input.items():
        mine = [] if source.in_dataset else [signature(t) for t in got]  # a dataset's trials are all its own
        earlier = held.copy_of(mine)
        if earlier is None:
            held.add(path, mine)
            trials.extend(got)
            continue
        warnings.warn(
            f"{Path(path).name} holds the same {sum(len(t) for t in got)} samples as "
            f"{Path(earlier).name} (an export or copy of it): read once, from {Path(earlier).name}",
            DuplicateInputWarning,
            stacklevel=3,
        )
    if not trials:
        extra = f" ({len(skipped)} files passed over, first: {skipped[0]})" if skipped else ""
        raise OptionsError("no recordings ftlog reads in " + ", ".join(map(str, paths)) + extra)
    return trials


def passes_over(source: Input, exc: FormatError) -> bool:
    """Return True when a file that failed to read is passed over: found in a folder, and no recording."""
    return source.optional and not isinstance(exc, (BugError, NeedsOptionsError))


def passed_over(source: Input, exc: Exception) -> str:
    """Return how a folder's file that is no recording is listed among those passed over."""
    reason = str(exc).removeprefix(f"{source.path}: ")
    return f"{source.path} ({reason[:120]})"


__all__ = [
    "Input",
    "find_inputs",
    "iter_trials",
    "passes_over",
    "read_all",
    "read_input",
    "read_trials",
    "stream_input_parts",
    "stream_parts",
]  # fmt: skip

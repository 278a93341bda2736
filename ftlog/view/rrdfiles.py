"""Trials written as Rerun files: one, one in parts, a folder of them, several joined into one, atomically."""

from __future__ import annotations

import os
import re
import subprocess
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any

import rerun as rr
import rerun_bindings

from ftlog.core.heap import release
from ftlog.core.parts import Parts
from ftlog.core.schema import Trial, TrialMeta
from ftlog.errors import BugError, OptionsError
from ftlog.store.atomic import writable_file
from ftlog.store.recovery import remove_stale, scratch_folder, temp_prefix
from ftlog.view.entities import APPLICATION, trial_application
from ftlog.view.trial import Sender, log_trial
from ftlog.view.viewer import rerun_binary

ANSI = re.compile(r"\x1b\[[0-9;]*m")  # the colours of Rerun's log lines
LOG_PREFIX = re.compile(r"^\S+\s+(?:ERROR|WARN|INFO|DEBUG)\s+\S+:\s*")  # its time, level and module


@contextmanager
def layout_of(application: str, blueprint: Any) -> Iterator[Any]:  # noqa: ANN401 - a rerun BlueprintLike
    """Yield a layout as Rerun sends it (a memory sink's storage); its stream is ended after.

    Rerun's own way (`save(default_blueprint=…)`, `send_blueprint`) makes a blueprint stream
    that the memory sink it writes to holds, so it is never freed: in 0.41 and 0.47, two
    threads and about 1 MB for every recording written (4 000 threads for 2 000 trials in one
    .rrd). These are its steps, with the stream disconnected once its storage is taken.
    """
    stream = rr.RecordingStream._from_native(  # noqa: SLF001 - the stream Rerun's own helper makes
        rerun_bindings.new_blueprint(
            application_id=application, make_default=False, make_thread_default=False, default_enabled=True
        )
    )
    try:
        stream.set_time("blueprint", sequence=0)
        blueprint.to_blueprint()._log_to_stream(stream)  # noqa: SLF001
        yield stream.memory_recording().storage
    finally:
        stream.disconnect()


def let_go() -> None:
    """Free the recordings written and no longer referenced (their threads and buffers).

    A RecordingStream dropped by Python keeps its four threads until this sweep, which Rerun
    itself makes only in `rr.init`: without it a process writing a recording per trial grows
    by four threads and about 1 MB per trial. It flushes every recording still open first,
    then gives the freed heap back (`heap.release`), so every writer of .rrd files gets both.
    """
    # "Fork detected during flush": a pool worker forked from a process that had recordings of its
    # own, which are not its to flush; the worker's own then stay until it ends.
    with suppress(RuntimeError):
        rerun_bindings.flush_and_cleanup_orphaned_recordings()
    release()  # and the heap the trial's columns and their encoding used


def send_layout(rec: rr.RecordingStream, application: str, blueprint: Any) -> None:  # noqa: ANN401
    """Send a layout as the recording's default (`rec.send_blueprint`, without its leak)."""
    with layout_of(application, blueprint) as layout:
        rerun_bindings.send_blueprint(layout, make_active=False, make_default=True, recording=rec.to_native())


@contextmanager
def recording_file(
    path: Path | str,
    recording_id: str,
    blueprint: Any,  # noqa: ANN401 - a rerun Blueprint
    application: str = APPLICATION,
) -> Iterator[rr.RecordingStream]:
    """Yield a recording that streams to a temporary sibling of `path`, renamed to it when done.

    Rerun keeps one layout per application: each trial's recording goes under its own
    (`trial_application`), the overview under another, so that one file holds them all, each
    shown with its own layout.
    """
    path = writable_file(Path(path))
    if path.suffix != ".rrd":
        raise OptionsError(f"{path}: a Rerun recording must end in .rrd")
    rec = rr.RecordingStream(application, recording_id=recording_id)
    remove_stale(path.parent, ours_alone=True)  # the part files of runs killed while writing here
    tmp = path.with_name(f"{temp_prefix(path.name)}part.tmp")
    if blueprint is None:
        rec.save(tmp)
    else:
        with layout_of(application, blueprint) as layout:
            rerun_bindings.save(path=str(tmp), default_blueprint=layout, recording=rec.to_native())
    rec.send_recording_name(recording_id)  # the viewer lists it by its trial id, not by its start time
    try:
        yield rec
        rec.disconnect()
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)


def save_rrd(trial: Trial, path: Path | str, *, blueprint: str = "trial", listed: bool = False) -> Path:
    """Write one trial as an .rrd recording with its default blueprint, atomically.

    `listed`: it will be one of several recordings shown together (its layout lists them).
    """
    path = Path(path)
    from ftlog.blueprints import get  # noqa: PLC0415 - blueprints import this module's constants

    layout = get(blueprint, [trial], listed=listed)
    with recording_file(path, trial.meta.id, layout, trial_application(trial.meta.id)) as rec:
        log_trial(trial, rec, blueprint=None, wait=True)
    del rec
    let_go()
    return path


def save_rrd_parts(parts: Parts, folder: Path, name: Callable[[TrialMeta], str]) -> Path:
    """Write a trial given in parts as `folder/name(meta)`, an .rrd, part by part; return its path.

    Each part's columns are sent as they come (Rerun's writer encodes them on its own thread
    meanwhile); the layout, the path of the peg (thinned past a million points), the labels
    and the facts, which need the whole trial, are sent after the last part, from its summary.
    """
    from ftlog.blueprints import get  # noqa: PLC0415 - blueprints import this module's constants

    remaining = iter(parts)
    first = next(remaining)
    path = folder / name(first.meta)
    application = trial_application(first.meta.id)
    with recording_file(path, first.meta.id, None, application) as rec:
        sender = Sender(rec, wait=True)
        sender.send(first)
        del first  # held no longer than the parts after it
        for part in remaining:
            sender.send(part)
        whole = parts.summary
        if whole.meta.predictions:
            raise BugError("a trial read in parts carries predictions (only a dataset's trials do)")
        sender.finish(whole, parts.samples)
        send_layout(rec, application, get("trial", [whole]))
    del rec, sender  # the sender holds the recording too
    let_go()
    return path


def save_rrd_dir(trials: Iterable[Trial], folder: Path | str) -> list[Path]:
    """Write each trial as `folder/ID.rrd` (the folder is made); return the paths."""
    folder = Path(folder)
    from ftlog.core.names import NameBook  # noqa: PLC0415

    folder.mkdir(parents=True, exist_ok=True)
    names = NameBook()
    return [save_rrd(t, folder / f"{names.name(t.meta.id)}.rrd") for t in trials]


def save_rrds(trials: Sequence[Trial], path: Path | str, *, blueprint: str = "trial") -> Path:
    """Write several trials into one .rrd, one recording each (joined by `merge_rrds`)."""
    path = Path(path)
    if len(trials) == 1:
        return save_rrd(trials[0], path, blueprint=blueprint)
    if path.suffix != ".rrd":
        raise OptionsError(f"{path}: a Rerun recording must end in .rrd")
    with scratch_folder("rrd", path.parent) as folder:
        parts = [
            save_rrd(t, Path(folder) / f"{i:05d}.rrd", blueprint=blueprint, listed=True)
            for i, t in enumerate(trials)
        ]
        merge_rrds(parts, path)
    return path


def merge_rrds(parts: Sequence[Path], path: Path | str) -> Path:
    """Join .rrd (or .rbl) files into one at `path` (one moved there), atomically; the parts are used up.

    `rerun rrd filter` with nothing filtered joins them as a stream, in the order given (the
    viewer opens on the last recording) and in flat memory (305 MB for 4 M samples in eight
    trials, 313 MB for 16 M in 32): `rerun rrd merge` holds every recording to compact them
    (595 MB at 4 M) and orders them by its own hash. Both write a file `rerun rrd verify` passes.
    """
    path = writable_file(Path(path))
    if path.suffix not in (".rrd", ".rbl"):
        raise OptionsError(f"{path}: a Rerun recording must end in .rrd (a layout alone in .rbl)")
    if len(parts) == 1:
        Path(parts[0]).replace(path)
        return path
    merged = path.with_name(f"{temp_prefix(path.name)}merge.rrd")
    try:
        result = subprocess.run(  # noqa: S603 - the rerun CLI of the installed rerun-sdk
            [rerun_binary(), "rrd", "filter", *map(str, parts), "-o", str(merged)],
            capture_output=True,
            text=True,
            check=False,
            env={**os.environ, "RUST_LOG": "warn"},  # its ERROR lines, even where ftlog silenced Rerun's
        )
        lines = [ANSI.sub("", line).strip() for line in result.stderr.splitlines()]
        # Rerun's ERROR line says what it met (the last line only "check logs"); one is a failure too.
        errors = [line for line in lines if " ERROR " in f" {line} "]
        if result.returncode != 0 or errors:
            tail = (errors or lines)[-1:] or ["no message"]
            said = LOG_PREFIX.sub("", tail[0])
            raise OptionsError(f"rerun rrd filter (joining the recordings) failed: {said}")
        merged.replace(path)
    finally:
        merged.unlink(missing_ok=True)
    return path


__all__ = ["merge_rrds", "recording_file", "save_rrd", "save_rrd_dir", "save_rrd_parts", "save_rrds"]

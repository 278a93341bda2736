"""Batch segmentation: inputs split into units of work, segmented in parallel processes, in input order."""

from __future__ import annotations

import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ftlog.analysis.segment import align, apply, segmenter
from ftlog.batch.engine import run_all
from ftlog.core.schema import Trial
from ftlog.core.vocab import LOW_CONFIDENCE, MIN_CONFIDENCE, OK
from ftlog.errors import FtlogError
from ftlog.inputs.read import Input, find_inputs, read_input
from ftlog.inputs.spec import ReadSpec


@dataclass(frozen=True)
class Unit:
    """One thing a worker reads: a source (a dataset's trial file, an input file or bag) and how."""

    source: Input
    spec: ReadSpec

    @property
    def path(self) -> Path:
        """Return the source's path."""
        return self.source.path


@dataclass(frozen=True)
class Settings:
    """How to segment, and what to keep of the segmented trials."""

    method: str = "threshold"
    params: Mapping[str, Any] = field(default_factory=dict)
    keep: bool = False  # return the segmented trials (to write them)
    align: bool = False
    min_confidence: float = MIN_CONFIDENCE  # under it, a result with three phases is low-confidence


@dataclass
class UnitResult:
    """What came of one unit: a table row per trial (and the trials when kept), or an error."""

    path: str
    rows: list[dict[str, Any]] = field(default_factory=list)
    trials: list[Trial] = field(default_factory=list)
    error: str | None = None


def units_of(paths: Iterable[Path | str], spec: ReadSpec | None = None) -> tuple[list[Unit], list[str]]:
    """Return the units of some inputs (datasets split per trial), and what was passed over."""
    spec = spec or ReadSpec()
    found, skipped = find_inputs(paths, spec)
    return [Unit(source, spec) for source in found], skipped


def segment_unit(unit: Unit, settings: Settings) -> UnitResult:
    """Read and segment one unit; never raises (errors are reported in the result)."""
    result = UnitResult(path=str(unit.path))
    try:
        trials = read_input(unit.source, unit.spec)
        method = segmenter(settings.method, **settings.params)
        for trial in trials:
            found = method.fit(trial).predict()
            if found.status == OK and found.confidence < settings.min_confidence:
                found = replace(found, status=LOW_CONFIDENCE)  # never reported as a plain success
            result.rows.append(found.row())
            if settings.keep:
                done = apply(trial, found, params=method.params())
                result.trials.append(align(done) if settings.align and found.contact is not None else done)
    except FtlogError as exc:
        result.error = str(exc)
    except Exception as exc:  # noqa: BLE001 - a bug on one input must not stop the batch
        result.error = f"internal error on {unit.path}: {type(exc).__name__}: {exc}\n{traceback.format_exc()}"
    return result


def _one(args: tuple[Unit, Settings]) -> UnitResult:
    return segment_unit(*args)


def run(
    units: Sequence[Unit], settings: Settings, *, jobs: int | None = None,
    on_done: Callable[[UnitResult], None] | None = None, executor: object | None = None,
) -> Iterator[UnitResult]:  # fmt: skip
    """Yield the result of every unit, in unit order; with jobs > 1 in that many processes.

    `executor` (a `concurrent.futures.Executor` or a Dask `distributed.Client`) runs one task
    per unit instead; a unit whose task was lost (its worker died every time) has that error.
    """
    work = [(unit, settings) for unit in units]
    for result in _results(work, jobs, executor):
        if on_done:
            on_done(result)
        yield result


def _results(
    work: list[tuple[Unit, Settings]], jobs: int | None, executor: object | None
) -> Iterator[UnitResult]:
    gone = lambda item, why: UnitResult(path=str(item[0].path), error=f"{item[0].path}: {why}")  # noqa: E731
    yield from run_all(_one, work, gone, jobs=jobs or 1, executor=executor)


__all__ = ["Settings", "Unit", "UnitResult", "run", "segment_unit", "units_of"]

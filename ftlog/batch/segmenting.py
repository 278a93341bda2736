"""`ftlog segment` as a library call: inputs segmented where the options say, judged, written out."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace
from pathlib import Path

from ftlog.analysis.gate import Verdicts, judge, read_table, write_junit, write_table
from ftlog.analysis.segment import segmenter
from ftlog.batch.segmentation import Settings, UnitResult, run, units_of
from ftlog.core.schema import Trial
from ftlog.errors import OptionsError
from ftlog.inputs.spec import ReadSpec
from ftlog.store.dataset import Dataset


@dataclass
class Outputs:
    """Where a segmentation run writes: the phase table, a dataset, Rerun recordings, a JUnit report."""

    table: Path | None = None
    dataset: Path | None = None
    rrd_dir: Path | None = None
    junit: Path | None = None


@dataclass
class SegmentReport:
    """What a segmentation run found: each input's result, and the gate's verdicts on the rows."""

    results: list[UnitResult]
    verdicts: Verdicts

    @property
    def rows(self) -> list[dict[str, object]]:
        """Return the phase table's rows, one per trial, in input order."""
        return [row for r in self.results for row in r.rows]

    @property
    def trials(self) -> list[Trial]:
        """Return the segmented trials kept (to write them)."""
        return [t for r in self.results for t in r.trials]

    @property
    def failed(self) -> list[UnitResult]:
        """Return the inputs that could not be read or segmented."""
        return [r for r in self.results if r.error]


def segment_all(
    inputs: Iterable[Path | str], spec: ReadSpec, settings: Settings, outputs: Outputs | None = None, *,
    checks: bool = False, baseline: Path | None = None, tolerance: float = 0.02, jobs: int | None = None,
    executor: object | None = None, on_start: Callable[[int], None] | None = None,
    on_done: Callable[[UnitResult], None] | None = None,
) -> SegmentReport:  # fmt: skip
    """Segment every trial of some inputs, judge the rows (checks, a baseline), write the outputs asked for.

    Bad options and a baseline that does not read fail before any input is read. Inputs run in
    this machine's processes (`jobs`, default: one per input up to every core) or on `executor`.
    """
    outputs = outputs or Outputs()
    segmenter(settings.method, **settings.params)  # unknown parameters refused before any worker starts
    base = read_table(baseline) if baseline is not None else None
    for path in (outputs.table, outputs.junit):
        if path is not None and path.exists() and path.is_dir():
            raise OptionsError(f"{path} is a folder; give a file name")
    units, skipped = units_of(inputs, spec)
    if not units:
        raise OptionsError(
            "no inputs to segment" + (f" ({len(skipped)} files passed over)" if skipped else "")
        )
    if on_start is not None:
        on_start(len(units))
    settings = replace(settings, keep=outputs.dataset is not None or outputs.rrd_dir is not None)
    workers = jobs or min(len(units), os.cpu_count() or 1)
    results = list(run(units, settings, jobs=workers, on_done=on_done, executor=executor))
    rows = [row for r in results for row in r.rows]
    verdicts = judge(rows, checks=checks, min_confidence=settings.min_confidence, baseline=base,
                     tolerance=tolerance)  # fmt: skip
    report = SegmentReport(results, verdicts)
    if outputs.table is not None:
        write_table(report.rows, outputs.table)
    if outputs.dataset is not None:
        Dataset.create(outputs.dataset).write(report.trials)
    if outputs.rrd_dir is not None:
        from ftlog.view.rrdfiles import save_rrd_dir  # noqa: PLC0415 - rerun loads only when needed

        save_rrd_dir(report.trials, outputs.rrd_dir)
    if outputs.junit is not None:
        write_junit(report.verdicts.results, outputs.junit, name="ftlog segment")
    return report


__all__ = ["Outputs", "SegmentReport", "segment_all"]

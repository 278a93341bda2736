"""CSV converter: the paper's layout, rostopic echo -p, PlotJuggler exports and lab CSVs, by sniffing."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

from ftlog.converters.options import ReadOptions
from ftlog.core.schema import Trial
from ftlog.errors import FormatError, OptionsError

from .layout import describe_columns
from .plan import MAX_NOTED, plan_columns
from .sniff import sniff
from .table import BLOCK_COL, load_table
from .trials import TrialBuilder
from .values import PoseSource


class CsvConverter:
    """Delimited text files with F/T columns; the layout is found from the header."""

    name: str = "csv"
    suffixes: tuple[str, ...] = (".csv", ".tsv", ".txt", ".data", ".dat")
    accepts: frozenset[str] = frozenset({"column_map", "time_col", "rate", "units", "group", "pose_group",
                                         "pose_file", "trial_col", "columns", "pose_columns",
                                         "reorder"})  # fmt: skip

    def probe(self, path: Path) -> bool:
        """Return True for a text file with a consistent delimited or block layout."""
        if not path.is_file():
            return False
        try:
            sniff(path)
        except FormatError:
            return False
        return True

    def read(self, path: Path, options: ReadOptions) -> Iterator[Trial]:
        """Yield the trials of a CSV file (several when a trial column or blocks split it)."""
        columns, pose_file, pose_columns = options.columns, options.pose_file, options.pose_columns
        units = options.units
        sniffed = sniff(path)
        headed = bool(columns) and sniffed.header is not None  # --columns names headerless files only
        table, names, malformed, labels = load_table(path, sniffed, None if headed else columns)
        column_map = dict(options.column_map or {})
        if options.time_col:
            column_map["t"] = options.time_col
        trial_col = BLOCK_COL if sniffed.blocks else options.trial_col
        plan = plan_columns(path, names, table, column_map, options.group, options.pose_group, trial_col)
        if headed:
            plan.notes.append("--columns not used: the file has a header row (--map renames its columns)")
        if sniffed.preamble:
            plan.notes.append("preamble: " + " | ".join(s.strip() for s in sniffed.preamble))
        stated, rate = sniffed.rate, options.rate
        if rate is not None and stated is not None and not math.isclose(rate, stated, rel_tol=1e-3):
            plan.notes.append(
                f"WARNING: --rate {rate:g} Hz overrides the rate the file gives ({stated:g} Hz); "
                "leave --rate out to use the file's"
            )
        rate = rate or sniffed.rate
        unused = [n for n in names if n not in plan.needed() and n != BLOCK_COL]
        if unused:
            plan.notes.append(f"columns not used: {describe_columns(unused, MAX_NOTED)}")
        if pose_columns and not pose_file:
            raise OptionsError("--pose-columns names the columns of a --pose-file; give the file too")
        pose = PoseSource.from_file(pose_file, units or {}, pose_columns) if pose_file else None
        reorder = options.reorder
        builder = TrialBuilder(path, table, plan, dict(units or {}), rate, malformed, pose, reorder=reorder)
        for trial in builder.trials():
            label = labels.get(trial.meta.user.get("block", -1))
            if label is not None:
                trial.meta.labels["class"] = label
            yield trial


converter = CsvConverter()

__all__ = ["CsvConverter", "converter"]

"""The time axis every plot and lane of a layout shares: linked, and opening on the whole recording."""

from __future__ import annotations

import rerun.blueprint as rrb
import rerun.blueprint.components as rrbc
from rerun.encodings import TimeRange


def time_axis(duration: float | None = None, start: float = 0.0) -> rrb.TimeAxis:
    """Return a time axis linked across a layout's views, showing `start` … `start + duration` s if known."""
    if duration is None or not duration > 0:
        return rrb.TimeAxis(link=rrbc.LinkAxis.LinkToGlobal)
    shown = TimeRange(
        start=rrb.TimeRangeBoundary.absolute(seconds=float(start)),
        end=rrb.TimeRangeBoundary.absolute(seconds=float(start + duration)),
    )
    return rrb.TimeAxis(link=rrbc.LinkAxis.LinkToGlobal, view_range=shown)

"""The time axis every plot and lane of a layout shares: the same range, the whole recording."""

from __future__ import annotations

import rerun.blueprint as rrb
import rerun.blueprint.components as rrbc
from rerun.encodings import TimeRange


def time_axis(duration: float | None = None, start: float = 0.0) -> rrb.TimeAxis:
    """Return the time axis of a layout's plots and lanes: `start` … `start + duration` s when known.

    Every view gets the same range, so that they open on the same stretch, aligned. Rerun's
    global link ignores a view range (each view then opens on its own data), so it stands in
    only where the duration is not known.
    """
    if duration is None or not duration > 0:
        return rrb.TimeAxis(link=rrbc.LinkAxis.LinkToGlobal)
    shown = TimeRange(
        start=rrb.TimeRangeBoundary.absolute(seconds=float(start)),
        end=rrb.TimeRangeBoundary.absolute(seconds=float(start + duration)),
    )
    return rrb.TimeAxis(view_range=shown)

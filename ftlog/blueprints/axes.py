"""The axes of a layout's plots: one time axis shared by all, and room kept for a legend."""

from __future__ import annotations

from typing import Any

import numpy as np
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


# Room kept above a plot's curves for its legend, as a share of the data's span: the legend's three
# rows take about a sixth of a plot's height, and a push from 0 to -30 N leaves no corner free.
LEGEND_ROOM = 0.4


def legend_room(values: np.ndarray[Any, Any]) -> dict[str, Any]:
    """Return a TimeSeriesView's y axis and legend that keep room above `values`, its legend top-left in it.

    Nothing (Rerun's own range and legend) when no value is finite.
    """
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if not len(values):
        return {}
    low, high = float(values.min()), float(values.max())
    span = max(high - low, 1e-6)
    room = rrb.ScalarAxis(range=(low - 0.03 * span, high + LEGEND_ROOM * span))
    return {"axis_y": room, "plot_legend": rrb.PlotLegend(corner=rrb.Corner2D.LeftTop, visible=True)}

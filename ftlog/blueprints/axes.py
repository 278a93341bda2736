"""The axes of a layout's plots: one time axis shared by all, and room kept for a legend."""

from __future__ import annotations

from typing import Any

import numpy as np
import rerun.blueprint as rrb
import rerun.blueprint.components as rrbc


def time_axis() -> rrb.TimeAxis:
    """Return the time axis of a layout's plots and lanes: linked (zoom one, all follow), on the data.

    A fixed range belongs to one trial, and Rerun keeps one layout per application: linked
    axes with no range open on each recording's own data, whichever layout it is shown with.
    """
    return rrb.TimeAxis(link=rrbc.LinkAxis.LinkToGlobal)


def panels(*, listed: bool = False, timeline: str = "time") -> list[Any]:
    """Return a layout's side panels: collapsed, but the recordings' list where a file holds several.

    The time panel is on `timeline` (not `log_time`, which holds nothing of a trial's samples).
    """
    return [
        rrb.BlueprintPanel(state="expanded" if listed else "collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed", timeline=timeline),
    ]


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

"""The compare layout: a plot a channel, the chosen trials at their onsets; two trials' difference."""

from __future__ import annotations

from collections.abc import Sequence

import rerun.blueprint as rrb

from ftlog.core.schema import Trial
from ftlog.view.entities import COMPARE, COMPARE_DIFFERENCE

from .axes import panels, time_axis
from .overview import UNITS


def compare_blueprint(trials: Sequence[Trial]) -> rrb.Blueprint:
    """Return force (left) and torque (right) channels a plot each, the trials overlaid at onset.

    One colour a trial, named in one legend: Fz's, top right, above the push (in the other plots a
    legend covered the curves); with two trials a row of their difference (second minus first)
    beneath, its colours in its title. Linked time axes, 0 = onset.
    """
    axis = time_axis()
    hidden = rrb.PlotLegend(visible=False)
    key = rrb.PlotLegend(corner=rrb.Corner2D.RightTop, visible=True)

    def plot(channel: str) -> rrb.TimeSeriesView:
        name = f"{channel} ({UNITS[channel]}), 0 = contact onset" + (
            ": the trials' key" if channel == "Fz" else ""
        )
        legend = key if channel == "Fz" else hidden
        return rrb.TimeSeriesView(origin=f"{COMPARE}/{channel}", name=name, axis_x=axis, plot_legend=legend)

    columns = [rrb.Vertical(*[plot(c) for c in group]) for group in (("Fx", "Fy", "Fz"), ("Mx", "My", "Mz"))]
    top = rrb.Horizontal(*columns)
    if len(trials) != 2:
        return rrb.Blueprint(top, *panels())
    first, second = (t.meta.id for t in trials)
    kinds = ((("Fx", "Fy", "Fz"), "Force (N), x red"), (("Mx", "My", "Mz"), "Torque (N·m), x orange"))
    difference = rrb.Horizontal(*[
        rrb.TimeSeriesView(contents=[f"{COMPARE_DIFFERENCE}/{c}" for c in group], axis_x=axis,
                           plot_legend=hidden, name=f"{kind}, y green, z blue: {second} minus {first}")
        for group, kind in kinds
    ])  # fmt: skip
    return rrb.Blueprint(rrb.Vertical(top, difference, row_shares=[3, 1]), *panels())


__all__ = ["compare_blueprint"]

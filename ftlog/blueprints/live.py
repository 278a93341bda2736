"""The live layout: force and torque of the last seconds, phases and predictions as said, their confidence."""

from __future__ import annotations

import rerun as rr
import rerun.blueprint as rrb

from ftlog.view.entities import CONFIDENCE, FORCE, PHASE_LANE, PREDICTIONS, TORQUE

from .axes import panels

LIVE_WINDOW = 15.0  # s of the stream shown, up to the newest sample (a push and its approach)


def live_axis() -> rrb.TimeAxis:
    """Return the time axis every live plot and lane shares: the last LIVE_WINDOW s before the cursor.

    One range relative to the time cursor (which follows the newest data) keeps the panels on
    the same seconds as the stream grows.
    """
    start = rr.TimeRangeBoundary.cursor_relative(seconds=-LIVE_WINDOW)
    return rrb.TimeAxis(view_range=rr.TimeRange(start=start, end=rr.TimeRangeBoundary.cursor_relative()))


def live_blueprint(*, predictions: bool = False) -> rrb.Blueprint:
    """Return the layout of a live session (`predictions`: a model is running, its confidence shown)."""
    axis = live_axis()
    views: list[rrb.View] = [
        rrb.TimeSeriesView(origin=FORCE, name="Force (N), live", axis_x=axis),
        rrb.TimeSeriesView(origin=TORQUE, name="Torque (N·m), live", axis_x=axis),
        rrb.StateTimelineView(
            origin="/",
            contents=[PHASE_LANE, f"{PREDICTIONS}/**"],
            name="Phases and predictions, as decided",
            time_view=axis,
        ),
    ]
    shares = [3.0, 3.0, 1.2]
    if predictions:
        unit = rrb.ScalarAxis(range=(0.0, 1.05), zoom_lock=True)
        views.append(
            rrb.TimeSeriesView(origin=CONFIDENCE, name="Prediction confidence", axis_x=axis, axis_y=unit)
        )
        shares.append(1.3)
    return rrb.Blueprint(rrb.Vertical(*views, row_shares=shares), *panels())


__all__ = ["LIVE_WINDOW", "live_axis", "live_blueprint"]

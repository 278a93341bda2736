"""The live layout: force and torque as they land, phases and predictions as said, their confidence."""

from __future__ import annotations

import rerun.blueprint as rrb

from ftlog.view.entities import CONFIDENCE, FORCE, PHASE_LANE, PREDICTIONS, TORQUE

from .axes import panels, time_axis


def live_blueprint(*, predictions: bool = False) -> rrb.Blueprint:
    """Return the layout of a live session (`predictions`: a model is running, its confidence shown)."""
    # One linked axis on all the data so far: the plots fill their width from the first second
    # (a trailing window left most of it empty while the stream was young), and zoom together.
    axis = time_axis()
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


__all__ = ["live_blueprint"]

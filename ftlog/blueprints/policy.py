"""The policy layout: each push's force, the actions and their confidence, the peg step by step in 3D."""

from __future__ import annotations

from typing import Any

import numpy as np
import rerun.blueprint as rrb

from ftlog.view.entities import CONFIDENCE, FORCE, WORLD

from .axes import legend_room, panels, time_axis

ACTIONS = "policy"


def policy_blueprint(force: np.ndarray[Any, Any] | None = None) -> rrb.Blueprint:
    """Return the layout of a closed-loop episode recording (on the `time` timeline), opening on all of it.

    With the episode's `force` samples the force plot keeps room above them for its legend.
    """
    axis = time_axis()
    room = legend_room(force) if force is not None else {}
    unit = rrb.ScalarAxis(range=(0.0, 1.05), zoom_lock=True)
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.TimeSeriesView(origin=FORCE, name="Force of each push (N)", axis_x=axis, **room),
                rrb.StateTimelineView(origin=ACTIONS, name="Actions, one per push", time_view=axis),
                rrb.TimeSeriesView(origin=CONFIDENCE, name="Confidence", axis_x=axis, axis_y=unit),
                row_shares=[3, 1.5, 1.5],
            ),
            rrb.Spatial3DView(origin=WORLD, name="Peg and hole, step by step"),
            column_shares=[3, 2],
        ),
        *panels(),
    )

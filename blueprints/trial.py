"""The trial layout: force and torque series, the peg and hole in 3D, state lanes and the metadata."""

from __future__ import annotations

import rerun.blueprint as rrb

from ftlog.entities import CONFIDENCE, FORCE, LABELS, META, PHASE_LANE, PREDICTIONS, TORQUE, WORLD
from ftlog.schema import PHASE, Trial

from .axes import time_axis


def _lane_count(trial: Trial | None) -> int:
    """Return how many state lanes a trial has (room for four when the trial is not known)."""
    if trial is None:
        return 4
    return int(PHASE in trial) + len(trial.meta.labels) + len(trial.meta.predictions)


def trial_blueprint(trial: Trial | None = None) -> rrb.Blueprint:
    """Return the layout of one trial; views for what the trial lacks (pose, phases) are left out.

    Every plot and lane shares one time axis (zoom one, all follow) and opens on the whole trial.
    """
    axis = time_axis(trial.duration if trial is not None else None)
    left: list[rrb.View] = [
        rrb.TimeSeriesView(origin=FORCE, name="Force (N)", axis_x=axis),
        rrb.TimeSeriesView(origin=TORQUE, name="Torque (N·m)", axis_x=axis),
    ]
    left_shares = [3.0, 3.0]
    lanes = _lane_count(trial)
    if lanes:
        contents = [PHASE_LANE, f"{LABELS}/**", f"{PREDICTIONS}/**"]
        name = "Phases, labels and predictions"
        left.append(rrb.StateTimelineView(origin="/", contents=contents, name=name, time_view=axis))
        left_shares.append(max(1.2, 0.6 * lanes))  # every lane readable without scrolling
    right: list[rrb.View] = []
    right_shares: list[float] = []
    if trial is None or trial.has_pose:
        right.append(rrb.Spatial3DView(origin=WORLD, name="Peg and hole"))
        right_shares.append(3.0)
    if trial is None or trial.meta.predictions:
        unit = rrb.ScalarAxis(range=(0.0, 1.05), zoom_lock=True)
        right.append(
            rrb.TimeSeriesView(origin=CONFIDENCE, name="Prediction confidence", axis_x=axis, axis_y=unit)
        )
        right_shares.append(1.3)
    right.append(rrb.TextDocumentView(origin=META, name="Trial"))
    right_shares.append(2.0)
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(*left, row_shares=left_shares),
            rrb.Vertical(*right, row_shares=right_shares),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(state="collapsed"),
        collapse_panels=True,
    )

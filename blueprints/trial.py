"""The trial layout: force and torque series, the peg and hole in 3D, state lanes and the metadata."""

from __future__ import annotations

import rerun.blueprint as rrb

from ftlog.recording import CONFIDENCE, FORCE, LABELS, META, PHASE_LANE, PREDICTIONS, TORQUE, WORLD
from ftlog.schema import PHASE, Trial


def trial_blueprint(trial: Trial | None = None) -> rrb.Blueprint:
    """Return the layout of one trial; views for what the trial lacks (pose, phases) are left out."""
    series: list[rrb.View] = [
        rrb.TimeSeriesView(origin=FORCE, name="Force (N)"),
        rrb.TimeSeriesView(origin=TORQUE, name="Torque (N·m)"),
    ]
    has_states = trial is None or PHASE in trial or bool(trial.meta.labels) or bool(trial.meta.predictions)
    if has_states:
        lanes = [PHASE_LANE, f"{LABELS}/**", f"{PREDICTIONS}/**"]
        name = "Phases, labels and predictions"
        series.append(rrb.StateTimelineView(origin="/", contents=lanes, name=name))
    if trial is None or trial.meta.predictions:
        series.append(rrb.TimeSeriesView(origin=CONFIDENCE, name="Prediction confidence"))
    right: list[rrb.View] = []
    if trial is None or trial.has_pose:
        right.append(rrb.Spatial3DView(origin=WORLD, name="Peg and hole"))
    right.append(rrb.TextDocumentView(origin=META, name="Trial"))
    left = rrb.Vertical(*series, row_shares=[3, 3, 1.2, 1][: len(series)])
    return rrb.Blueprint(
        rrb.Horizontal(left, rrb.Vertical(*right, row_shares=[3, 2][: len(right)]), column_shares=[3, 2]),
        rrb.TimePanel(state="collapsed"),
        collapse_panels=True,
    )

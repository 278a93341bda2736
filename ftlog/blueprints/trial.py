"""The trial layout: force and torque series, the peg and hole in 3D, state lanes and the metadata."""

from __future__ import annotations

from typing import Any

import numpy as np
import rerun.blueprint as rrb

from ftlog.core.schema import PHASE, Trial
from ftlog.view.entities import CONFIDENCE, FORCE, LABELS, META, PHASE_LANE, PREDICTIONS, TORQUE, WORLD

from .axes import legend_room, panels, time_axis


def _lane_count(trial: Trial | None) -> int:
    """Return how many state lanes a trial has (room for four when the trial is not known)."""
    if trial is None:
        return 4
    return int(PHASE in trial) + len(trial.meta.labels) + len(trial.meta.predictions)


def _eye_on_path(trial: Trial) -> rrb.EyeControls3D | None:
    """Return a camera that frames the whole path of the pose (from the side, above), if it has one."""
    path = np.column_stack([np.asarray(trial[c]) for c in ("Px", "Py", "Pz")])
    path = path[np.isfinite(path).all(axis=1)]
    if not len(path):
        return None
    low, high = path.min(axis=0), path.max(axis=0)
    center = (low + high) / 2
    size = max(float(np.max(high - low)), 0.05)  # a still pose: a 5 cm scene around it
    eye = center + np.array([0.5, -0.8, 0.55]) * size
    return rrb.EyeControls3D(position=eye.tolist(), look_target=center.tolist(), eye_up=[0.0, 0.0, 1.0])


def _plot(
    origin: str, name: str, channels: tuple[str, ...], trial: Trial | None, axis: rrb.TimeAxis
) -> rrb.View:
    """Return an F/T plot that opens with room above the trial's curves, its legend top-left in it."""
    known: list[np.ndarray[Any, Any]] = []
    if trial is not None:
        known = [np.asarray(trial[c], dtype=float) for c in channels if c in trial]
    values = np.concatenate(known) if known else np.zeros(0)
    return rrb.TimeSeriesView(origin=origin, name=name, axis_x=axis, **legend_room(values))


def trial_blueprint(trial: Trial | None = None, *, listed: bool = False) -> rrb.Blueprint:
    """Return the layout of one trial; views for what the trial lacks (pose, phases) are left out.

    Every plot and lane shares one time axis (zoom one, all follow) and opens on the whole trial.
    `listed`: the recording is one of several in its file, whose list the layout opens on.
    """
    axis = time_axis()
    left: list[rrb.View] = [
        _plot(FORCE, "Force (N)", ("Fx", "Fy", "Fz"), trial, axis),
        _plot(TORQUE, "Torque (N·m)", ("Mx", "My", "Mz"), trial, axis),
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
        if trial is None or trial.meta.shape_sides is not None:
            right.append(rrb.Spatial3DView(origin=WORLD, name="Peg and hole"))
        else:  # a tracked pose of something: say so, and look at the whole path
            name = "Tracked pose: its path and the F/T arrow (no peg or hole known)"
            right.append(rrb.Spatial3DView(origin=WORLD, name=name, eye_controls=_eye_on_path(trial)))
        right_shares.append(2.6)
    if trial is None or trial.meta.predictions:
        unit = rrb.ScalarAxis(range=(0.0, 1.05), zoom_lock=True)
        right.append(
            rrb.TimeSeriesView(origin=CONFIDENCE, name="Prediction confidence", axis_x=axis, axis_y=unit)
        )
        right_shares.append(1.3)
    right.append(rrb.TextDocumentView(origin=META, name="Trial"))
    right_shares.append(3.0)  # the trial document: facts, phases, counts and notes
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(*left, row_shares=left_shares),
            rrb.Vertical(*right, row_shares=right_shares),
            column_shares=[3, 2],
        ),
        *panels(listed=listed),
    )

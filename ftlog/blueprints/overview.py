"""The dataset overview: per shape, Fx, Fy, Mx, My of its trials overlaid beside a map of their offsets."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import rerun.blueprint as rrb

from ftlog.core.schema import PHASE, TIME, Trial
from ftlog.view.entities import OFFSETS, OVERVIEW, OVERVIEW_CHANNELS

from .axes import panels, time_axis

UNITS = {"Fx": "N", "Fy": "N", "Fz": "N", "Mx": "N·m", "My": "N·m", "Mz": "N·m"}
KEY_WIDTH = 9.0  # mm of map to the right of the grid where the colour key stands


def shape_key(trial: Trial) -> str:
    """Return the name of a trial's shape group: n4, n200, or unknown."""
    return f"n{trial.meta.shape_sides}" if trial.meta.shape_sides else "unknown"


def shapes_of(trials: Sequence[Trial]) -> list[str]:
    """Return the shape groups among trials, by number of sides, unknown last."""
    shapes = {shape_key(t) for t in trials}
    return sorted(shapes, key=lambda s: (s == "unknown", int(s[1:]) if s[1:].isdigit() else 0))


def extent_of(trials: Sequence[Trial]) -> float:
    """Return the half width (mm) of the offsets plot: the paper's grid, or more for larger offsets."""
    offsets = [t.meta.offset for t in trials if t.meta.offset is not None]
    largest = max((max(abs(o.x), abs(o.y)) * 1e3 for o in offsets), default=0.0)
    return max(10.0, largest + 2.0)


def onset_of(trial: Trial) -> float:
    """Return the time to align a trial at: its contact onset where known, else its start."""
    for key in ("contact", "contact_onset", "onset"):
        if key in trial.meta.phase_boundaries:
            return float(trial.meta.phase_boundaries[key])
    if PHASE in trial:
        touching = np.flatnonzero(np.asarray(trial[PHASE]) > 0)
        if len(touching):
            return float(trial[TIME][touching[0]])
    return 0.0


def overview_blueprint(shapes: Sequence[str], extent: float = 10.0) -> rrb.Blueprint:
    """Return one tab per shape: its four channels beside that shape's offsets map (mm, +y up).

    The plots have no legend (25 names would cover the curves: colour says the T1 label) and
    linked time axes around contact (0 = onset), opening on the trials' whole span.
    """
    axis = time_axis()
    hidden = rrb.PlotLegend(visible=False)
    margin = 0.25 * extent  # room for the axes' end labels
    bounds = rrb.VisualBounds2D(
        x_range=[-extent - margin, extent + KEY_WIDTH], y_range=[-extent - margin, extent + margin]
    )
    tabs = [
        rrb.Horizontal(
            rrb.Vertical(  # one above another, as wide as can be: at half the width, one time label was left
                *[
                    rrb.TimeSeriesView(
                        origin=f"{OVERVIEW}/{shape}/{channel}",
                        name=f"{shape} {channel} ({UNITS[channel]}), 0 = contact onset",
                        axis_x=axis,
                        plot_legend=hidden,
                    )
                    for channel in OVERVIEW_CHANNELS
                ],
            ),
            rrb.Spatial2DView(
                origin=f"{OFFSETS}/{shape}", name=f"{shape} offsets (mm), by T1 label", visual_bounds=bounds
            ),
            column_shares=[3, 2],
            name=shape,
        )
        for shape in shapes
    ]
    return rrb.Blueprint(
        rrb.Tabs(*tabs) if tabs else rrb.TextDocumentView(origin="/", name="no trials"),
        *panels(listed=True),  # the trials' own recordings are where a user goes next
    )

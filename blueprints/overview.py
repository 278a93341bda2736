"""The dataset overview: Fx, Fy, Mx, My of the trials of each shape overlaid, and all trials' offsets."""

from __future__ import annotations

from collections.abc import Sequence

import rerun.blueprint as rrb

from ftlog.entities import OFFSETS, OVERVIEW, OVERVIEW_CHANNELS
from ftlog.schema import Trial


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


def overview_blueprint(shapes: Sequence[str], extent: float = 10.0) -> rrb.Blueprint:
    """Return one tab per shape (a grid of the four channels) and the offsets in the x/y plane."""
    tabs = [
        rrb.Grid(
            *[
                rrb.TimeSeriesView(origin=f"{OVERVIEW}/{shape}/{channel}", name=f"{shape} {channel}")
                for channel in OVERVIEW_CHANNELS
            ],
            name=shape,
        )
        for shape in shapes
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Tabs(*tabs) if tabs else rrb.TextDocumentView(origin="/", name="no trials"),
            rrb.Spatial2DView(
                origin=OFFSETS,
                name="Offsets (mm), coloured by T1 label",
                visual_bounds=rrb.VisualBounds2D(x_range=[-extent, extent], y_range=[-extent, extent]),
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(state="collapsed"),
        collapse_panels=True,
    )

"""The dataset overview: Fx, Fy, Mx, My of the trials of each shape overlaid, and all trials' offsets."""

from __future__ import annotations

from collections.abc import Sequence

import rerun.blueprint as rrb

from ftlog.recording import OFFSETS, OVERVIEW, OVERVIEW_CHANNELS


def overview_blueprint(shapes: Sequence[str]) -> rrb.Blueprint:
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
            rrb.Spatial2DView(origin=OFFSETS, name="Offsets (mm), coloured by label"),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(state="collapsed"),
        collapse_panels=True,
    )

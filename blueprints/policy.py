"""The policy layout: each push's force, the actions and their confidence, the peg step by step in 3D."""

from __future__ import annotations

import rerun.blueprint as rrb

from ftlog.entities import CONFIDENCE, FORCE, WORLD

ACTIONS = "policy"


def policy_blueprint() -> rrb.Blueprint:
    """Return the layout of a closed-loop episode recording (on the `time` timeline)."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.TimeSeriesView(origin=FORCE, name="Force of each push (N)"),
                rrb.StateTimelineView(origin=ACTIONS, name="Actions"),
                rrb.TimeSeriesView(origin=CONFIDENCE, name="Confidence"),
                row_shares=[3, 1.5, 1.5],
            ),
            rrb.Spatial3DView(origin=WORLD, name="Peg and hole, step by step"),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(state="collapsed", timeline="time"),
        collapse_panels=True,
    )

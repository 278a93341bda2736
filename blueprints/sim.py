"""The replay layout: recorded against simulated F/T, their difference, and the peg and hole in 3D."""

from __future__ import annotations

import rerun.blueprint as rrb

from ftlog.entities import FORCE, META, SIM_DIFF_FORCE, SIM_DIFF_TORQUE, SIM_FORCE, SIM_TORQUE, TORQUE, WORLD


def sim_blueprint() -> rrb.Blueprint:
    """Return the layout of a replay recording."""
    left = rrb.Vertical(
        rrb.TimeSeriesView(contents=[FORCE, SIM_FORCE], name="Force (N): recorded and simulated"),
        rrb.TimeSeriesView(contents=[TORQUE, SIM_TORQUE], name="Torque (N·m): recorded and simulated"),
        rrb.TimeSeriesView(contents=[SIM_DIFF_FORCE, SIM_DIFF_TORQUE], name="Simulated minus recorded"),
    )
    right = rrb.Vertical(
        rrb.Spatial3DView(origin=WORLD, name="Peg and hole"), rrb.TextDocumentView(origin=META)
    )
    return rrb.Blueprint(rrb.Horizontal(left, right, column_shares=[3, 2]), rrb.TimePanel(state="collapsed"),
                         collapse_panels=True)  # fmt: skip

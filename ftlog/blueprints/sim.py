"""The replay layout: recorded against simulated F/T, their difference, and the peg and hole in 3D."""

from __future__ import annotations

import rerun.blueprint as rrb

from ftlog.view.entities import (
    FORCE,
    META,
    SIM_DIFF_FORCE,
    SIM_DIFF_TORQUE,
    SIM_FORCE,
    SIM_TORQUE,
    TORQUE,
    WORLD,
)

from .axes import panels, time_axis


def sim_blueprint(*, listed: bool = False) -> rrb.Blueprint:
    """Return the layout of a replay recording, its plots on one time axis over the whole trial."""
    axis = time_axis()
    # Six series a plot: a legend would be half a plot tall over the push; the titles say the colours.
    plots = {
        "Force (N): recorded bright, simulated dark; x red, y green, z blue": [FORCE, SIM_FORCE],
        "Torque (N·m): recorded bright, simulated dark; x orange, y green, z blue": [TORQUE, SIM_TORQUE],
        "Simulated minus recorded: force dark red, green, blue; torque dark orange, green, blue": [
            SIM_DIFF_FORCE,
            SIM_DIFF_TORQUE,
        ],
    }
    hidden = rrb.PlotLegend(visible=False)
    left = rrb.Vertical(
        *[rrb.TimeSeriesView(contents=c, name=n, axis_x=axis, plot_legend=hidden) for n, c in plots.items()]
    )
    right = rrb.Vertical(
        rrb.Spatial3DView(origin=WORLD, name="Peg and hole"), rrb.TextDocumentView(origin=META)
    )
    return rrb.Blueprint(rrb.Horizontal(left, right, column_shares=[3, 2]), *panels(listed=listed))

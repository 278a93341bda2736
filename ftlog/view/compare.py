"""Recordings that compare: the overview (trials overlaid, offsets mapped), a replay beside its trial."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from ftlog.core.schema import TIME, Trial
from ftlog.view.entities import (
    FORCE_COLORS,
    LABEL_COLORS,
    OFFSETS,
    OVERVIEW,
    OVERVIEW_CHANNELS,
    SIM_DIFF_FORCE,
    SIM_DIFF_TORQUE,
    SIM_FORCE,
    SIM_TORQUE,
    TORQUE_COLORS,
)
from ftlog.view.rrdfiles import recording_file
from ftlog.view.trial import log_trial, time_columns


def _t1(trial: Trial) -> str:
    """Return a trial's T1 label: its own, else the one its commanded offset gives."""
    from ftlog.analysis.labels import t1_label  # noqa: PLC0415

    if "t1" in trial.meta.labels:
        return str(trial.meta.labels["t1"])
    offset = trial.meta.offset
    return t1_label(offset.x, offset.y) if offset is not None else ""


CURVE_ALPHA = 140  # of 255: an overlaid curve's opacity


def log_overview(trials: Sequence[Trial], rec: rr.RecordingStream) -> None:
    """Log the overview of some trials into a recording (its layout is `get("overview", trials)`).

    Every curve and point is coloured by its trial's T1 label (one colour key for all), each
    curve named by its trial id and label (hover, or select it, to pick one out).
    """
    from ftlog.blueprints.overview import extent_of, onset_of, shape_key  # noqa: PLC0415

    labels = sorted({_t1(t) for t in trials})
    colors = {label: LABEL_COLORS[i % len(LABEL_COLORS)] for i, label in enumerate(labels)}
    groups: dict[str, list[Trial]] = {}
    for trial in trials:
        shape = shape_key(trial)
        groups.setdefault(shape, []).append(trial)
        label = _t1(trial)
        ns = np.round((np.asarray(trial[TIME]) - onset_of(trial)) * 1e9).astype(np.int64)
        index = [rr.TimeColumn("time", duration=ns.astype("timedelta64[ns]"))]
        named = f"{trial.meta.id}: {label or 'no T1 label'}"
        # See-through: where curves of one label lie on another's, both show (the last drawn hid the rest).
        style = rr.SeriesLines(colors=[(*colors[label], CURVE_ALPHA)], names=[named], widths=1.0)
        for channel in OVERVIEW_CHANNELS:
            entity = f"{OVERVIEW}/{shape}/{channel}/{trial.meta.id}"
            rec.log(entity, style, static=True)
            values = rr.Scalars.columns(scalars=np.asarray(trial[channel]))
            rec.send_columns(entity, indexes=index, columns=values)
    extent = extent_of(trials)
    for shape, group in groups.items():
        _log_map(rec, f"{OFFSETS}/{shape}", group, colors, extent)


def _log_map(
    rec: rr.RecordingStream, origin: str, trials: Sequence[Trial], colors: dict[str, Any], extent: float
) -> None:
    """Log one shape's offsets map: its trials' offsets (mm), axes with their extent, the colour key."""
    grey = (150, 150, 150)
    # Image coordinates point y down: offsets are drawn at (x, -y) so that +y is up.
    axes = [[(-extent, 0.0), (extent, 0.0)], [(0.0, -extent), (0.0, extent)]]
    rec.log(f"{origin}/axes", rr.LineStrips2D(axes, colors=grey, radii=0.03), static=True)
    ends = [(extent, 0.0), (-extent, 0.0), (0.0, -extent), (0.0, extent)]
    names = [f"x +{extent:g} mm", f"x -{extent:g} mm", f"y +{extent:g} mm", f"y -{extent:g} mm"]
    tips = rr.Points2D(ends, labels=names, colors=grey, radii=0.05, show_labels=True)
    rec.log(f"{origin}/axes/ends", tips, static=True)
    known = [(t, t.meta.offset) for t in trials if t.meta.offset is not None]
    if known:
        dots = rr.Points2D(
            [(o.x * 1e3, -o.y * 1e3) for _, o in known],
            colors=[colors[_t1(t)] for t, _ in known],
            labels=[t.meta.id for t, _ in known],  # on hover: side by side on a grid they would overlap
            radii=0.3,
            show_labels=False,
        )
        rec.log(f"{origin}/trials", dots, static=True)
    where = [(extent + 1.5, -extent + 1.0 + 1.4 * i) for i in range(len(colors))]
    names = [label or "no T1 label" for label in colors]
    key = rr.Points2D(where, colors=list(colors.values()), labels=names, radii=0.35, show_labels=True)
    rec.log(f"{origin}/key", key, static=True)


def save_replay(recorded: Trial, simulated: Trial, path: Path | str) -> Path:
    """Write a recorded trial with its simulated replay beside it, and their difference."""
    from ftlog.blueprints import get  # noqa: PLC0415 - rerun's layouts load with the recording

    with recording_file(path, f"{recorded.meta.id}-replay", get("sim", [recorded])) as rec:
        log_trial(recorded, rec, blueprint=None)
        n = min(len(recorded), len(simulated))
        times = time_columns(recorded, np.arange(n))
        ours, theirs = simulated.wrench[:n], recorded.wrench[:n]
        styles = {
            SIM_FORCE: (["sim Fx", "sim Fy", "sim Fz"], FORCE_COLORS, ours[:, :3]),
            SIM_TORQUE: (["sim Mx", "sim My", "sim Mz"], TORQUE_COLORS, ours[:, 3:]),
            SIM_DIFF_FORCE: (["dFx", "dFy", "dFz"], FORCE_COLORS, ours[:, :3] - theirs[:, :3]),
            SIM_DIFF_TORQUE: (["dMx", "dMy", "dMz"], TORQUE_COLORS, ours[:, 3:] - theirs[:, 3:]),
        }
        for entity, (names, colors, values) in styles.items():
            dashed = [tuple(int(c * 0.6) for c in color) for color in colors]
            rec.log(entity, rr.SeriesLines(names=names, colors=dashed, widths=1.0), static=True)
            rec.send_columns(entity, indexes=times, columns=rr.Scalars.columns(scalars=values))
    return Path(path)


__all__ = ["log_overview", "save_replay"]

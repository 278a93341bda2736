"""Recordings that compare: the overview (trials overlaid, offsets mapped), a replay beside its trial."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import rerun as rr

from ftlog.entities import (
    FORCE_COLORS,
    LABEL_COLORS,
    LABELLED_POINTS,
    OFFSETS,
    OVERVIEW,
    OVERVIEW_CHANNELS,
    SIM_DIFF_FORCE,
    SIM_DIFF_TORQUE,
    SIM_FORCE,
    SIM_TORQUE,
    TORQUE_COLORS,
)
from ftlog.recording import log_trial, recording_file, time_columns
from ftlog.schema import PHASE, TIME, Trial


def _onset(trial: Trial) -> float:
    """Return the time to align a trial at: its contact onset where known, else its start."""
    for key in ("contact", "contact_onset", "onset"):
        if key in trial.meta.phase_boundaries:
            return float(trial.meta.phase_boundaries[key])
    if PHASE in trial:
        touching = np.flatnonzero(np.asarray(trial[PHASE]) > 0)
        if len(touching):
            return float(trial[TIME][touching[0]])
    return 0.0


def _t1(trial: Trial) -> str:
    """Return a trial's T1 label: its own, else the one its commanded offset gives."""
    from ftlog.labels import t1_label  # noqa: PLC0415

    if "t1" in trial.meta.labels:
        return str(trial.meta.labels["t1"])
    offset = trial.meta.offset
    return t1_label(offset.x, offset.y) if offset is not None else ""


def save_overview(trials: Sequence[Trial], path: Path | str, *, name: str = "overview") -> Path:
    """Write one recording that compares trials: channels overlaid per shape, offsets as points."""
    from ftlog.blueprints import get  # noqa: PLC0415 - rerun's layouts load with the recording
    from ftlog.blueprints.overview import shape_key  # noqa: PLC0415

    with recording_file(path, name, get("overview", trials)) as rec:
        labels = sorted({_t1(t) for t in trials})
        points, colors, texts = [], [], []
        for trial in trials:
            shape = shape_key(trial)
            ns = np.round((np.asarray(trial[TIME]) - _onset(trial)) * 1e9).astype(np.int64)
            index = [rr.TimeColumn("time", duration=ns.astype("timedelta64[ns]"))]
            for channel in OVERVIEW_CHANNELS:
                rec.send_columns(f"{OVERVIEW}/{shape}/{channel}/{trial.meta.id}", indexes=index,
                                 columns=rr.Scalars.columns(scalars=np.asarray(trial[channel])))  # fmt: skip
            if trial.meta.offset is not None:
                points.append((trial.meta.offset.x * 1e3, -trial.meta.offset.y * 1e3))  # image y points down
                label = _t1(trial)
                colors.append(LABEL_COLORS[labels.index(label) % len(LABEL_COLORS)])
                texts.append(label)  # short: the colour key; the trial ids are in the series views
        if points:
            # Names beside the points while they are few enough to read; hovering shows them anyway.
            shown = len(points) <= LABELLED_POINTS
            rec.log(OFFSETS, rr.Points2D(points, colors=colors, labels=texts, radii=0.25, show_labels=shown),
                    static=True)  # fmt: skip
    return Path(path)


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


__all__ = ["save_overview", "save_replay"]

"""Rerun entity paths, timelines and colours of ftlog's recordings, kept in one place (no Rerun import)."""

from __future__ import annotations

import zlib

APPLICATION = "ftlog"  # the layouts of recordings ftlog did not write (and of older ones)
OVERVIEW_APPLICATION = "ftlog overview"  # its own layout (Rerun keeps one per application)
COMPARE_APPLICATION = "ftlog compare"
COMPARE = "compare"
COMPARE_DIFFERENCE = "compare/difference"


def trial_application(trial_id: str) -> str:
    """Return the application of one trial's recording: its own, so that the viewer keeps its layout.

    Rerun keeps one layout per application; trials of one file under one application all took
    the layout of whichever came last (its ranges, its lanes). Rerun takes letters, digits and
    `-_:[]` in an application's name (it renames others, with a warning): other characters of
    the id become `_`, and a short hash of the id keeps two such ids apart.
    """
    safe = "".join(c if c.isascii() and (c.isalnum() or c in "-_") else "_" for c in trial_id)
    if safe != trial_id:
        safe += f"-{zlib.crc32(trial_id.encode()):08x}"
    return f"{APPLICATION}:{safe}"


FORCE = "ft/force"
TORQUE = "ft/torque"
WORLD = "world"
HOLE = "world/hole"
PEG = "world/peg"
PEG_SHAPE = "world/peg/shape"
PATH = "world/path"  # the peg's whole trajectory, static
WRENCH_ARROW = "world/peg/wrench"
PHASE_LANE = "phase"
LABELS = "labels"
PREDICTIONS = "predictions"
CONFIDENCE = "confidence"
META = "meta"
# Distinct colours that read on the viewer's dark background: x red, y green, z blue, lighter for moments.
FORCE_COLORS = [(230, 80, 80), (90, 200, 90), (80, 140, 240)]
TORQUE_COLORS = [(250, 160, 120), (170, 230, 140), (150, 190, 255)]
PHASE_COLORS = [(120, 120, 120), (240, 170, 40), (60, 180, 110)]
ARROW_SCALE = 0.001  # m of arrow per N
PEG_HEIGHT = 0.04

OVERVIEW = "overview"
OFFSETS = "offsets"
OVERVIEW_CHANNELS = ("Fx", "Fy", "Mx", "My")
LABELLED_POINTS = 40
LABEL_COLORS = [(230, 80, 80), (90, 200, 90), (80, 140, 240), (240, 170, 40), (180, 110, 220), (90, 200, 200)]
SIM_FORCE = "sim/force"
SIM_TORQUE = "sim/torque"
SIM_DIFF_FORCE = "sim/difference/force"
SIM_DIFF_TORQUE = "sim/difference/torque"


__all__ = [
    "APPLICATION",
    "ARROW_SCALE",
    "COMPARE",
    "COMPARE_APPLICATION",
    "COMPARE_DIFFERENCE",
    "CONFIDENCE",
    "FORCE",
    "FORCE_COLORS",
    "HOLE",
    "LABELLED_POINTS",
    "LABELS",
    "LABEL_COLORS",
    "META",
    "OFFSETS",
    "OVERVIEW",
    "OVERVIEW_APPLICATION",
    "OVERVIEW_CHANNELS",
    "PATH",
    "PEG",
    "PEG_HEIGHT",
    "PEG_SHAPE",
    "PHASE_COLORS",
    "PHASE_LANE",
    "PREDICTIONS",
    "SIM_DIFF_FORCE",
    "SIM_DIFF_TORQUE",
    "SIM_FORCE",
    "SIM_TORQUE",
    "TORQUE",
    "TORQUE_COLORS",
    "WORLD",
    "WRENCH_ARROW",
    "trial_application",
]

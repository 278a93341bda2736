"""The names ftlog offers as choices (tasks, classes, models, methods, formats), declared once and light.

The command line builds its choices from here without loading numpy, scikit-learn or Rerun; the
library modules that own each name import it from here.
"""

from __future__ import annotations

TASKS = ("t1", "t2", "shape")
# Axis conventions (the hole's frame, seen from above): +x is right, +y is up (away from the
# viewer), z points up out of the plate. A peg at +x is right of the hole, so it must move left.
T1_CLASSES = ("move left", "move down", "move right", "move up")
# Rotations about +z: "rotate right" is clockwise seen from above (negative about z), so a peg
# turned by a positive angle rotates right to align.
T2_CLASSES = ("rotate right", "don't rotate", "rotate left")
MODELS = ("svm", "dt", "rndf", "ada", "gaus", "lda", "qda", "mlp")  # the paper's eight, in its order
DEFAULT_CHANNELS = ("Fx", "Fy", "Mx", "My")  # the paper's inputs
SEGMENT_METHODS = ("threshold", "ruptures")
# What a segmentation found; only "ok" has all three phases.
OK = "ok"
NO_CONTACT = "no-contact"
CONTACT_AT_START = "contact-at-start"
NEVER_SETTLED = "never-settled"
LOW_CONFIDENCE = "low-confidence"  # three phases found, but with a confidence under the threshold
STATUSES = (OK, LOW_CONFIDENCE, NO_CONTACT, CONTACT_AT_START, NEVER_SETTLED)
LOCAL_VIEWER = "rerun+http://127.0.0.1:9876/proxy"  # where a viewer started with `rerun` listens
MIN_CONFIDENCE = 0.5  # the default threshold under which a segmentation is low-confidence
EXPORT_FORMATS = ("csv", "rosbag1", "rosbag2", "rosbag2-sqlite3", "mcap", "rrd")


def counted(n: int, noun: str) -> str:
    """Return `n noun` with the noun in the plural unless n is 1 ("1 trial", "10 trials")."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


__all__ = [
    "CONTACT_AT_START",
    "DEFAULT_CHANNELS",
    "EXPORT_FORMATS",
    "LOCAL_VIEWER",
    "LOW_CONFIDENCE",
    "MIN_CONFIDENCE",
    "MODELS",
    "NEVER_SETTLED",
    "NO_CONTACT",
    "OK",
    "SEGMENT_METHODS",
    "STATUSES",
    "T1_CLASSES",
    "T2_CLASSES",
    "TASKS",
    "counted",
]

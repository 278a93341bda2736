"""The paper's labels from the pose: T1 (which way to move), T2 (which way to rotate), and the shape."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ftlog.core.geometry import ROUND_FROM
from ftlog.core.schema import Trial
from ftlog.core.vocab import T1_CLASSES, T2_CLASSES, TASKS
from ftlog.errors import FtlogError, OptionsError

# The classes and their axis conventions are declared in ftlog.core.vocab.
DEFAULT_WIDTH = 0.02  # m across flats, as the simulator's pegs


def t1_label(x: float, y: float) -> str:
    """Return the move that reduces the larger of the x/y errors (x wins a tie, a diagonal)."""
    if abs(x) >= abs(y):
        return "move left" if x > 0 else "move right"
    return "move down" if y > 0 else "move up"


def theta_limit(shape_sides: int, clearance: float, width: float = DEFAULT_WIDTH) -> float:
    """Return the largest peg rotation (rad) that still fits the hole, from the clearance.

    An n-gon of `width` across flats has apothem a = width / 2 and circumradius
    R = a / cos(pi / n). Turned by theta, its extent along a face normal of the hole is
    R cos(pi / n - theta); the hole's apothem is (width + clearance) / 2. So
    theta_l = pi / n - arccos((width + clearance) / width * cos(pi / n)); it is infinite for a
    round peg (any rotation fits) and for a clearance at least the peg's corners.
    """
    if shape_sides >= ROUND_FROM:
        return math.inf
    ratio = (width + clearance) / width * math.cos(math.pi / shape_sides)
    if ratio >= 1.0:
        return math.inf
    return math.pi / shape_sides - math.acos(ratio)


def symmetric_angle(angle: float, shape_sides: int | None) -> float:
    """Return the angle an n-gon is off its hole, in (-pi/n, pi/n]: a turn by 2 pi / n changes nothing."""
    if shape_sides is None or shape_sides >= ROUND_FROM:
        return angle
    period = 2 * math.pi / shape_sides
    reduced = math.remainder(angle, period)
    return period / 2 if math.isclose(reduced, -period / 2) else reduced


def t2_label(angle: float, limit: float) -> str:
    """Return rotate right when angle >= limit, rotate left when angle <= -limit, else don't rotate."""
    if angle >= limit:
        return "rotate right"
    if angle <= -limit:
        return "rotate left"
    return "don't rotate"


def _pose_at_contact(trial: Trial) -> tuple[float, float, float] | None:
    """Return x, y, yaw of the peg at contact onset (the first known pose when no onset is known)."""
    pose = np.column_stack([np.asarray(trial[c]) for c in ("Px", "Py", "Az")])
    known = np.flatnonzero(np.isfinite(pose).all(axis=1))
    if not len(known):
        return None
    onset = trial.meta.phase_boundaries.get("contact")
    row = known[0]
    if onset is not None:
        after = known[np.asarray(trial["t"])[known] >= onset]
        row = after[0] if len(after) else known[-1]
    x, y, yaw = pose[row]
    return float(x), float(y), float(yaw)


class NothingToLabelError(OptionsError):
    """A trial without pose and without offset: there is nothing its labels could come from."""


@dataclass(frozen=True)
class Passed:
    """A trial `ftlog label` left as it was, and why (it has nothing to label from)."""

    id: str
    reason: str


def label_trial(trial: Trial, *, theta_l: float | None = None, width: float = DEFAULT_WIDTH) -> Trial:
    """Return the trial with its t1, t2 and shape labels in the metadata.

    The pose at contact onset decides (the commanded offset when the trial has no pose); the
    angle limit comes from the shape and clearance unless `theta_l` (rad) is given.
    """
    where = _pose_at_contact(trial)
    if where is None and trial.meta.offset is not None:
        where = (trial.meta.offset.x, trial.meta.offset.y, trial.meta.offset.angle)
    if where is None:
        raise NothingToLabelError(f"{trial.meta.id}: no pose and no offset to label from")
    labels: dict[str, Any] = dict(trial.meta.labels)
    labels["t1"] = t1_label(where[0], where[1])
    n = trial.meta.shape_sides
    limit = theta_l
    if limit is None and n is not None:
        limit = theta_limit(n, trial.meta.clearance if trial.meta.clearance is not None else 0.0005, width)
    if limit is not None:
        labels["t2"] = t2_label(symmetric_angle(where[2], n), limit)
    if n is not None:
        labels["shape"] = str(n)
    stored = None if limit is None or math.isinf(limit) else limit  # JSON has no infinity
    user = {**trial.meta.user, "label_pose": list(where), "theta_l": stored}
    return trial.with_meta(replace(trial.meta, labels=labels, user=user))


def label_file(root: str, row: dict[str, Any], theta_l: float | None = None) -> dict[str, Any] | Passed | str:
    """Label the trial an index row names in the dataset at `root`, rewrite its file; return its new row.

    One task of `ftlog label`: the trial is read, labelled and written back by whoever runs it
    (this process, or a cluster worker that sees `root`). A trial that cannot be labelled gives
    the reason instead (a Passed when it has nothing to label from), and its file is left as it was.
    """
    from ftlog.store.location import open_dataset  # noqa: PLC0415 - pyarrow loads only for a dataset's files

    try:  # on object storage the labelled file is put over the old one (one put: whole or not at all)
        dataset = open_dataset(root, check=False)
        (trial,) = dataset.read_rows([row])
        return dataset.rewrite(label_trial(trial, theta_l=theta_l), str(row["file"]))
    except NothingToLabelError as exc:
        return Passed(str(row["id"]), str(exc).removeprefix(f"{row['id']}: "))
    except FtlogError as exc:
        return str(exc)


__all__ = [
    "T1_CLASSES",
    "T2_CLASSES",
    "TASKS",
    "NothingToLabelError",
    "Passed",
    "label_file",
    "label_trial",
    "symmetric_angle",
    "t1_label",
    "t2_label",
    "theta_limit",
]

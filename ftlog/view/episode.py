"""A policy episode of the simulator as a Rerun recording: the peg over the steps, the answers, the F/T."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from ftlog.sim.policy import Episode


def _at(seconds: np.ndarray[Any, Any]) -> Any:  # noqa: ANN401 - a rerun TimeColumn
    import rerun as rr  # noqa: PLC0415

    return rr.TimeColumn("time", duration=np.round(np.asarray(seconds) * 1e9).astype("timedelta64[ns]"))


def save_episode(episode: Episode, path: Path) -> Path:
    """Write an episode as a Rerun recording: the peg over the steps, the actions, each push's F/T."""
    import rerun as rr  # noqa: PLC0415 - rerun loads only here

    from ftlog.blueprints import policy_blueprint  # noqa: PLC0415
    from ftlog.view.entities import FORCE, FORCE_COLORS, TORQUE, TORQUE_COLORS, WORLD  # noqa: PLC0415
    from ftlog.view.rrdfiles import recording_file  # noqa: PLC0415
    from ftlog.view.trial import log_geometry  # noqa: PLC0415

    starts = np.cumsum([0.0] + [float(p["t"][-1]) + 0.5 for p in episode.pushes[:-1]])
    forces = np.vstack([p.wrench[:, :3] for p in episode.pushes]) if episode.pushes else None
    layout = policy_blueprint(forces)
    with recording_file(path, f"policy-n{episode.shape}-s{episode.seed}", layout) as rec:
        if episode.last is not None:
            rec.log(WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
            log_geometry(rec, episode.last)
        steps = np.arange(len(episode.steps))
        where = np.array([(s.x, s.y, 0.0) for s in episode.steps])
        yaw = np.array([s.angle for s in episode.steps])
        quats = np.column_stack([np.zeros_like(yaw), np.zeros_like(yaw), np.sin(yaw / 2), np.cos(yaw / 2)])
        # The peg moves at the start of each push, the classifiers answer at its end.
        index = [rr.TimeColumn("step", sequence=steps), _at(starts)]
        rec.send_columns(
            "world/peg", indexes=index, columns=rr.Transform3D.columns(translation=where, quaternion=quats)
        )
        rec.log("world/path", rr.LineStrips3D([where], colors=(240, 200, 80, 255), radii=0.0002), static=True)
        for task in ("t1", "t2"):
            made = [
                (k, getattr(s, task), getattr(s, f"{task}_confidence")) for k, s in enumerate(episode.steps)
            ]
            made = [m for m in made if m[1] is not None]
            if not made:
                continue
            # Each push's answer, numbered (two equal answers in a row stay two bars), spans that push.
            at = [rr.TimeColumn("step", sequence=[m[0] for m in made]), _at(starts[[m[0] for m in made]])]
            answers = [f"{k + 1}: {answer} ({confidence:.2f})" for k, answer, confidence in made]
            rec.send_columns(f"policy/{task}", indexes=at, columns=rr.StateChange.columns(state=answers))
            rec.send_columns(
                f"confidence/{task}", indexes=at, columns=rr.Scalars.columns(scalars=[m[2] for m in made])
            )
        outcome = "entered the hole" if episode.inserted else "did not enter"
        rec.send_columns(  # over the last push, the one that ended the episode
            "policy/outcome",
            indexes=[rr.TimeColumn("step", sequence=[len(steps) - 1]), _at(starts[-1:])],
            columns=rr.StateChange.columns(state=[f"{outcome} after {len(steps)} pushes"]),
        )
        rec.log(FORCE, rr.SeriesLines(names=["Fx", "Fy", "Fz"], colors=FORCE_COLORS), static=True)
        rec.log(TORQUE, rr.SeriesLines(names=["Mx", "My", "Mz"], colors=TORQUE_COLORS), static=True)
        for k, push in enumerate(episode.pushes):  # one after the other on `time`, each at its step
            # A NaN after each push: no line drawn across the pause between two pushes.
            t = np.r_[np.asarray(push["t"]) + starts[k], starts[k] + float(push["t"][-1]) + 0.25]
            wrench = np.vstack([push.wrench, np.full((1, 6), np.nan)])
            at = [
                rr.TimeColumn("time", duration=np.round(t * 1e9).astype("timedelta64[ns]")),
                rr.TimeColumn("step", sequence=np.full(len(t), k)),
            ]
            rec.send_columns(FORCE, indexes=at, columns=rr.Scalars.columns(scalars=wrench[:, :3]))
            rec.send_columns(TORQUE, indexes=at, columns=rr.Scalars.columns(scalars=wrench[:, 3:]))
    return path


__all__ = ["save_episode"]

"""Hybrid replay of a recorded trial: its x, y and yaw drive the simulated peg, z pushes live."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from ftlog.core.schema import Trial
from ftlog.errors import OptionsError
from ftlog.sim.protocol import Protocol, simulate
from ftlog.sim.scene import SceneParams

Array = np.ndarray[Any, Any]


def replay(trial: Trial, *, scene: SceneParams | None = None, protocol: Protocol | None = None) -> Trial:
    """Simulate `trial` again: the peg follows its recorded Px, Py, Az; return the simulated trial.

    The pose must be relative to the hole (as the paper's and the simulator's are). The shape and
    clearance come from the trial's metadata unless `scene` says otherwise; the push lasts as
    long as the recording.
    """
    t = np.asarray(trial["t"])
    known = np.isfinite(np.column_stack([trial[c] for c in ("Px", "Py", "Az")])).all(axis=1)
    if not known.any():
        raise OptionsError(f"{trial.meta.id}: no pose (Px, Py, Az) to replay")
    times = t[known]
    x, y, yaw = (np.asarray(trial[c])[known] for c in ("Px", "Py", "Az"))
    yaw = np.unwrap(yaw)

    def follow(now: float) -> tuple[float, float, float]:
        return (
            float(np.interp(now, times, x)),
            float(np.interp(now, times, y)),
            float(np.interp(now, times, yaw)),
        )

    params = scene or SceneParams(
        shape_sides=trial.meta.shape_sides or 4,
        clearance=trial.meta.clearance if trial.meta.clearance is not None else SceneParams.clearance,
    )
    reach = params.size / 2 + params.clearance / 2 + params.wall  # the block around the hole
    farthest = float(np.max(np.hypot(x, y)))
    if farthest > reach:
        raise OptionsError(
            f"{trial.meta.id}: the pose goes {farthest:.3f} m from the hole, past the scene's "
            f"{reach:.3f} m; replay needs the pose relative to the hole "
            "(--hole-pose X,Y,Z,YAW or --hole-frame)"
        )
    duration = float(t[-1] - t[0]) + 1.0 / (trial.meta.sample_rate or 100.0)
    run = replace(protocol or Protocol(noise=False), duration=duration, rate=trial.meta.sample_rate or 100.0)
    simulated = simulate((x[0], y[0], yaw[0]), scene=params, protocol=run, trial_id=f"{trial.meta.id}-replay",
                         follow=follow)  # fmt: skip
    simulated.meta.user["replay_of"] = trial.meta.id
    return simulated

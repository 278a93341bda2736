"""What the contact and grasp parameters change: moments at on-axis and diagonal offsets, and the turn's sign.

Run: python benchmarks/sim_params.py [--shape 4] [--angle 3]. For each setting it simulates the
peg (no noise, 5 s pushes) at an on-axis (+3 mm x) and a diagonal (+3, +3 mm) offset, straight
and turned by -/+ angle degrees, and prints:

  M on-axis, M diagonal   the steady moment's size |(Mx, My)| (mean of the last 2 s), N·m
  diag/axis               their ratio (#17's target: within a factor 2, i.e. >= 0.5)
  turn on-axis, diag      the steady moment's change between the -angle and +angle pushes,
                          |M(+a) - M(-a)|: what is left of the turn's sign in Fx..My, N·m,
                          beside the FT-150's resolution of 0.02 N·m
  settle s, run s         the true settling time after contact, and the run time of one push

These are the measurements behind the README's table of the simulator's parameters.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace
from typing import Any

import numpy as np

from ftlog.sim import Protocol, SceneParams, simulate
from ftlog.sim.scene import SIMULATOR_1

Array = np.ndarray[Any, Any]

S1 = SIMULATOR_1
SETTINGS = {
    "simulator 1 (soft grasp, stiff contact)": S1,
    "  friction 0.1": {**S1, "friction": 0.1},
    "  friction 0.6": {**S1, "friction": 0.6},
    "  noslip 5": {**S1, "noslip": 5},
    "  grasp 5 N·m/rad": {**S1, "grasp_stiffness": 5.0},
    "  grasp 80 N·m/rad": {**S1, "grasp_stiffness": 80.0},
    "  grasp 200": {**S1, "grasp_stiffness": 200.0},
    "  grasp 1000, armature 2e-3": {**S1, "grasp_stiffness": 1000.0, "grasp_armature": 0.002},
    "  grasp 3000, armature 5e-3": {**S1, "grasp_stiffness": 3000.0, "grasp_armature": 0.005},
    "  contact 0.01 s": {**S1, "contact_timeconst": 0.01},
    "  contact 0.02 s, grasp 3000": {
        **S1,
        "contact_timeconst": 0.02,
        "grasp_stiffness": 3000.0,
        "grasp_armature": 0.005,
    },
    "simulator 2 (the default)": {},
    "  without the bed": {"bed_pitch": 0.0},
    "  bed at 2.5 mm": {"bed_pitch": 0.0025},
    "  step 1 ms": {"timestep": 0.001},
}
ON_AXIS, DIAGONAL = (0.003, 0.0), (0.003, 0.003)
RESOLUTION = 0.02  # the FT-150's moment resolution, N·m


def steady_moment(
    offset: tuple[float, float], angle: float, scene: SceneParams
) -> tuple[Array, float, float]:
    """Return the steady (Mx, My), the settling time after contact and the run time of one push."""
    start = time.perf_counter()
    trial = simulate((*offset, angle), scene=scene, protocol=Protocol(duration=5.0, noise=False))
    seconds = time.perf_counter() - start
    last = np.asarray(trial["t"]) >= trial.duration - 2.0
    moment = np.array([float(np.mean(np.asarray(trial[c])[last])) for c in ("Mx", "My")])
    contact, settled = trial.meta.user["true_contact_time"], trial.meta.user["true_settling_time"]
    settle = settled - contact if settled is not None and contact is not None else float("nan")
    return moment, settle, seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shape", type=int, default=4)
    parser.add_argument("--angle", type=float, default=3.0, help="degrees")
    args = parser.parse_args()
    base = SceneParams(shape_sides=args.shape)
    turn = math.radians(args.angle)
    print(f"shape n = {args.shape}, turns of -/+{args.angle:g} degrees; moments in N·m")
    header = ("setting", "M on-axis", "M diagonal", "diag/axis", "turn on-axis", "turn diag")
    header += ("settle s", "run s")
    print(f"{header[0]:42s}" + "".join(f"{h:>13s}" for h in header[1:]))
    for name, change in SETTINGS.items():
        scene = replace(base, **change)
        axis, settle, seconds = steady_moment(ON_AXIS, 0.0, scene)
        diagonal, _, _ = steady_moment(DIAGONAL, 0.0, scene)
        turns = []
        for offset in (ON_AXIS, DIAGONAL):
            left, _, _ = steady_moment(offset, -turn, scene)
            right, _, _ = steady_moment(offset, turn, scene)
            turns.append(float(np.hypot(*(right - left))))
        size_axis, size_diag = float(np.hypot(*axis)), float(np.hypot(*diagonal))
        ratio = size_diag / size_axis if size_axis else float("nan")
        row = (size_axis, size_diag, ratio, *turns, settle, seconds)
        print(f"{name:42s}" + "".join(f"{v:13.3f}" for v in row))
    print(f"(the FT-150 resolves {RESOLUTION} N·m: a turn's sign below it is lost in the sensor)")


if __name__ == "__main__":
    main()

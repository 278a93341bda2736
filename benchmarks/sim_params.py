"""What the contact parameters change: steady moments and transient length for friction, grasp, noslip.

Run: python benchmarks/sim_params.py. Prints, per setting, the steady Mx/My (mean of the last 2 s,
no noise) at an on-axis (+3 mm x) and a diagonal (+3, +3 mm) offset of the square peg, the true
settling time after contact, and the run time.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ftlog.sim import Protocol, SceneParams, simulate

SETTINGS = {
    "default": {},
    "friction 0.1": {"friction": 0.1},
    "friction 0.6": {"friction": 0.6},
    "grasp 5 N·m/rad": {"grasp_stiffness": 5.0},
    "grasp 80 N·m/rad": {"grasp_stiffness": 80.0},
    "noslip 5": {"noslip": 5},
}
OFFSETS = {"+x 3 mm": (0.003, 0.0, 0.0), "diag 3,3 mm": (0.003, 0.003, 0.0)}


def main() -> None:
    base = SceneParams(shape_sides=4)
    protocol = Protocol(duration=5.0, noise=False)
    print(f"{'setting':18s} {'offset':12s} {'Mx N·m':>8s} {'My N·m':>8s} {'settle s':>8s} {'run s':>6s}")
    for name, change in SETTINGS.items():
        scene = replace(base, **change)
        for label, offset in OFFSETS.items():
            start = time.perf_counter()
            trial = simulate(offset, scene=scene, protocol=protocol)
            seconds = time.perf_counter() - start
            last = np.asarray(trial["t"]) >= trial.duration - 2.0
            mx, my = (float(np.mean(np.asarray(trial[c])[last])) for c in ("Mx", "My"))
            user = trial.meta.user
            contact, settled = user["true_contact_time"], user["true_settling_time"]
            settle = settled - contact if settled is not None and contact is not None else float("nan")
            print(f"{name:18s} {label:12s} {mx:8.3f} {my:8.3f} {settle:8.3f} {seconds:6.2f}")


if __name__ == "__main__":
    main()

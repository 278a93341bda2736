"""Write the bundled sample recordings: synthetic trials in three CSV layouts and three bag formats.

These are SYNTHETIC, not real measurements: the CSVs come from an analytic model of the paper's
protocol (ftlog.sim.synthetic), the bags from the MuJoCo simulation (ftlog.sim).
Run `python samples/make_samples.py` to write them again (the output is deterministic).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ftlog.export.writers import export
from ftlog.sim import Protocol, SceneParams, simulate
from ftlog.sim.synthetic import make_trial

HERE = Path(__file__).resolve().parent
# (shape sides, x mm, y mm, angle deg, seed) of the paper-layout samples.
PAPER_TRIALS = [
    (4, 1.5, -3.0, 0.0, 1),
    (4, -4.5, 1.5, 5.0, 2),
    (3, 0.0, 6.0, -5.0, 3),
    (6, 7.5, 0.0, 0.0, 4),
    (200, -1.5, -1.5, 0.0, 5),
]


def _fmt(values: np.ndarray, digits: int) -> list[str]:
    return [f"{v:.{digits}f}" for v in values]


def write_paper(folder: Path) -> None:
    """Write the paper's per-trial layout: Fx..Mz N and N·m, Px..Pz mm, Az deg, t s, cont."""
    folder.mkdir(parents=True, exist_ok=True)
    for sides, x, y, angle, seed in PAPER_TRIALS:
        trial = make_trial(
            shape_sides=sides, offset=(x / 1e3, y / 1e3, np.deg2rad(angle)), seed=seed, duration=8.0
        )
        name = f"peg{sides}_x{x:+.1f}_y{y:+.1f}_a{angle:+.0f}"
        cols = {
            **{k: _fmt(trial[k], 2 if k[0] == "F" else 3) for k in ("Fx", "Fy", "Fz")},
            **{k: _fmt(trial[k], 3) for k in ("Mx", "My", "Mz")},
            **{k: _fmt(trial[k] * 1e3, 3) for k in ("Px", "Py", "Pz")},
            "Az": _fmt(np.rad2deg(trial["Az"]), 3),
            "t": _fmt(trial["t"], 2),
            "cont": [str(v) for v in trial["cont"]],
        }
        lines = [",".join(cols)] + [",".join(row) for row in zip(*cols.values(), strict=True)]
        (folder / f"{name}.csv").write_text("\n".join(lines) + "\n")
        sidecar = {
            "shape_sides": sides,
            "offset": {"x": f"{x}mm", "y": f"{y}mm", "angle": f"{angle}deg"},
            "clearance": "0.5mm",
            "units": {"length": "mm", "angle": "deg"},
            "synthetic": True,
        }
        (folder / f"{name}.json").write_text(json.dumps(sidecar, indent=2) + "\n")


def write_rostopic(folder: Path) -> None:
    """Write a `rostopic echo -p /ft_sensor/wrench` export: ns times, header fields, nested names."""
    folder.mkdir(parents=True, exist_ok=True)
    trial = make_trial(shape_sides=4, offset=(0.003, 0.0, 0.0), seed=6, duration=6.0)
    stamp = trial["stamp_ns"]
    recv = stamp + 1_500_000  # the bag's receive time, 1.5 ms after the header stamp
    header = ["%time", "field.header.seq", "field.header.stamp", "field.header.frame_id"]
    header += [f"field.wrench.{part}.{axis}" for part in ("force", "torque") for axis in "xyz"]
    lines = [",".join(header)]
    wrench = trial.wrench
    for i in range(len(trial)):
        values = [f"{v:.4f}" for v in wrench[i]]
        lines.append(",".join([str(recv[i]), str(i), str(stamp[i]), "ft_sensor_link", *values]))
    (folder / "push_rostopic_wrench.csv").write_text("\n".join(lines) + "\n")


def write_plotjuggler(folder: Path) -> None:
    """Write a PlotJuggler CSV export: `__time` in s, one column per field, pose at half the rate."""
    folder.mkdir(parents=True, exist_ok=True)
    trial = make_trial(shape_sides=5, offset=(-0.003, 0.0045, np.deg2rad(3.0)), seed=7, duration=6.0)
    ft = [f"/ft_sensor/wrench/{p}/{a}" for p in ("force", "torque") for a in "xyz"]
    pose = [f"/peg_pose/pose/position/{a}" for a in "xyz"]
    pose += [f"/peg_pose/pose/orientation/{a}" for a in "xyzw"]
    lines = [",".join(["__time", *ft, *pose])]
    seconds = trial["stamp_ns"] / 1e9
    half = np.deg2rad(3.0) / 2
    quat = ["0.000000", "0.000000", f"{np.sin(half):.6f}", f"{np.cos(half):.6f}"]
    wrench = trial.wrench
    for i in range(len(trial)):
        lines.append(",".join([f"{seconds[i]:.6f}", *[f"{v:.4f}" for v in wrench[i]], *[""] * len(pose)]))
        if i % 2 == 0:  # the pose topic, 50 Hz, 4 ms after the F/T sample, on its own row
            position = [f"{trial[k][i]:.6f}" for k in ("Px", "Py", "Pz")]
            lines.append(",".join([f"{seconds[i] + 0.004:.6f}", *[""] * len(ft), *position, *quat]))
    (folder / "push_plotjuggler.csv").write_text("\n".join(lines) + "\n")


# (shape sides, x mm, y mm, angle deg) of the simulated samples, one bag format each.
SIM_TRIALS = {"rosbag1": (4, 3.0, 0.0, 0.0), "rosbag2": (6, 0.0, -3.0, 0.0), "mcap": (200, -1.5, 1.5, 0.0)}


def write_simulated(folder: Path) -> None:
    """Write MuJoCo trials (4 s, ftlog.sim) as a ROS 1 bag, a ROS 2 bag (MCAP storage) and an MCAP file."""
    for seed, (fmt, (sides, x, y, angle)) in enumerate(SIM_TRIALS.items()):
        trial = simulate(
            (x / 1e3, y / 1e3, np.deg2rad(angle)),
            scene=SceneParams(shape_sides=sides),
            protocol=Protocol(duration=4.0, seed=seed),
        )
        (path,) = export([trial], folder, fmt)
        sidecar = path / "meta.json" if path.is_dir() else path.with_name(path.name + ".json")
        meta = {"shape_sides": sides, "offset": {"x": f"{x}mm", "y": f"{y}mm", "angle": f"{angle}deg"},
                "clearance": "0.5mm", "synthetic": True, "simulated": "ftlog.sim (MuJoCo)"}  # fmt: skip
        sidecar.write_text(json.dumps(meta, indent=2) + "\n")


def main() -> None:
    """Write every sample."""
    write_paper(HERE / "paper")
    write_rostopic(HERE / "rostopic")
    write_plotjuggler(HERE / "plotjuggler")
    write_simulated(HERE / "sim")
    print(f"samples written under {HERE}")


if __name__ == "__main__":
    main()

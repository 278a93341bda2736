"""Plot the steady moment against the offset's direction and against the peg's turn (the README's figure).

Run: pip install matplotlib; python benchmarks/moment_plot.py [-o docs/images/moments.png].
Simulates noise-free 5 s pushes (sim_params' steady moment: the mean of the last 2 s) with the
scene of simulator 1 (soft grasp on a stiff contact) and the current default scene, and draws:

  left    |(Mx, My)| at 3 mm from the hole's centre against the offset's direction (0-90 degrees,
          every 7.5), per shape: on the old scene a diagonal barely loads the sensor;
  right   the moment across the offset (at +3 mm on x: Mx), against the peg's turn (-4..4
          degrees), per shape: the turn's sign, which T2 must read, beside the FT-150's
          resolution (0.02 N·m).
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from ftlog.sim import SceneParams
from ftlog.sim.scene import SIMULATOR_1

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sim_params import steady_moment

SHAPES = (3, 4, 5, 6)
DISTANCE = 0.003


def main() -> None:
    import matplotlib as mpl

    mpl.use("Agg")
    import matplotlib.pyplot as plt

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--out", type=Path, default=Path("docs/images/moments.png"))
    args = parser.parse_args()
    directions = np.arange(0.0, 90.01, 7.5)
    turns = np.arange(-4.0, 4.01, 1.0)
    figure, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    colours = dict(zip(SHAPES, ("tab:blue", "tab:orange", "tab:green", "tab:red"), strict=True))
    for name, changes, style in (("simulator 1", SIMULATOR_1, ":"), ("simulator 2", {}, "-")):
        for n in SHAPES:
            scene = replace(SceneParams(shape_sides=n), **changes)
            sizes = []
            for degrees in directions:
                phi = math.radians(degrees)
                moment = steady_moment((DISTANCE * math.cos(phi), DISTANCE * math.sin(phi)), 0.0, scene)[0]
                sizes.append(float(np.hypot(*moment)))
            across = [float(steady_moment((DISTANCE, 0.0), math.radians(a), scene)[0][0]) for a in turns]
            label = f"n = {n}, {name}"
            left.plot(directions, sizes, style, color=colours[n], marker=".", label=label)
            right.plot(turns, across, style, color=colours[n], marker=".", label=label)
            turned = np.round(across, 3)
            print(f"{label}: |M| {min(sizes):.3f}-{max(sizes):.3f} N·m; Mx over the turns {turned}")
    left.set(xlabel="offset direction, degrees (0: on the x axis, 45: the diagonal)",
             ylabel="steady |(Mx, My)|, N·m", title="Moment at 3 mm against the offset's direction",
             ylim=(0, None), xticks=np.arange(0, 91, 15))  # fmt: skip
    right.axhspan(-0.01, 0.01, color="0.85", label="FT-150 resolution (0.02 N·m)")
    right.set(xlabel="peg turn, degrees", ylabel="steady Mx at +3 mm on x, N·m",
              title="Moment across the offset against the peg's turn")  # fmt: skip
    right.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    figure.savefig(args.out, dpi=110)
    print(f"written {args.out}")


if __name__ == "__main__":
    main()

"""The closed loop: the learned policy against random moves, per shape, on seeded starts 2 mm off.

Run: python benchmarks/bench_policy.py DATASET... [--episodes N] [--t2 [--angle DEG]] [--features
D,L,U] [--t2-channels C,...] [--held-yaw] [--shapes N,...]. Trains an MLP per shape on the
datasets' trials together (features d=20, l=20, u=219 by default: the first 2.2 s of each push,
which each push of an episode then lasts), runs N episodes per shape with it and N with random
moves (the anchor), and prints the success rates and mean actions (paper: 100 %, 7.5 actions).
With --t2 a T2 model is trained too and both steer: each episode starts --angle degrees off (3:
beyond every shape's theta_l), turned left and right on alternate seeds; the anchor then also
turns at random. The pushes keep the yaw under admittance (the policy's default) unless
--held-yaw. The datasets should be simulated with angle offsets: the paper's grid (`ftlog
simulate --grid --angles=-3,0,3`) and a near one (`... --step 0.5 --limit 2`), where the
policy's last actions are made.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace
from pathlib import Path

from ftlog.analysis.classify import train
from ftlog.analysis.features import FeatureParams
from ftlog.analysis.labels import label_trial
from ftlog.core.vocab import DEFAULT_CHANNELS
from ftlog.sim.policy import PolicyParams, run_episode, summary
from ftlog.store.dataset import Dataset


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("dataset", type=Path, nargs="+", help="one or more datasets, trained on together")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--t2", action="store_true", help="steer the angle with a T2 model too")
    parser.add_argument("--angle", type=float, default=3.0, help="with --t2: the start angle, degrees")
    parser.add_argument("--shapes", default="", help="N,...: only these shapes")
    parser.add_argument("--features", default="20,20,219", help="D,L,U: the models' feature window")
    parser.add_argument("--t2-channels", default=",".join(DEFAULT_CHANNELS), help="the T2 model's channels")
    parser.add_argument("--held-yaw", action="store_true", help="hold the yaw still during pushes")
    args = parser.parse_args()
    d, lo, hi = (int(v) for v in args.features.split(","))
    features = FeatureParams(d=d, l=lo, u=hi)
    trials = [label_trial(t) for root in args.dataset for t in Dataset(root)]
    shapes = sorted({t.meta.shape_sides for t in trials if t.meta.shape_sides})
    if args.shapes:
        shapes = [n for n in shapes if str(n) in args.shapes.split(",")]
    for shape in shapes:
        mine = [t for t in trials if t.meta.shape_sides == shape]
        t1 = train(mine, task="t1", model="mlp", params=features)
        t2 = None
        if args.t2 and len({t.meta.labels.get("t2") for t in mine}) > 1:  # the round peg has one class
            channels = tuple(c.strip() for c in args.t2_channels.split(",") if c.strip())
            t2 = train(mine, task="t2", model="mlp", params=replace(features, channels=channels))
        seeds = range(args.episodes)

        def params(seed: int) -> PolicyParams:
            base = PolicyParams(yielding=not args.held_yaw)
            if not args.t2:
                return base
            return replace(base, angle=math.radians(args.angle) * (1 if seed % 2 else -1))

        start = time.perf_counter()
        learned = summary([run_episode(t1, t2, shape=shape, seed=s, params=params(s)) for s in seeds])[0]
        seconds = time.perf_counter() - start
        anchor = summary([run_episode(None, None, shape=shape, seed=s, params=params(s)) for s in seeds])[0]
        name = "mlp t1 + t2" if t2 is not None else "mlp t1"
        for label, row in ((name, learned), ("random", anchor)):
            mean = "-" if row["mean_actions"] is None else f"{row['mean_actions']:.1f}"
            done = f"{row['success']:5.1f} % inserted, {mean:>4s} actions on average"
            print(f"n = {shape:3d} {label:12s}: {done}")
        print(f"         ({args.episodes} learned episodes in {seconds:.1f} s; {len(mine)} training trials)")


if __name__ == "__main__":
    main()

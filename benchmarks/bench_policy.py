"""The closed loop: the learned T1 policy against random moves, per shape, on seeded starts 2 mm off.

Run: python benchmarks/bench_policy.py DATASET [--episodes N]. Trains an MLP per shape on the
dataset's trials (features d=20, l=20, u=219: the first 2.2 s of each push), runs N episodes per
shape with it and N with random moves (the anchor), and prints the success rates and mean actions
(paper: 100 %, 7.5 actions). The dataset should be simulated (`ftlog simulate --grid`).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ftlog.classify import train
from ftlog.dataset import Dataset
from ftlog.features import FeatureParams
from ftlog.labels import label_trial
from ftlog.sim.policy import run_episode, summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("dataset", type=Path)
    parser.add_argument("--episodes", type=int, default=20)
    args = parser.parse_args()
    trials = [label_trial(t) for t in Dataset(args.dataset)]
    for shape in sorted({t.meta.shape_sides for t in trials if t.meta.shape_sides}):
        mine = [t for t in trials if t.meta.shape_sides == shape]
        model = train(mine, task="t1", model="mlp", params=FeatureParams(d=20, l=20, u=219))
        start = time.perf_counter()
        seeds = range(args.episodes)
        learned = summary([run_episode(model, None, shape=shape, seed=s) for s in seeds])[0]
        seconds = time.perf_counter() - start
        anchor = summary([run_episode(None, None, shape=shape, seed=s) for s in seeds])[0]
        for name, row in (("mlp policy", learned), ("random moves", anchor)):
            mean = "-" if row["mean_actions"] is None else f"{row['mean_actions']:.1f}"
            print(
                f"n = {shape:3d} {name:12s}: {row['success']:5.1f} % inserted, {mean:>4s} actions on average"
            )
        print(
            f"         ({args.episodes} learned episodes in {seconds:.1f} s; trained on {len(mine)} trials)"
        )


if __name__ == "__main__":
    main()

"""Does the simulator carry the paper's signal? T1 and T2 per shape (Table 4) and Table 2 for n = 4.

Run: python benchmarks/fidelity.py [--step 1.5] [--angles -3,0,3] [--scene KEY=VALUE ...] [-j 2]
[--position-error MM] [--grasp-tilt DEG [--sessions]] [--round-theta-l DEG] [--shapes N,...]
[--folds 5] [--dataset DIR]. Simulates the paper's protocol grid (every
shape x the offsets that are multiples of --step mm within 8.5 mm in x and y x every angle,
10.1 s pushes with the FT-150's noise), labels it from the pose, and measures with stratified k-fold:

  Table 4   the MLP (d = 50, l = 200, u = 1000) on T1 and T2, per shape, beside the paper;
  shape     shape recognition over all trials (the MLP, d = 50, l = 200, u = 1000);
  Table 2   the MLP at the paper's six (d, l, u) settings on T2, n = 4 (d = 50, l = 200 against
            l = 600: the transient window against the steady one);
  moments   the steady |(Mx, My)| at a diagonal offset over the on-axis one at the same
            distance (3 mm), per shape (#17's target: within a factor 2);

and says which of #17's targets hold. --scene changes the simulator's parameters (SceneParams
fields, e.g. --scene grasp_stiffness=20 --scene contact_timeconst=0.002: the scene before #17),
--grasp-tilt seats each pick's peg tilted (sd, degrees), one pick per trial or, with
--sessions, one per shape and angle; --round-theta-l labels the round peg's turn with that
limit (the paper has T2 for n = 200, where any turn fits); --shapes measures some shapes only;
--dataset keeps the simulated grid (an interrupted run continues). The paper's grid (--step 1.5)
is 1815 trials: about 7 minutes to simulate on 2 cores, and the measurements a few more.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from dataclasses import fields, replace
from pathlib import Path

import numpy as np

from ftlog.analysis.experiment import PAPER_SHAPE, PAPER_T2, PAPER_T4, Cell, Experiment, prepare
from ftlog.analysis.features import FeatureParams
from ftlog.analysis.labels import label_trial
from ftlog.sim import SHAPES, Protocol, SceneParams
from ftlog.sim.grid import grid, run_grid
from ftlog.sim.scene import ROUND
from ftlog.store.dataset import Dataset

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sim_params import ON_AXIS, steady_moment

ALONG_DIAGONAL = (0.003 / math.sqrt(2), 0.003 / math.sqrt(2))  # 3 mm from the centre, as ON_AXIS


def scene_of(pairs: list[str]) -> SceneParams:
    """Return the default scene with KEY=VALUE changes (numbers)."""
    known = {f.name: f.type for f in fields(SceneParams)}
    changes: dict[str, float | int] = {}
    for pair in pairs:
        key, _, value = pair.partition("=")
        if key not in known:
            raise SystemExit(f"--scene {pair}: no such parameter; one of {', '.join(known)}")
        changes[key] = int(value) if "int" in str(known[key]) else float(value)
    return replace(SceneParams(), **changes)


def moment_ratio(scene: SceneParams, shape: int) -> tuple[float, float]:
    """Return the steady |(Mx, My)| (N·m) at 3 mm on the x axis and at 3 mm along the diagonal."""
    at = replace(scene, shape_sides=shape)
    sizes = [float(np.hypot(*steady_moment(offset, 0.0, at)[0])) for offset in (ON_AXIS, ALONG_DIAGONAL)]
    return sizes[0], sizes[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--step", type=float, default=1.5, help="offset step, mm (the paper: 1.5)")
    parser.add_argument("--angles", default="-3,0,3", help="angle offsets, degrees")
    parser.add_argument("--scene", action="append", default=[], help="KEY=VALUE: a SceneParams change")
    parser.add_argument(
        "--position-error", type=float, default=0.0, help="mm: the spread of the peg's true placement"
    )
    parser.add_argument("--grasp-tilt", type=float, default=0.0, help="degrees: the spread of the peg's seat")
    parser.add_argument("--sessions", action="store_true", help="one pick per shape and angle, not per trial")
    parser.add_argument("--round-theta-l", type=float, help="degrees: the round peg's theta_l")
    parser.add_argument("--shapes", default=",".join(map(str, SHAPES)), help="N,...: the shapes measured")
    parser.add_argument("-j", "--jobs", type=int, default=2)
    parser.add_argument("--folds", type=int, default=5)
    parser.add_argument("--dataset", type=Path, help="keep the simulated grid here")
    args = parser.parse_args()
    scene = scene_of(args.scene)
    angles = tuple(math.radians(float(a)) for a in args.angles.split(","))
    shapes = tuple(int(n) for n in args.shapes.split(","))
    points = grid(shapes, angles, step=args.step / 1000, sessions=args.sessions)
    folder = args.dataset or Path(tempfile.mkdtemp(prefix="fidelity-")) / "grid"
    start = time.perf_counter()
    protocol = Protocol(
        duration=10.1, position_error=args.position_error / 1000, grasp_tilt=math.radians(args.grasp_tilt)
    )
    run_grid(points, folder, scene=scene, protocol=protocol, jobs=args.jobs)
    simulated = time.perf_counter() - start
    kept = list(Dataset(folder))  # read once: checked, then measured
    wanted = {p.trial_id for p in points}
    other = [
        t.meta.id
        for t in kept
        if t.meta.user.get("scene") != {**scene.to_dict(), "shape_sides": t.meta.shape_sides}
        or t.meta.user["protocol"].get("position_error", 0.0) != protocol.position_error
        or t.meta.user["protocol"].get("grasp_tilt", 0.0) != protocol.grasp_tilt
        or (t.meta.user["protocol"].get("grasp_seed") is not None) != args.sessions  # a pick per session
        or t.meta.id not in wanted  # another grid's step, shapes or angles
    ]
    if other:
        raise SystemExit(
            f"{folder} holds {len(other)} trials of another scene or grid (first {other[0]}): "
            "use another --dataset"
        )
    trials = prepare(kept)
    if args.round_theta_l is not None:  # the round peg's turn labelled as the paper's T2 for n = 200 was
        limit = math.radians(args.round_theta_l)
        trials = [label_trial(t, theta_l=limit) if t.meta.shape_sides == ROUND else t for t in trials]
    exp = Experiment(list(trials), folds=args.folds)
    start = time.perf_counter()
    print(
        f"scene: {', '.join(args.scene) or 'the default'}; position error {args.position_error:g} mm; "
        f"grasp tilt {args.grasp_tilt:g} degrees {'per session' if args.sessions else 'per trial'}; "
        f"{len(trials)} trials, simulated in "
        f"{simulated:.0f} s"
    )
    print("\nTable 4 (MLP, d = 50, l = 200, u = 1000), k-fold mean ± std %, the paper beside:")
    print(f"{'n':>5s} {'T1':>14s} {'paper':>7s} {'T2':>14s} {'paper':>7s}")
    t4 = {}
    for n in shapes:
        row = []
        for task, paper in zip(("t1", "t2"), PAPER_T4[n], strict=True):
            cell = exp.evaluate(
                "4", f"n={n}", "mlp", task, exp.of_shape(n), FeatureParams(d=50, l=200, u=1000), paper
            )
            row.append(cell)
        t4[n] = row
        text = [
            f"{c.kfold_mean:5.1f} ± {c.kfold_std:4.1f}" if c.kfold_mean is not None else c.note for c in row
        ]
        print(f"{n:5d} {text[0]:>14s} {row[0].paper:7.2f} {text[1]:>14s} {row[1].paper:7.2f}")
    t2 = {}
    for (d, lo, hi), (_, paper) in PAPER_T2.items() if 4 in shapes else ():
        if not t2:
            print("\nTable 2 (MLP, T2, n = 4) at the paper's (d, l, u):")
        cell = exp.evaluate(
            "2", f"d={d} l={lo} u={hi}", "mlp", "t2", exp.of_shape(4), FeatureParams(d=d, l=lo, u=hi), paper
        )
        t2[(d, lo, hi)] = cell
        mean = "-" if cell.kfold_mean is None else f"{cell.kfold_mean:5.1f} ± {cell.kfold_std:4.1f}"
        print(f"  d={d:3d} l={lo:3d} u={hi:4d}: {mean:>14s}   paper {paper:5.2f}")
    shape = exp.evaluate(
        "S", "all shapes", "mlp", "shape", exp.trials, FeatureParams(d=50, l=200, u=1000), PAPER_SHAPE
    )
    if shape.kfold_mean is not None:
        print(f"\nshape recognition (MLP, d = 50, l = 200, u = 1000): {shape.kfold_mean:.1f} ± "
              f"{shape.kfold_std:.1f}   paper {PAPER_SHAPE:.2f}")  # fmt: skip
    print("\nmoments at 3 mm (N·m, no noise):")
    ratios = {}
    for n in shapes:
        axis, diagonal = moment_ratio(scene, n)
        ratios[n] = diagonal / axis if axis else float("nan")
        print(f"  n = {n:3d}: on-axis {axis:.3f}, diagonal {diagonal:.3f}, ratio {ratios[n]:.2f}")
    measured = time.perf_counter() - start
    print(f"\nmeasured in {measured:.0f} s. #17's targets:")
    t2_means = {n: t4[n][1].kfold_mean for n in shapes if t4[n][1].kfold_mean is not None}  # n with T2
    t1_off = {n: abs((t4[n][0].kfold_mean or 0.0) - t4[n][0].paper) for n in shapes}  # type: ignore[operator]
    said: list[tuple[bool | None, str]] = [
        (all(v >= 45 for v in t2_means.values()), f"T2 >= 45 % for every shape with T2: {_join(t2_means)}"),
        (all(v <= 10 for v in t1_off.values()), f"T1 within 10 points of the paper: off by {_join(t1_off)}"),
        (
            all(0.5 <= r <= 2 for r in ratios.values()),
            f"diagonal moments within 2x of on-axis: {_join(ratios, 2)}",
        ),
        (
            all((t4[n][0].kfold_mean or 0) > (t4[n][1].kfold_mean or 0) for n in shapes),
            "T1 easier than T2 per shape",
        ),
        (_rising([t4[n][0].kfold_mean or 0.0 for n in shapes]), "T1 rising with n"),
        (
            abs((shape.kfold_mean or 0.0) - PAPER_SHAPE) <= 10,
            f"shape recognition within 10 points of the paper: {shape.kfold_mean or 0.0:.1f}",
        ),
        _above(
            t2.get((50, 200, 1000)),
            t2.get((50, 600, 1000)),
            "the transient window (l = 200) more informative for T2 than the steady one (l = 600)",
        ),
    ]
    for holds, text in said:
        mark = {True: "x", False: " ", None: "?"}[holds]
        print(f"  [{mark}] {text}")
    print("  ([x] holds, [ ] does not, [?] within the folds' spread: not shown either way)")


def _above(a: Cell | None, b: Cell | None, text: str) -> tuple[bool | None, str]:
    """Return whether cell a's k-fold mean is above b's by more than their spread (None: within it)."""
    if a is None or b is None or a.kfold_mean is None or b.kfold_mean is None:
        return False, f"{text}: not measured"
    gap, spread = a.kfold_mean - b.kfold_mean, math.hypot(a.kfold_std or 0.0, b.kfold_std or 0.0)
    said = f"{text}: {a.kfold_mean:.1f} against {b.kfold_mean:.1f} ± {spread:.1f}"
    return (gap > 0 if abs(gap) > spread else None), said


def _join(values: dict[int, float], digits: int = 1) -> str:
    return ", ".join(f"n{n} {v:.{digits}f}" for n, v in values.items())


def _rising(values: list[float]) -> bool:
    """Return True when the values rise overall (Spearman's rank correlation with n above 0.5)."""
    if len(values) < 3:
        return False
    ranks = np.argsort(np.argsort(values))
    return float(np.corrcoef(ranks, np.arange(len(values)))[0, 1]) > 0.5


if __name__ == "__main__":
    main()

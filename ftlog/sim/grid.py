"""The paper's grid of trials: every shape x the 1.5 mm offset grid x angles, in parallel, resumable."""

from __future__ import annotations

import math
import shutil
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from ftlog.batch.engine import run_all
from ftlog.errors import FtlogError
from ftlog.sim.protocol import Protocol, simulate, trial_name
from ftlog.sim.scene import SHAPES, SceneParams
from ftlog.store.dataset import Dataset
from ftlog.store.recovery import remove_if_empty, stage_folder

STEP = 0.0015  # the paper's offset increment, m
LIMIT = 0.0085  # the paper's offsets stay within this distance of the hole centre, m
COMMIT_EVERY = 1.0  # s: the trials done are listed together (an index rewrite each), this often


@dataclass(frozen=True)
class GridPoint:
    """One trial of the grid; `pick` seeds the peg's seat in the gripper (None: the trial's seed)."""

    shape_sides: int
    x: float
    y: float
    angle: float
    seed: int
    pick: int | None = None

    @property
    def trial_id(self) -> str:
        """Return the id the trial is stored under (deterministic, so a rerun can skip it)."""
        return trial_name(self.shape_sides, self.x, self.y, self.angle, self.seed)


def offsets(step: float = STEP, limit: float = LIMIT) -> list[float]:
    """Return the offsets k * step with |k * step| <= limit, in m."""
    count = math.floor(limit / step + 1e-9)
    return [k * step for k in range(-count, count + 1)]


def grid(
    shapes: Sequence[int] = SHAPES,
    angles: Sequence[float] = (0.0,),
    *,
    step: float = STEP,
    limit: float = LIMIT,
    seed: int = 0,
    sessions: bool = False,
) -> list[GridPoint]:
    """Return the grid points: shapes x offsets(step, limit)^2 x angles; each trial gets its own seed.

    Each trial picks the peg anew; with `sessions` the trials of one shape and angle share one
    pick (a session that collects one angle over the offsets, the peg seated once).
    """
    values = offsets(step, limit)
    points: list[GridPoint] = []
    for s, shape in enumerate(shapes):
        for x in values:
            for y in values:
                for a, angle in enumerate(angles):
                    pick = seed + 1_000_003 * (1 + s * len(angles) + a) if sessions else None
                    points.append(GridPoint(shape, x, y, angle, seed + len(points), pick))
    return points


def _run_one(point: GridPoint, scene: SceneParams, protocol: Protocol, root: str) -> dict[str, Any]:
    trial = simulate(
        (point.x, point.y, point.angle),
        scene=replace(scene, shape_sides=point.shape_sides),
        protocol=replace(
            protocol, seed=point.seed, grasp_seed=protocol.grasp_seed if point.pick is None else point.pick
        ),
        trial_id=point.trial_id,
    )
    return Dataset(root).write_file(trial)


def run_grid(
    points: Iterable[GridPoint],
    out: Path,
    *,
    scene: SceneParams | None = None,
    protocol: Protocol | None = None,
    executor: Executor | object | None = None,  # or a distributed.Client
    jobs: int | None = None,
    on_start: Callable[[int, int], None] | None = None,
    on_done: Callable[[GridPoint], None] | None = None,
) -> tuple[int, int]:
    """Simulate the points not yet in the dataset `out`; return (simulated, skipped).

    Each trial is committed soon after it is done (its file staged, then listed, at most a second
    later), so an interrupted grid continues where it stopped: the trials listed are skipped.
    """
    fresh = not Path(out).exists()
    dataset = Dataset.create(out)
    listed = set(dataset.ids())
    wanted = list(points)
    todo = [p for p in wanted if p.trial_id not in listed]
    skipped = len(wanted) - len(todo)
    if on_start is not None:
        on_start(len(todo), skipped)
    scene = scene or SceneParams()
    protocol = protocol or Protocol()
    stage = stage_folder(dataset.root, "grid-")
    task = partial(_run_one, scene=scene, protocol=protocol, root=str(stage))
    lost: list[str] = []
    done: list[dict[str, Any]] = []
    last = [time.monotonic()]

    def gone(point: GridPoint, why: str) -> None:
        lost.append(f"{point.trial_id}: {why}")

    def commit() -> None:
        if done:
            dataset.commit([(stage / str(row["file"]), row) for row in done])
            done.clear()
        last[0] = time.monotonic()

    def finished(point: GridPoint, row: dict[str, Any] | None) -> None:
        if row is not None:
            done.append(row)
        if time.monotonic() - last[0] > COMMIT_EVERY:
            commit()
        if on_done is not None:
            on_done(point)

    try:
        _run_all(todo, task, jobs, executor, gone, finished)
    finally:
        try:
            commit()
        finally:
            shutil.rmtree(stage, ignore_errors=True)
            if fresh and not len(dataset):  # this run made the folder and committed nothing in it
                remove_if_empty(dataset.root)
    if lost:
        raise FtlogError(
            f"{len(lost)} of {len(todo)} simulations did not come back (first: {lost[0]}); "
            "run the same command again: the trials written are kept and only the others run"
        )
    return len(todo), skipped


def _run_all(
    todo: list[GridPoint],
    task: Callable[[GridPoint], Any],
    jobs: int | None,
    executor: Executor | object | None,
    gone: Callable[[GridPoint, str], None],
    finished: Callable[[GridPoint, Any], None],
) -> None:
    """Run `task` over the points, in this process, a pool, or the executor; call `finished` as each ends."""
    for point, row in zip(todo, run_all(task, todo, gone, jobs=jobs, executor=executor), strict=True):
        finished(point, row if isinstance(row, dict) else None)


def parse_offset(text: str) -> tuple[float, float]:
    """Parse 'X,Y' in mm into metres."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 2:
        msg = f"--offset {text!r}: give X,Y in mm (e.g. 1.5,-3.0)"
        raise ValueError(msg)
    return float(parts[0]) / 1e3, float(parts[1]) / 1e3


def angles_of(text: str) -> list[float]:
    """Parse a list of angle offsets in degrees ('0,5,-5') into radians."""
    return [float(np.radians(float(a))) for a in text.split(",") if a.strip()]

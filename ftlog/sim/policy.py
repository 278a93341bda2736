"""The learned classifiers as a controller in MuJoCo: push, read F/T, move or turn as predicted, repeat."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ftlog.analysis.classify import Model
from ftlog.analysis.labels import T1_CLASSES, T2_CLASSES
from ftlog.core.schema import Trial
from ftlog.errors import OptionsError
from ftlog.sim.protocol import Protocol, simulate
from ftlog.sim.scene import SceneParams

# T1 actions as unit moves in the hole's frame (+x right, +y up); T2 as turns (+: counter-clockwise).
MOVES = dict(zip(T1_CLASSES, ((-1.0, 0.0), (0.0, -1.0), (1.0, 0.0), (0.0, 1.0)), strict=True))
TURNS = dict(zip(T2_CLASSES, (-1.0, 0.0, 1.0), strict=True))


@dataclass(frozen=True)
class PolicyParams:
    """How the robot experiment is run.

    Each episode starts `start_offset` m off the hole in a random direction (seeded) at `angle`
    rad. An action holds `force` N sideways (T1) or `torque` N·m about z (T2) for `action_time` s
    under admittance (`damping` N·s/m, `turn_damping` N·m·s/rad): the peg moves force / damping x
    action_time (0.5 mm by default) or turns torque / turn_damping x action_time (0.5 degrees).
    With `yielding` (the default, as the paper's robot pushes under admittance control), each
    push keeps the yaw under the T2 actions' admittance with no moment commanded, so a turned
    peg yields to the torque the hole's edges put on it, and the next action starts from where it
    turned to; without it the yaw is held still during a push.
    An episode ends when a push enters the hole, or after `max_actions`.
    """

    start_offset: float = 0.002
    angle: float = 0.0
    force: float = 20.0
    torque: float = 1.0
    damping: float = 1500.0
    turn_damping: float = 4.3
    action_time: float = 0.0375
    max_actions: int = 30
    yielding: bool = True

    @property
    def move(self) -> float:
        """Return how far one T1 action moves the peg, m."""
        return self.force / self.damping * self.action_time

    @property
    def turn(self) -> float:
        """Return how far one T2 action turns the peg, rad."""
        return self.torque / self.turn_damping * self.action_time


@dataclass
class Step:
    """One push of an episode: where the peg was, what the classifiers said, what was done."""

    x: float
    y: float
    angle: float
    t1: str | None = None
    t1_confidence: float | None = None
    t2: str | None = None
    t2_confidence: float | None = None
    entered: bool = False


@dataclass
class Episode:
    """One run of the policy from a seeded start."""

    shape: int
    seed: int
    steps: list[Step] = field(default_factory=list)
    pushes: list[Trial] = field(default_factory=list, repr=False)

    @property
    def last(self) -> Trial | None:
        """Return the last push."""
        return self.pushes[-1] if self.pushes else None

    @property
    def inserted(self) -> bool:
        """Return True when the last push entered the hole."""
        return bool(self.steps) and self.steps[-1].entered

    @property
    def actions(self) -> int:
        """Return the number of actions taken (the pushes before the one that entered)."""
        return len(self.steps) - 1 if self.inserted else len(self.steps)


def _push_duration(models: list[Model]) -> float:
    """Return how long a push must last for every model's feature window (s)."""
    seconds = []
    for model in models:
        if model.params.relative_to != "start":
            raise OptionsError(
                "the policy needs models with windows counted from the start (--relative-to start)"
            )
        samples = model.params.l + model.params.frames * model.params.d
        seconds.append(samples / (model.rate or 100.0))
    return max(seconds) + 0.02


def run_episode(
    t1: Model | None,
    t2: Model | None,
    *,
    shape: int,
    seed: int,
    params: PolicyParams | None = None,
    scene: SceneParams | None = None,
) -> Episode:
    """Run one episode: push, predict from the F/T, act, until the peg enters or actions run out.

    With no t1 model the moves are drawn at random (seeded), and so are the turns when the
    episode starts turned: the anchor a learned policy is compared against.
    """
    policy = params or PolicyParams()
    if (t1 is not None and t1.task != "t1") or (t2 is not None and t2.task != "t2"):
        raise OptionsError("the policy takes a t1 model and optionally a t2 model (--task t1, --task t2)")
    world = scene or SceneParams(shape_sides=shape)
    models = [m for m in (t1, t2) if m is not None]
    duration = _push_duration(models) if models else 2.0
    rng = np.random.default_rng(seed)
    direction = rng.uniform(0.0, 2 * math.pi)
    x, y = policy.start_offset * math.cos(direction), policy.start_offset * math.sin(direction)
    angle = policy.angle
    episode = Episode(shape=shape, seed=seed)
    for k in range(policy.max_actions + 1):
        protocol = Protocol(  # one pick per episode
            duration=duration,
            seed=seed * 1000 + k,
            grasp_seed=seed,
            turn_damping=policy.turn_damping if policy.yielding else 0.0,
        )
        trial = simulate(
            (x, y, angle), scene=world, protocol=protocol, trial_id=f"policy-n{shape}-s{seed}-{k}"
        )
        step = Step(x, y, angle, entered=bool(trial.meta.user["entered_hole"]))
        if policy.yielding:  # the wrist's yaw set point ends where the peg turned to
            angle = float(trial["Az"][-1])
        episode.steps.append(step)
        episode.pushes.append(trial)
        if step.entered or k == policy.max_actions:
            break
        if t1 is None:
            step.t1, step.t1_confidence = str(rng.choice(list(MOVES))), 0.25
        else:
            step.t1, step.t1_confidence = t1.predict([trial])[0]
        dx, dy = MOVES[step.t1]
        x, y = x + dx * policy.move, y + dy * policy.move
        if t2 is not None:
            step.t2, step.t2_confidence = t2.predict([trial])[0]
        elif t1 is None and policy.angle:  # the anchor of a turned start turns at random too
            step.t2, step.t2_confidence = str(rng.choice(list(TURNS))), 1 / 3
        angle += TURNS.get(step.t2 or "", 0.0) * policy.turn
    return episode


def summary(episodes: list[Episode]) -> list[dict[str, Any]]:
    """Return per shape: episodes, success rate (%) and mean actions of the successful ones."""
    rows = []
    for shape in sorted({e.shape for e in episodes}):
        mine = [e for e in episodes if e.shape == shape]
        done = [e for e in mine if e.inserted]
        rows.append(
            {
                "shape": shape,
                "episodes": len(mine),
                "success": 100.0 * len(done) / len(mine),
                "mean_actions": float(np.mean([e.actions for e in done])) if done else None,
            }
        )
    return rows


__all__ = ["Episode", "PolicyParams", "Step", "run_episode", "summary"]

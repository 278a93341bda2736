"""The `ftlog policy` command: the learned classifiers as the simulated robot's controller."""

from __future__ import annotations

import math
from pathlib import Path

import click

from ftlog.cli.common import console, progress_bar


@click.command("policy")
@click.argument("model_file", required=False, type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option(
    "--shape", type=click.IntRange(min=3), required=True, help="Sides of the simulated peg (200: round)."
)
@click.option(
    "--t2",
    "t2_file",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="A t2 model: also turn the peg as it predicts.",
)
@click.option(
    "--episodes",
    type=click.IntRange(min=1),
    default=20,
    show_default=True,
    help="Seeded starts, each 2 mm off the hole in a random direction.",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the first episode.")
@click.option("--angle", type=float, default=0.0, show_default=True, help="Start angle of the peg, degrees.")
@click.option(
    "--max-actions",
    type=click.IntRange(min=1),
    default=30,
    show_default=True,
    help="Actions before an episode gives up.",
)
@click.option(
    "--held-yaw",
    is_flag=True,
    help="Hold the wrist's yaw still during a push (by default it yields to the hole's torque).",
)
@click.option(
    "--rrd",
    "rrd_dir",
    type=click.Path(file_okay=False, path_type=Path),
    help="Write each episode as DIR/policy-nN-sSEED.rrd.",
)
def policy_command(
    model_file: Path | None,
    shape: int,
    t2_file: Path | None,
    episodes: int,
    seed: int,
    angle: float,
    max_actions: int,
    held_yaw: bool,
    rrd_dir: Path | None,
) -> int:
    """Run a t1 model (and a t2 model) as the controller of the simulated robot, as the paper did.

    Each episode pushes, predicts from the F/T, moves the peg 0.5 mm (20 N held for 37.5 ms
    under admittance) or turns it 0.5 degrees (1 N·m), and repeats until a push enters the hole.
    The wrist's yaw stays under admittance while it pushes, so a turned peg over the hole yields
    to the torque of its edges (--held-yaw: not). Without MODEL the moves are random: the anchor.
    """
    from ftlog.analysis.classify import load_model  # noqa: PLC0415 - scikit-learn and mujoco load only here
    from ftlog.sim.policy import PolicyParams, run_episode, summary  # noqa: PLC0415
    from ftlog.view.episode import save_episode  # noqa: PLC0415

    t1 = load_model(model_file) if model_file is not None else None
    t2 = load_model(t2_file) if t2_file is not None else None
    params = PolicyParams(angle=math.radians(angle), max_actions=max_actions, yielding=not held_yaw)
    done = []
    progress = progress_bar()
    with progress:
        task = progress.add_task("episodes", total=episodes, rate="")
        for k in range(episodes):
            episode = run_episode(t1, t2, shape=shape, seed=seed + k, params=params)
            done.append(episode)
            if rrd_dir is not None:
                rrd_dir.mkdir(parents=True, exist_ok=True)
                save_episode(episode, rrd_dir / f"policy-n{shape}-s{seed + k}.rrd")
            progress.update(task, advance=1)
    for row in summary(done):
        mean = "-" if row["mean_actions"] is None else f"{row['mean_actions']:.1f}"
        who = (
            "random moves"
            if t1 is None
            else f"{t1.model} ({t1.task})" + (f" + {t2.model} (t2)" if t2 else "")
        )
        console.print(
            f"n = {row['shape']}, {who}: {row['episodes']} episodes, {row['success']:.0f} % inserted, "
            f"{mean} actions on average when inserted",
            markup=False,
        )
    return 0


__all__ = ["policy_command"]

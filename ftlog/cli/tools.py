"""`ftlog export`, `ftlog simulate` and `ftlog replay`: trials written out, simulated and replayed."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import click

from ftlog.cli.common import (
    Location,
    console,
    engine_options,
    progress_bar,
    read_spec,
    reader_options,
    storage_options,
)
from ftlog.core.vocab import EXPORT_FORMATS, counted
from ftlog.errors import OptionsError

Work = tuple[int | None, object | None]  # who simulates: -j local processes, or a Dask cluster's Client


@click.command("export")
@click.argument("paths", nargs=-1, required=True, type=Location(exists=True))
@click.option("-o", "--out", required=True, type=click.Path(path_type=Path), help="The folder to write into.")
@click.option(
    "--to",
    "formats",
    required=True,
    multiple=True,
    type=click.Choice(list(EXPORT_FORMATS)),
    help="csv (the paper's layout, mm and degrees), rosbag1, rosbag2 (MCAP storage), rosbag2-sqlite3, mcap, "
    "rrd (a Rerun recording with the trial layout); repeat it for several, each file its own ending.",
)
@storage_options
@reader_options
def export_command(paths: tuple[Path, ...], out: Path, formats: tuple[str, ...], **kwargs: Any) -> int:  # noqa: ANN401
    """Write the trials of a dataset or any input as CSV, ROS 1 or 2 bags, MCAP or Rerun files.

    Topics: /ft_sensor/wrench (WrenchStamped), /peg_pose (PoseStamped, relative to the hole) and
    /tf (child frame 'peg'); one file or bag per trial.
    """
    from ftlog.export.writers import export_all  # noqa: PLC0415 - the library loads with the command
    from ftlog.inputs.read import read_all  # noqa: PLC0415

    for fmt, written in export_all(lambda: read_all(paths, read_spec(kwargs)), out, formats).items():
        names = ", ".join(p.name for p in written[:5]) + (" …" if len(written) > 5 else "")
        console.print(f"{counted(len(written), 'trial')} written as {fmt} to {out}: {names}", markup=False)
    return 0


@click.command("simulate")
@click.option("-o", "--out", required=True, type=click.Path(path_type=Path),
              help="The dataset folder to write, or X.rrd for Rerun (one recording per trial).")  # fmt: skip
@click.option("--shape", "shape", type=click.IntRange(min=3), default=4, show_default=True,
              help="Sides of the peg's n-gon (200: round).")  # fmt: skip
@click.option(
    "--offset", default="0,0", show_default=True, metavar="X,Y", help="Peg offset from the hole, mm."
)
@click.option("--angle", type=float, default=0.0, show_default=True, help="Peg angle offset, degrees.")
@click.option("--grid", is_flag=True, help="Run the paper's grid: shapes x offsets x angles (see below).")
@click.option("--shapes", default="3,4,5,6,200", show_default=True, metavar="N,…", help="Grid: the shapes.")
@click.option("--angles", default="0", show_default=True, metavar="DEG,…", help="Grid: the angle offsets.")
@click.option("--step", type=float, default=1.5, show_default=True, help="Grid: offset increment, mm.")
@click.option("--limit", type=float, default=8.5, show_default=True, help="Grid: largest offset, mm.")
@click.option("--duration", type=click.FloatRange(min=0.1), default=10.0, show_default=True,
              help="Seconds recorded after the tare (the paper pushes for 10 s).")  # fmt: skip
@click.option(
    "--seed", type=int, default=0, show_default=True, help="Noise seed (the grid adds the trial's index)."
)
@click.option("--no-noise", is_flag=True, help="Record the sensor without the FT-150's noise and resolution.")
@click.option("--position-error", type=click.FloatRange(min=0, max=5), default=0.0, show_default=True,
              help="Spread (sd per axis, mm) of the peg's true place; the pose is the command.")  # fmt: skip
@click.option("--grasp-tilt", type=click.FloatRange(min=0, max=1), default=0.0, show_default=True,
              help="Spread (sd per axis, degrees) of the peg's tilt in the gripper, per pick.")  # fmt: skip
@click.option("--sessions", is_flag=True,
              help="Grid: one pick per shape and angle (a session per angle), not per trial.")  # fmt: skip
@click.option(
    "--clearance", type=float, default=0.5, show_default=True, help="Hole clearance across flats, mm."
)
@click.option(
    "--chamfer", type=float, default=0.0, show_default=True, help="45-degree chamfer of the hole edge, mm."
)
@click.option("--friction", type=float, default=0.3, show_default=True, help="Sliding friction (PLA on PLA).")
@click.option("--grasp-stiffness", type=click.FloatRange(min=0, min_open=True), default=3000.0,
              show_default=True,
              help="Grasp hinge stiffness, N·m/rad: lower tilts the peg more at contact.")  # fmt: skip
@click.option("--noslip", type=click.IntRange(min=0), default=0, show_default=True,
              help="MuJoCo no-slip iterations: a peg on an edge stops creeping (slower).")  # fmt: skip
@click.option("--to", "formats", multiple=True, type=click.Choice(list(EXPORT_FORMATS)),
              help="Also write the trials in this format, under OUT/FORMAT/ (repeatable).")  # fmt: skip
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=None, help="Grid: worker processes.")
@engine_options
def simulate_command(
    out: Path,
    shape: int,
    offset: str,
    angle: float,
    grid: bool,
    shapes: str,
    angles: str,
    step: float,
    limit: float,
    duration: float,
    seed: int,
    no_noise: bool,
    position_error: float,
    grasp_tilt: float,
    sessions: bool,
    clearance: float,
    chamfer: float,
    friction: float,
    grasp_stiffness: float,
    noslip: int,
    formats: tuple[str, ...],
    jobs: int | None,
    scheduler: str | None,
    cluster: str | None,
) -> int:
    """Simulate trials of the paper's protocol in MuJoCo (push down with 30 N at an offset).

    One trial by default; with --grid every shape x the offset grid (multiples of --step within
    --limit in x and y) x --angles, in parallel (this machine's processes, or a Dask cluster:
    --scheduler, --cluster), resumable: trials already in OUT are skipped.
    Ground truth (true contact and settling times, whether the peg entered) is in meta.user.
    """
    from ftlog.batch.cluster import engine  # noqa: PLC0415
    from ftlog.export.writers import export  # noqa: PLC0415
    from ftlog.sim import Protocol, SceneParams  # noqa: PLC0415 - mujoco loads only here
    from ftlog.sim.grid import GridPoint, angles_of, parse_offset  # noqa: PLC0415
    from ftlog.sim.grid import grid as make_grid  # noqa: PLC0415
    from ftlog.store.dataset import Dataset  # noqa: PLC0415

    try:
        x, y = parse_offset(offset)
        shape_list = [int(s) for s in shapes.split(",") if s.strip()]
        angle_list = angles_of(angles)
    except ValueError as exc:
        raise click.BadParameter(str(exc)) from None
    scene = SceneParams(
        shape_sides=shape,
        clearance=clearance / 1e3,
        chamfer=chamfer / 1e3,
        friction=friction,
        grasp_stiffness=grasp_stiffness,
        noslip=noslip,
    )
    protocol = Protocol(
        duration=duration,
        noise=not no_noise,
        seed=seed,
        position_error=position_error / 1e3,
        grasp_tilt=math.radians(grasp_tilt),
    )
    if sessions and not grid:
        raise click.UsageError("--sessions groups the trials of a --grid; one trial is one pick")
    if grid:
        points = make_grid(
            shape_list, angle_list, step=step / 1e3, limit=limit / 1e3, seed=seed, sessions=sessions
        )
    else:
        points = [GridPoint(shape, x, y, math.radians(angle), seed)]
    if out.suffix == ".rrd":  # simulated into a dataset of its own that becomes the .rrd
        if formats:
            raise click.UsageError("--to writes files beside a dataset folder; -o X.rrd makes none")
        with engine(scheduler, cluster) as executor:
            return _simulate_to_rrd(out, points, scene, protocol, (jobs, executor))
    with engine(scheduler, cluster) as executor:
        made, skipped = _simulate(points, out, scene, protocol, (jobs, executor))
    dataset = Dataset(out)
    console.print(
        f"{made} trials simulated, {skipped} already in {out} kept; the dataset holds {len(dataset)}"
    )
    if formats:
        trials = list(dataset)
        for fmt in formats:
            written = export(trials, out / fmt, fmt)
            console.print(f"{counted(len(written), 'trial')} written as {fmt} to {out / fmt}")
    return 0


def _simulate(points: list[Any], out: Path, scene: Any, protocol: Any, work: Work) -> tuple[int, int]:  # noqa: ANN401
    """Run the grid points into the dataset `out` with the progress bar; return (made, kept)."""
    from ftlog.sim.grid import run_grid  # noqa: PLC0415

    progress = progress_bar()
    with progress:
        task = progress.add_task("simulating", total=None, rate="")
        return run_grid(
            points, out, scene=scene, protocol=protocol, jobs=work[0], executor=work[1],
            on_start=lambda total, _: progress.update(task, total=total),
            on_done=lambda _: progress.update(task, advance=1),
        )  # fmt: skip


def _simulate_to_rrd(out: Path, points: list[Any], scene: Any, protocol: Any, work: Work) -> int:  # noqa: ANN401
    """Simulate into a scratch dataset beside `out`, then write its trials as one .rrd, atomically."""
    from ftlog.store.atomic import writable_file  # noqa: PLC0415
    from ftlog.store.dataset import Dataset  # noqa: PLC0415
    from ftlog.store.recovery import scratch_folder  # noqa: PLC0415
    from ftlog.view.rrdfiles import save_rrds  # noqa: PLC0415

    writable_file(out)
    with scratch_folder("simulate", out.parent) as scratch:
        folder = Path(scratch) / "dataset"
        _simulate(points, folder, scene, protocol, work)
        trials = list(Dataset(folder))
        save_rrds(trials, out)
    console.print(f"{len(trials)} trials simulated and written to {out}, one recording each", markup=False)
    return 0


@click.command("replay")
@click.argument("path", type=click.Path(exists=True, path_type=Path))
@click.option("-o", "--out", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="The .rrd to write (one trial) or a folder (one .rrd per trial).")  # fmt: skip
@reader_options
def replay_command(path: Path, out: Path, **kwargs: Any) -> int:  # noqa: ANN401
    """Replay recorded trials in MuJoCo: their x, y, yaw drive the peg, z pushes with 30 N live.

    The recording shows the recorded trial (pose, peg and hole in 3D) with the simulated F/T
    beside the recorded F/T, and their difference as series. The pose must be relative to the hole.
    """
    from ftlog.core.names import NameBook  # noqa: PLC0415
    from ftlog.inputs.read import read_all  # noqa: PLC0415
    from ftlog.sim.replay import replay  # noqa: PLC0415
    from ftlog.view.compare import save_replay  # noqa: PLC0415 - rerun and mujoco load only here

    trials = read_all([path], read_spec(kwargs))
    if out.suffix != ".rrd":
        out.mkdir(parents=True, exist_ok=True)
    elif len(trials) != 1:
        raise OptionsError(f"{len(trials)} trials: give a folder to -o for one .rrd each")
    names = NameBook()
    for trial in trials:
        target = out if out.suffix == ".rrd" else out / f"{names.name(trial.meta.id)}-replay.rrd"
        save_replay(trial, replay(trial), target)
        console.print(f"{trial.meta.id}: replayed into {target}", markup=False)
    return 0


__all__ = ["export_command", "replay_command", "simulate_command"]

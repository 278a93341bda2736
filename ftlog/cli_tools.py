"""The `ftlog` commands beyond convert and info: export, simulate, view, replay (on the same app)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import urllib.parse
from pathlib import Path
from typing import Any

import click
import numpy as np

from ftlog.cli import _input_options, _read_all, _reader_args, app, console, progress_bar
from ftlog.dataset import Dataset
from ftlog.errors import OptionsError
from ftlog.export import FORMATS as EXPORT_FORMATS
from ftlog.export import export
from ftlog.names import NameBook


@app.command("export")
@click.argument("path", type=click.Path(exists=True, path_type=Path))
@click.option("-o", "--out", required=True, type=click.Path(path_type=Path), help="The folder to write into.")
@click.option(
    "--to",
    "fmt",
    required=True,
    type=click.Choice(list(EXPORT_FORMATS)),
    help="csv (the paper's layout, mm and degrees), rosbag1, rosbag2 (MCAP storage), rosbag2-sqlite3, mcap, "
    "rrd (a Rerun recording with the trial layout).",
)
@_input_options
def export_command(path: Path, out: Path, fmt: str, **kwargs: Any) -> int:  # noqa: ANN401
    """Write the trials of a dataset or any input as CSV, ROS 1 or 2 bags, MCAP or Rerun files.

    Topics: /ft_sensor/wrench (WrenchStamped), /peg_pose (PoseStamped, relative to the hole) and
    /tf (child frame 'peg'); one file or bag per trial.
    """
    format_, options, spec = _reader_args(kwargs)
    written = export(_read_all([path], format_, options, spec), out, fmt)
    names = ", ".join(p.name for p in written[:5]) + (" …" if len(written) > 5 else "")
    console.print(f"{len(written)} trials written as {fmt} to {out}: {names}", markup=False)
    return 0


@app.command("simulate")
@click.option(
    "-o", "--out", required=True, type=click.Path(path_type=Path), help="The dataset folder to write."
)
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
@click.option(
    "--clearance", type=float, default=0.5, show_default=True, help="Hole clearance across flats, mm."
)
@click.option(
    "--chamfer", type=float, default=0.0, show_default=True, help="45-degree chamfer of the hole edge, mm."
)
@click.option("--friction", type=float, default=0.3, show_default=True, help="Sliding friction (PLA on PLA).")
@click.option("--grasp-stiffness", type=float, default=20.0, show_default=True,
              help="Grasp hinge stiffness, N·m/rad: lower tilts the peg more at contact.")  # fmt: skip
@click.option("--noslip", type=click.IntRange(min=0), default=0, show_default=True,
              help="MuJoCo no-slip iterations: a peg on an edge stops creeping (slower).")  # fmt: skip
@click.option("--to", "formats", multiple=True, type=click.Choice(list(EXPORT_FORMATS)),
              help="Also write the trials in this format, under OUT/FORMAT/ (repeatable).")  # fmt: skip
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=None, help="Grid: worker processes.")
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
    clearance: float,
    chamfer: float,
    friction: float,
    grasp_stiffness: float,
    noslip: int,
    formats: tuple[str, ...],
    jobs: int | None,
) -> int:
    """Simulate trials of the paper's protocol in MuJoCo (push down with 30 N at an offset).

    One trial by default; with --grid every shape x the offset grid (multiples of --step within
    --limit in x and y) x --angles, in parallel, resumable: trials already in OUT are skipped.
    Ground truth (true contact and settling times, whether the peg entered) is in meta.user.
    """
    from ftlog.sim import Protocol, SceneParams  # noqa: PLC0415 - mujoco loads only here
    from ftlog.sim.grid import GridPoint, angles_of, parse_offset, run_grid  # noqa: PLC0415
    from ftlog.sim.grid import grid as make_grid  # noqa: PLC0415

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
    protocol = Protocol(duration=duration, noise=not no_noise, seed=seed)
    if grid:
        points = make_grid(shape_list, angle_list, step=step / 1e3, limit=limit / 1e3, seed=seed)
    else:
        points = [GridPoint(shape, x, y, float(np.radians(angle)), seed)]
    progress = progress_bar()
    with progress:
        task = progress.add_task("simulating", total=None)
        made, skipped = run_grid(
            points, out, scene=scene, protocol=protocol, jobs=jobs,
            on_start=lambda total, _: progress.update(task, total=total),
            on_done=lambda _: progress.update(task, advance=1),
        )  # fmt: skip
    dataset = Dataset(out)
    console.print(
        f"{made} trials simulated, {skipped} already in {out} kept; the dataset holds {len(dataset)}"
    )
    if formats:
        trials = list(dataset)
        for fmt in formats:
            written = export(trials, out / fmt, fmt)
            console.print(f"{len(written)} trials written as {fmt} to {out / fmt}")
    return 0


@app.command("view")
@click.argument("paths", nargs=-1, required=True, type=click.Path(exists=True, path_type=Path))
@click.option("--save", type=click.Path(dir_okay=False, path_type=Path),
              help="Write the recording to this .rrd (one trial) instead of viewing it.")  # fmt: skip
@click.option("--save-blueprint", type=click.Path(dir_okay=False, path_type=Path),
              help="Write the layout alone as a Rerun blueprint file (.rbl) and stop.")  # fmt: skip
@click.option("--web", is_flag=True, help="Serve the web viewer (the default where there is no display).")
@click.option("--bind", default="127.0.0.1", show_default=True, help="Address the web viewer listens on.")
@click.option("--port", type=click.IntRange(min=1, max=65535), default=9090, show_default=True,
              help="Port of the web viewer page (the data is served on the next port).")  # fmt: skip
@click.option("--blueprint", type=click.Choice(["trial", "overview", "sim"]), default=None,
              help="The layout: trial (the default; one recording per trial), overview (one recording "
              "comparing them all), sim (recorded against simulated F/T, as replay writes). Given with "
              ".rrd files, it replaces their own layout.")  # fmt: skip
@_input_options
def view_command(
    paths: tuple[Path, ...],
    save: Path | None,
    save_blueprint: Path | None,
    web: bool,
    bind: str,
    port: int,
    blueprint: str | None,
    **kwargs: Any,  # noqa: ANN401 - the shared input options
) -> int:
    """Look at trials in Rerun: .rrd files as they are, anything else converted on the fly.

    Opens the native viewer where there is a display; otherwise, or with --web, serves the web
    viewer on --bind (127.0.0.1 unless told) and prints its address.
    """
    format_, options, spec = _reader_args(kwargs)
    from ftlog.blueprints import get  # noqa: PLC0415 - rerun loads only here
    from ftlog.recording import APPLICATION, rerun_binary, save_overview, save_rrd, save_rrds  # noqa: PLC0415

    recordings = [p for p in paths if p.suffix == ".rrd"]
    others = [p for p in paths if p.suffix != ".rrd"]
    trials = _read_all(others, format_, options, spec) if others else []
    layout = blueprint or "trial"
    if save_blueprint is not None:
        get(layout, trials).save(APPLICATION, save_blueprint)
        console.print(f"the {layout} layout written to {save_blueprint}", markup=False)
        return 0
    if layout == "overview" and not trials:
        raise OptionsError("--blueprint overview compares the trials of inputs that are not .rrd files")
    if save is not None:
        if recordings or not trials:
            raise OptionsError("--save writes the trials of inputs that are not .rrd files")
        if layout == "overview":
            save_overview(trials, save)
        else:
            save_rrds(trials, save, blueprint=layout)
        console.print(f"{len(trials)} trials written to {save}", markup=False)
        return 0
    folder = Path(tempfile.mkdtemp(prefix="ftlog-view-"))
    if layout == "overview":
        recordings.append(save_overview(trials, folder / "overview.rrd"))
    else:
        recordings += [save_rrd(t, folder / f"{i:04d}.rrd", blueprint=layout) for i, t in enumerate(trials)]
        if blueprint is not None and len(recordings) > len(trials):  # .rrd files take the chosen layout
            get(layout, trials).save(APPLICATION, folder / "layout.rbl")
            recordings.append(folder / "layout.rbl")
    viewer = rerun_binary()
    if not web and (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return _run_viewer([viewer, *map(str, recordings)])
    data_port = port + 1
    url = f"http://{bind}:{port}/?url=" + urllib.parse.quote(
        f"rerun+http://{bind}:{data_port}/proxy", safe=""
    )
    console.print(f"serving the Rerun web viewer at {url} (Ctrl-C to stop)", markup=False)
    command = [
        viewer,
        "--serve-web",
        "--bind",
        bind,
        "--web-viewer-port",
        str(port),
        "--port",
        str(data_port),
    ]
    return _run_viewer([*command, *map(str, recordings)])


def _run_viewer(command: list[str]) -> int:
    """Run the viewer until it ends or the user stops it; it never outlives ftlog."""
    viewer = subprocess.Popen(command, start_new_session=True)  # noqa: S603 - our own viewer binary
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))  # a stopped ftlog stops its viewer too
    try:
        return viewer.wait()
    except KeyboardInterrupt:
        return 0
    finally:
        if viewer.poll() is None:
            os.killpg(viewer.pid, signal.SIGTERM)
            viewer.wait(timeout=10)


@app.command("replay")
@click.argument("path", type=click.Path(exists=True, path_type=Path))
@click.option("-o", "--out", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="The .rrd to write (one trial) or a folder (one .rrd per trial).")  # fmt: skip
@_input_options
def replay_command(path: Path, out: Path, **kwargs: Any) -> int:  # noqa: ANN401
    """Replay recorded trials in MuJoCo: their x, y, yaw drive the peg, z pushes with 30 N live.

    The recording shows the recorded trial (pose, peg and hole in 3D) with the simulated F/T
    beside the recorded F/T, and their difference as series. The pose must be relative to the hole.
    """
    from ftlog.recording import save_replay  # noqa: PLC0415 - rerun and mujoco load only here
    from ftlog.sim.replay import replay  # noqa: PLC0415

    format_, options, spec = _reader_args(kwargs)
    trials = _read_all([path], format_, options, spec)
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

"""`ftlog view`: trials in the Rerun viewer, native or web, converted on the fly where they are no .rrd."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import click

from ftlog.cli.common import Location, console, err, read_spec, reader_options, storage_options
from ftlog.cli.live import follow_options
from ftlog.core.vocab import LOCAL_VIEWER, counted
from ftlog.errors import OptionsError
from ftlog.view.views import OFFERED, VIEWS, view_of


@click.command("view")
@click.argument("paths", nargs=-1, required=True, type=Location(exists=True))
@click.option("--save", type=click.Path(dir_okay=False, path_type=Path),
              help="Write the recording to this .rrd (one trial) instead of viewing it.")  # fmt: skip
@click.option("--save-blueprint", type=click.Path(dir_okay=False, path_type=Path),
              help="Write the layout alone as a Rerun blueprint file (.rbl) and stop.")  # fmt: skip
@click.option("--web", is_flag=True, help="Serve the web viewer (the default where there is no display).")
@click.option("--bind", default="127.0.0.1", show_default=True, help="Address the web viewer listens on.")
@click.option("--port", type=click.IntRange(min=1, max=65535), default=9090, show_default=True,
              help="Port of the web viewer page (the data is served on the next port).")  # fmt: skip
@click.option("--connect", "connect", is_flag=False, flag_value=LOCAL_VIEWER, default=None, metavar="[URL]",
              help=f"Send the recordings to a Rerun viewer already running at URL (default {LOCAL_VIEWER}, "
              "where `rerun` listens) instead of starting one.")  # fmt: skip
@click.option("--blueprint", type=click.Choice(list(OFFERED)), default=None,
              help="The view (trial unless given): " + "; ".join(f"{n}, {VIEWS[n].help}" for n in OFFERED)
              + ". Given with .rrd files, its layout replaces their own.")  # fmt: skip
@follow_options
@click.option(
    "--model",
    "model_path",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="With --follow: a model of `ftlog train`, each push's prediction once its window is in.",
)
@click.option(
    "--report",
    "report_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="With --follow: write the session's report (samples, phases, predictions, drops) as JSON.",
)
@click.option("--trace", "trace_path", type=click.Path(dir_okay=False, path_type=Path), hidden=True)
@storage_options
@reader_options
def view_command(
    paths: tuple[Path, ...],
    save: Path | None,
    save_blueprint: Path | None,
    web: bool,
    bind: str,
    port: int,
    connect: str | None,
    blueprint: str | None,
    follow: bool,
    idle: float | None,
    model_path: Path | None,
    report_path: Path | None,
    trace_path: Path | None,
    **kwargs: Any,  # noqa: ANN401 - the shared input options
) -> int:
    """Look at trials in Rerun: .rrd files as they are, anything else converted on the fly.

    Opens the native viewer where there is a display; otherwise, or with --web, serves the web
    viewer on --bind (127.0.0.1 unless told) and prints its address. With --connect the
    recordings go to a viewer that is already running.
    With --follow, one recording being written is shown as it grows, its phases (and, with
    --model, each push's prediction) said as they are found.
    """
    if connect is not None:  # rerun's own log lines say again, in many, the one line ftlog says
        os.environ.setdefault("RUST_LOG", "off")  # read when rerun is first imported, below
    if follow:
        return _follow(
            paths, kwargs, save, connect, web, bind, port, idle, model_path, report_path, trace_path
        )
    if idle is not None or model_path is not None or report_path is not None:
        raise OptionsError("--idle, --model and --report go with --follow")
    from ftlog.inputs.read import read_all  # noqa: PLC0415
    from ftlog.view.viewer import (  # noqa: PLC0415
        has_display,
        is_loopback,
        listening,
        native_command,
        run_viewer,
        send_to_viewer,
        web_command,
    )

    recordings = [p for p in paths if isinstance(p, Path) and p.suffix == ".rrd"]
    others = [p for p in paths if p not in recordings]  # datasets and inputs, local or at a URL
    trials = read_all(others, read_spec(kwargs)) if others else []
    view = view_of(blueprint or "trial")
    if save_blueprint is not None:
        view.save_layouts(trials, save_blueprint, _applications(recordings))
        console.print(f"the {view.name} layout written to {save_blueprint}", markup=False)
        return 0
    if view.whole and not trials:
        raise OptionsError(f"--blueprint {view.name} compares the trials of inputs that are not .rrd files")
    if save is not None:
        if recordings or not trials:
            raise OptionsError("--save writes the trials of inputs that are not .rrd files")
        view.save_all(trials, save)
        console.print(f"{counted(len(trials), 'trial')} written to {save}", markup=False)
        return 0
    if connect is not None:
        listening(connect)  # before any work: a viewer must be there
    with tempfile.TemporaryDirectory(prefix="ftlog-view-") as scratch:  # removed on exit, Ctrl-C too
        folder = Path(scratch)
        given = list(recordings)
        groups = view.groups(trials)
        listed = len(given) + len(groups) > 1  # shown together: each layout opens their list
        recordings += [view.save(g, folder / f"{i:04d}.rrd", listed=listed) for i, g in enumerate(groups)]
        if connect is not None:
            chosen = view.layout(trials) if blueprint is not None else None
            made = [view.layout(group, listed=listed) for group in groups]
            pairs = [(p, chosen) for p in given] + list(zip(recordings[len(given) :], made, strict=True))
            sent = send_to_viewer(pairs, connect)
            console.print(f"{sent} recordings sent to the viewer at {connect}", markup=False)
            return 0
        if blueprint is not None and given:  # the .rrd files given take the chosen layout, each recording
            recordings.append(view.save_layouts([], folder / "layout.rbl", _applications(given)))
        if not web and has_display():
            return run_viewer(native_command(recordings))
        if not is_loopback(bind):
            err.print(
                f"WARNING: --bind {bind} serves the viewer and its data, unauthenticated, to every machine "
                "that reaches this address; use 127.0.0.1 (the default) unless that is what you want",
                markup=False,
            )
        command, url = web_command(recordings, bind=bind, port=port)
        console.print(f"serving the Rerun web viewer at {url} (Ctrl-C to stop)", markup=False)
        return run_viewer(command)


def _follow(
    paths: tuple[Path, ...], kwargs: dict[str, Any], save: Path | None, connect: str | None, web: bool,
    bind: str, port: int, idle: float | None, model_path: Path | None, report_path: Path | None,
    trace_path: Path | None,
) -> int:  # fmt: skip
    """Show one recording being written (`--follow`)."""
    from ftlog.cli.live import follow_view  # noqa: PLC0415

    if len(paths) != 1 or not isinstance(paths[0], Path):
        raise OptionsError(
            "--follow shows one local recording being written (.mcap, a ROS 2 bag folder, .csv)"
        )
    options = read_spec(kwargs).options
    return follow_view(paths[0], topic=options.wrench_topic, idle=idle, options=options, save_rrd=save,
                       connect=connect, web=web, bind=bind, port=port, model_path=model_path, no_phases=False,
                       report_path=report_path, trace_path=trace_path)  # fmt: skip


def _applications(recordings: list[Path]) -> list[str]:
    """Return the applications of the recordings in some .rrd files (each keeps one layout)."""
    from rerun.chunk import RrdReader  # noqa: PLC0415 - rerun loads only here

    return [store.application_id for path in recordings for store in RrdReader(path).recordings()]


__all__ = ["view_command"]

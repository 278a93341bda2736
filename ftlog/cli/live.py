"""`ftlog record`, `view --follow` and `convert --follow`: live data, shown and analysed as it lands."""

from __future__ import annotations

import os
import signal
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import click

from ftlog.cli.common import console, err
from ftlog.errors import OptionsError

if TYPE_CHECKING:
    import rerun as rr

    from ftlog.live.recorder import McapRecorder
    from ftlog.live.samples import Source
    from ftlog.live.session import Report

F = Callable[..., Any]


def live_options(command: F) -> F:
    """Add the options every live command shares: where the stream is shown, the model, the reports."""
    for option in reversed([
        click.option("--save", "save_rrd", type=click.Path(dir_okay=False, path_type=Path),
                     help="Write the live recording to this .rrd (at the end) instead of a viewer."),
        click.option("--connect", default=None, metavar="URL",
                     help="Send the live recording to a Rerun viewer running at URL (its gRPC address)."),
        click.option("--web", is_flag=True, help="Serve the web viewer (the default with no display)."),
        click.option("--bind", default="127.0.0.1", show_default=True, help="Where the web viewer listens."),
        click.option("--port", type=click.IntRange(min=1, max=65534), default=9090, show_default=True,
                     help="Port of the web viewer page (the data on the next port)."),
        click.option("--model", "model_path", type=click.Path(exists=True, dir_okay=False, path_type=Path),
                     help="A model of `ftlog train`: each push's prediction once its window is in."),
        click.option("--no-phases", is_flag=True, help="Do not segment the contact phases online."),
        click.option("--report", "report_path", type=click.Path(dir_okay=False, path_type=Path),
                     help="Write the session's report (samples, phases, predictions, drops) as JSON."),
        click.option("--trace", "trace_path", type=click.Path(dir_okay=False, path_type=Path), hidden=True,
                     help="One JSON line per batch: when it landed and was sent on (for benchmarks)."),
    ]):  # fmt: skip
        command = option(command)
    return command


def follow_options(command: F) -> F:
    """Add --follow and --idle (view and convert)."""
    command = click.option(
        "--idle", type=click.FloatRange(min=0, min_open=True), default=None, metavar="SECONDS",
        help="With --follow: end after this long without growth (else when the writer closes it).",
    )(command)  # fmt: skip
    return click.option(
        "--follow", is_flag=True,
        help="Read one recording while it is written (.mcap, bag folder, .bag.active, .csv; docs/live.md).",
    )(command)  # fmt: skip


@click.command("record")
@click.argument("source")
@click.option("-o", "--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="The MCAP file to write (WrenchStamped messages); never overwritten.")  # fmt: skip
@click.option("--view", "show", is_flag=True, help="Show the stream in the Rerun viewer while recording.")
@click.option("--seconds", type=click.FloatRange(min=0, min_open=True), default=None,
              help="Stop after this long (else at Ctrl-C, or when the sensor stops).")  # fmt: skip
@click.option(
    "--samples", type=click.IntRange(min=0), default=0, help="Stop after this many samples (0: no limit)."
)
@click.option("--rate", type=click.FloatRange(min=0, min_open=True), default=None,
              help="The sensor's rate (Hz): samples timed by their sequence, not their receipt.")  # fmt: skip
@click.option("--calibration", default=None, metavar="URL",
              help="An ATI box's calibration page (http://BOX/netftapi2.xml): counts per unit.")  # fmt: skip
@click.option("--counts-per-force", type=float, default=None, help="An ATI box's counts per N (its cfgcpf).")
@click.option(
    "--counts-per-torque", type=float, default=None, help="An ATI box's counts per N·m (its cfgcpt)."
)
@click.option("--timeout", type=click.FloatRange(min=0, min_open=True), default=2.0, show_default=True,
              help="Seconds of silence after which the sensor is taken to have stopped.")  # fmt: skip
@live_options
def record_command(
    source: str, out: Path | None, show: bool, seconds: float | None, samples: int, rate: float | None,
    calibration: str | None, counts_per_force: float | None, counts_per_torque: float | None, timeout: float,
    **kwargs: Any,  # noqa: ANN401 - the live options
) -> int:  # fmt: skip
    """Record an F/T sensor off the network into an MCAP file, and show it live.

    SOURCE is netft://HOST[:PORT] (an ATI Net F/T box's RDT stream over UDP, port 49152) or
    robotiq://HOST[:PORT] (a Robotiq FT sensor's TCP stream, port 63351). Phases are found as
    they happen; with --model, each push's prediction. Ctrl-C ends the recording: the file is
    then complete (a kill -9 leaves it readable up to its last chunk, at most 0.25 s before).
    """
    from ftlog.live.sensors import Calibration, NetFT, RobotiqStream, read_calibration  # noqa: PLC0415

    if out is None and not (show or kwargs["save_rrd"] or kwargs["connect"]):
        raise OptionsError(
            "record: give -o FILE.mcap, --view, --save X.rrd or --connect URL (else nothing is kept)"
        )
    live: Source
    if source.startswith("netft://"):
        cal = read_calibration(calibration) if calibration else None
        if counts_per_force or counts_per_torque:
            if cal is not None:
                raise OptionsError("give --calibration or --counts-per-force/--counts-per-torque, not both")
            cal = Calibration(counts_per_force or 1e6, counts_per_torque or 1e6)
        live = NetFT(source, calibration=cal, rate=rate, samples=samples, timeout=timeout)
    elif source.startswith("robotiq://"):
        if calibration or counts_per_force or counts_per_torque:
            raise OptionsError(
                "--calibration and counts per unit are an ATI box's; a Robotiq stream is in N, N·m"
            )
        live = RobotiqStream(source, rate=rate, samples=samples, timeout=timeout)
    else:
        raise OptionsError(f"{source!r}: record reads netft://HOST[:PORT] or robotiq://HOST[:PORT]")
    name = out.stem if out is not None else "live"
    return _session(live, name, out=out, show=show, seconds=seconds, **kwargs)


def follow_view(path: Path, *, topic: str | None, idle: float | None, options: Any, **kwargs: Any) -> int:  # noqa: ANN401
    """Show a recording being written, as it grows (`ftlog view --follow`)."""
    from ftlog.live.tail import follower  # noqa: PLC0415

    live = follower(path, topic=topic, idle=idle, options=options)
    return _session(live, path.stem, out=None, show=True, seconds=None, **kwargs)


def follow_progress(path: Path, *, topic: str | None, idle: float | None, options: Any) -> Path:  # noqa: ANN401
    """Follow a recording being written, saying its phases as they happen (`ftlog convert --follow`).

    Return the finished recording: the same path, or NAME.bag for a NAME.bag.active renamed at its end.
    """
    from ftlog.live.session import run, stopped_by_signals  # noqa: PLC0415
    from ftlog.live.tail import follower  # noqa: PLC0415

    live = follower(path, topic=topic, idle=idle, options=options)
    console.print(
        f"following {path} (it ends when the writer closes it; Ctrl-C ends it sooner)", markup=False
    )
    with stopped_by_signals(live):
        report = run(live, said=lambda line: console.print(line, markup=False))
    for line in report.summary():
        console.print(line, markup=False)
    closed = path.with_name(path.name.removesuffix(".active"))
    return closed if path.name.endswith(".bag.active") and not path.exists() and closed.exists() else path


def _session(
    live: Source, name: str, *, out: Path | None, show: bool, seconds: float | None, save_rrd: Path | None,
    connect: str | None, web: bool, bind: str, port: int, model_path: Path | None, no_phases: bool,
    report_path: Path | None, trace_path: Path | None,
) -> int:  # fmt: skip
    """Run one live session with its recorder, its view and its model; print the summary."""
    from ftlog.live.session import LiveView, run, stopped_by_signals, write_report  # noqa: PLC0415

    model = None
    if model_path is not None:
        from ftlog.analysis.classify import load_model  # noqa: PLC0415

        model = load_model(model_path)
    if save_rrd is not None and save_rrd.suffix != ".rrd":
        raise OptionsError(f"--save {save_rrd}: a Rerun recording must end in .rrd")
    with ExitStack() as stack:
        recorder = None
        if out is not None:
            from ftlog.live.recorder import McapRecorder  # noqa: PLC0415

            recorder = McapRecorder(out)
            stack.push(_closer(recorder))
        view = None
        viewer: subprocess.Popen[bytes] | None = None
        if show or save_rrd is not None or connect is not None:
            rec, viewer = stack.enter_context(
                _rerun(name, save_rrd, connect, web, bind, port, model is not None)
            )
            view = LiveView(rec)
        trace: IO[str] | None = stack.enter_context(trace_path.open("w")) if trace_path else None
        console.print(f"reading {live.name} (Ctrl-C ends it)", markup=False)
        with stopped_by_signals(live) as received:
            report = run(live, recorder=recorder, view=view, model=model, phases=not no_phases, trace=trace,
                         seconds=seconds, said=lambda line: console.print(line, markup=False))  # fmt: skip
    _said(report, out, save_rrd)
    if report_path is not None:
        write_report(report, report_path)
    if viewer is not None and signal.SIGTERM in received:  # told to stop: the viewer goes too
        os.killpg(viewer.pid, signal.SIGTERM)
        viewer.wait(timeout=10)
    elif viewer is not None:
        console.print("the stream has ended; the viewer stays open (Ctrl-C to close it)", markup=False)
        from ftlog.view.viewer import wait_viewer  # noqa: PLC0415

        return wait_viewer(viewer)
    return 0 if report.samples else 1


def _closer(recorder: McapRecorder) -> Callable[..., bool]:
    """Return the exit of a recorder: complete the file, or remove it when the session failed empty."""

    def close(kind: type[BaseException] | None, *_: object) -> bool:
        if kind is None or recorder.written:
            recorder.close()
        else:
            recorder.discard()
        return False

    return close


def _said(report: Report, out: Path | None, save_rrd: Path | None) -> None:
    for line in report.summary():
        (err if line.lstrip().startswith("WARNING") else console).print(line, markup=False)
    if out is not None:
        console.print(f"{report.samples} samples written to {out}", markup=False)
    if save_rrd is not None:
        console.print(f"the live recording written to {save_rrd}", markup=False)


@contextmanager
def _rerun(
    name: str, save_rrd: Path | None, connect: str | None, web: bool, bind: str, port: int, predictions: bool
) -> Iterator[tuple[rr.RecordingStream, subprocess.Popen[bytes] | None]]:
    """Yield the recording a live session goes to (a file, a running viewer, or one started here)."""
    os.environ.setdefault("RUST_LOG", "warn")
    import rerun as rr  # noqa: PLC0415

    from ftlog.blueprints.live import live_blueprint  # noqa: PLC0415
    from ftlog.view.entities import trial_application  # noqa: PLC0415
    from ftlog.view.viewer import listening, start_viewer  # noqa: PLC0415

    rec = rr.RecordingStream(trial_application(name), recording_id=f"{name}-live-{time.time_ns()}")
    layout = live_blueprint(predictions=predictions)
    viewer = None
    if save_rrd is not None:
        from ftlog.store.atomic import writable_file  # noqa: PLC0415

        target = writable_file(save_rrd)
        handle, name_of = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".part")
        os.close(handle)
        scratch = Path(name_of)
        rec.save(scratch, default_blueprint=layout)
    else:
        if connect is None:
            viewer, url = start_viewer(web=web, bind=bind, port=port)  # returns once it listens
        else:
            url = connect
            listening(url)  # a viewer given must be there before anything is read
        rec.connect_grpc(url, default_blueprint=layout)
    rec.send_recording_name(f"{name} (live)")
    try:
        yield rec, viewer
        rec.flush()
        rec.disconnect()
        if save_rrd is not None:
            scratch.replace(save_rrd)
    except BaseException:
        if viewer is not None and viewer.poll() is None:  # the session failed: its viewer goes with it
            os.killpg(viewer.pid, signal.SIGTERM)
        raise
    finally:
        if save_rrd is not None:
            scratch.unlink(missing_ok=True)


__all__ = ["follow_options", "follow_progress", "follow_view", "live_options", "record_command"]

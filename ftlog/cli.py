"""The `ftlog` command line: parse, call one library function, print; FtlogError -> one line, exit code."""

from __future__ import annotations

import json
import sys
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

import click
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from ftlog import __version__
from ftlog.batch import ConvertReport, InputResult, convert, read_trials, walk
from ftlog.dataset import Dataset
from ftlog.errors import FtlogError, OptionsError
from ftlog.info import describe
from ftlog.meta import MetaSpec, parse_pairs
from ftlog.pose import parse_hole_pose
from ftlog.schema import UNITS, Trial
from ftlog.units import parse_unit_map

F = TypeVar("F", bound=Callable[..., Any])
_state = {"debug": False}
# Notes printed without --verbose: choices among candidates and guesses the user may correct.
NOTEWORTHY = ("chosen", "guessed", "from ", "sorted", "WARNING")
# Off a terminal (pipes, CI logs) tables get a fixed, wide width instead of rich's 80 columns.
_WIDTH = None if sys.stdout.isatty() else 140
console = Console(highlight=False, soft_wrap=True, width=_WIDTH)
err = Console(stderr=True, highlight=False, soft_wrap=True, width=_WIDTH)


def _input_options(command: F) -> F:
    """Add the options that say how to read inputs (shared by convert and info)."""
    options = [
        click.option(
            "--format",
            "format_",
            metavar="NAME",
            help="Force an input format (csv, parquet, …) instead of detecting it.",
        ),
        click.option(
            "--map",
            "column_map",
            multiple=True,
            metavar="CH=COL,…",
            help="Column map, e.g. --map Fx=force_x,Fy=force_y,t=time. Channels: "
            "t cont Fx Fy Fz Mx My Mz Px Py Pz Az qx qy qz qw roll pitch yaw "
            "r11…r33 frame trial.",
        ),
        click.option("--time-col", metavar="COL", help="The column that holds time."),
        click.option(
            "--rate",
            type=click.FloatRange(min=0, min_open=True),
            metavar="HZ",
            help="Sample rate, for a time column that counts samples or no time.",
        ),
        click.option(
            "--units",
            "units",
            metavar="Q=UNIT,…",
            help="Source units, e.g. length=mm,angle=deg,time=ms,force=N,torque=Nmm "
            "(or P=mm,A=deg,t=ms,F=N,M=Nmm). Default: the header's, else SI.",
        ),
        click.option(
            "--group", metavar="NAME", help="The column group (topic or object prefix) that holds the F/T."
        ),
        click.option("--pose-group", metavar="NAME", help="The column group that holds the pose."),
        click.option(
            "--pose-file",
            type=click.Path(exists=True, dir_okay=False, path_type=Path),
            help="A separate CSV with the pose (aligned on time, interpolated).",
        ),
        click.option(
            "--trial-col", metavar="COL", help="Split one file into trials by this column's values."
        ),
        click.option("--columns", metavar="NAME,…", help="Column names for a file without a header row."),
        click.option("--wrench-topic", metavar="TOPIC", help="The topic that holds the F/T (bags, MCAP)."),
        click.option("--pose-topic", metavar="TOPIC", help="The topic that holds the pose (bags, MCAP)."),
        click.option("--pose-frame", metavar="FRAME", help="Take the pose from /tf: this child frame."),
        click.option(
            "--time-source",
            type=click.Choice(["auto", "header", "log"]),
            help="Sample times: header stamps (auto: where set) or the recording's log times.",
        ),
        click.option(
            "--split-gap",
            type=click.FloatRange(min=0, min_open=True),
            metavar="SECONDS",
            help="Split a recording into trials where the F/T stream pauses longer than this.",
        ),
        click.option(
            "--split-topic", metavar="TOPIC", help="Split a recording at each message of this topic."
        ),
        click.option(
            "--hole-frame",
            metavar="FRAME",
            help="Bags and MCAP: express the pose relative to this /tf child frame (the hole).",
        ),
        click.option(
            "--hole-pose",
            metavar="X,Y,Z,YAW",
            help="Express the pose relative to the hole (m and rad unless units are given: 0.4,0.1,0,90deg).",
        ),
        click.option(
            "--meta",
            "meta_items",
            multiple=True,
            metavar="KEY=VALUE,…",
            help="Trial metadata, e.g. --meta shape_sides=4,offset_x=1.5mm,"
            "offset_angle=5deg,label.t1=left. Unknown keys become user fields.",
        ),
        click.option(
            "--sidecar",
            type=click.Path(exists=True, dir_okay=False, path_type=Path),
            help="A JSON/YAML file of metadata (default: NAME.json/.yaml beside the input, if any).",
        ),
        click.option(
            "--name-pattern",
            metavar="PATTERN",
            help="Read metadata from file names, e.g. 'peg{shape_sides}_x{offset_x:mm}_y{offset_y:mm}'.",
        ),
    ]
    for option in reversed(options):
        command = option(command)
    return command


def _reader_args(kwargs: dict[str, Any]) -> tuple[str | None, dict[str, Any], MetaSpec]:
    """Turn the parsed input options into (format, converter options, metadata spec)."""
    try:
        units = parse_unit_map(kwargs.pop("units")) if kwargs.get("units") else None
    except FtlogError as exc:
        raise click.BadParameter(str(exc), param_hint="--units") from None
    kwargs.pop("units", None)
    columns = kwargs.pop("columns")
    options: dict[str, Any] = {
        "column_map": parse_pairs(kwargs.pop("column_map"), "--map") or None,
        "time_col": kwargs.pop("time_col"),
        "rate": kwargs.pop("rate"),
        "units": units,
        "group": kwargs.pop("group"),
        "pose_group": kwargs.pop("pose_group"),
        "pose_file": kwargs.pop("pose_file"),
        "trial_col": kwargs.pop("trial_col"),
        "columns": [c.strip() for c in columns.split(",")] if columns else None,
        "wrench_topic": kwargs.pop("wrench_topic"),
        "pose_topic": kwargs.pop("pose_topic"),
        "pose_frame": kwargs.pop("pose_frame"),
        "time_source": kwargs.pop("time_source"),
        "split_gap": kwargs.pop("split_gap"),
        "split_topic": kwargs.pop("split_topic"),
        "hole_frame": kwargs.pop("hole_frame"),
        "hole_pose": parse_hole_pose(hole) if (hole := kwargs.pop("hole_pose")) else None,
    }
    spec = MetaSpec(
        values=parse_pairs(kwargs.pop("meta_items"), "--meta"),
        sidecar=kwargs.pop("sidecar"),
        name_pattern=kwargs.pop("name_pattern"),
    )
    return kwargs.pop("format_"), options, spec


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "--version", prog_name="ftlog")
@click.option("--debug", is_flag=True, help="Show tracebacks instead of one-line errors.")
def app(debug: bool) -> None:
    """Force/torque recordings of robot contact tasks: convert, inspect, analyse."""
    _state["debug"] = debug


@app.command("convert")
@click.argument("inputs", nargs=-1, required=True, type=click.Path(exists=True, path_type=Path))
@click.option(
    "-o",
    "--out",
    required=True,
    type=click.Path(path_type=Path),
    help="The dataset folder to write (created; an existing dataset is updated), or X.rrd for Rerun.",
)
@click.option(
    "-j", "--jobs", type=click.IntRange(min=1), default=None, help="Worker processes (default: one per core)."
)
@click.option("-v", "--verbose", is_flag=True, help="Print every note about every trial.")
@click.option("--rrd", "rrd_dir", type=click.Path(file_okay=False, path_type=Path),
              help="Also write each trial converted as a Rerun recording DIR/ID.rrd.")  # fmt: skip
@_input_options
def convert_command(
    inputs: tuple[Path, ...],
    out: Path,
    jobs: int | None,
    verbose: bool,
    rrd_dir: Path | None,
    **kwargs: Any,  # noqa: ANN401 - the shared input options
) -> int:
    """Convert recordings (bags, MCAP, CSV, … files or folders) into a dataset folder of Parquet trials.

    Folders are walked; inputs are converted in parallel; one bad input does not stop the
    others (it is reported and the exit code is 1). With -o X.rrd the trials go into one Rerun
    file instead, one recording each.
    """
    format_, options, spec = _reader_args(kwargs)
    if out.suffix == ".rrd":
        from ftlog.recording import save_rrds  # noqa: PLC0415 - rerun loads only when needed

        trials = _read_all(inputs, format_, options, spec)
        if not trials:
            raise OptionsError("no trials in the inputs")
        save_rrds(trials, out)
        console.print(f"{len(trials)} trials written to {out}, one recording each", markup=False)
        return 0
    progress = progress_bar()
    with progress:
        task = progress.add_task("converting", total=None)

        def done(result: InputResult) -> None:
            progress.update(task, advance=1, description=Path(result.path).name)

        def start(total: int) -> None:
            progress.update(task, total=total)

        report = convert(
            inputs, out, format=format_, options=options, meta=spec, jobs=jobs, on_start=start, on_result=done
        )
    _print_report(report, verbose=verbose)
    if rrd_dir is not None:
        from ftlog.recording import save_rrd_dir  # noqa: PLC0415 - rerun loads only when needed

        dataset = Dataset(report.out)
        save_rrd_dir((dataset[row["id"]] for row in report.rows()), rrd_dir)
        console.print(f"{len(report.rows())} Rerun recordings written to {rrd_dir}", markup=False)
    return 0 if report.ok else 1


def progress_bar() -> Progress:
    """Return the progress bar of the batch commands (on stderr, only on a terminal)."""
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    return Progress(*columns, console=err, transient=True, disable=not err.is_terminal)


def _read_all(
    inputs: Sequence[Path], format_: str | None, options: dict[str, Any], spec: MetaSpec
) -> list[Trial]:
    """Read every trial of some inputs (dataset folders, files, folders of files) into memory."""
    trials: list[Trial] = []
    for path in inputs:
        if Dataset.is_dataset(path):
            trials += list(Dataset(path))
            continue
        found, _ = walk([path])
        for one in found:
            trials += read_trials(one, format=format_, options=options, meta=spec)
    return trials


def _print_report(report: ConvertReport, *, verbose: bool) -> None:
    table = Table(title=f"ftlog convert -> {report.out}", title_justify="left")
    for name in ("input", "trials", "samples", "duration s", "dropped"):
        table.add_column(
            name, overflow="fold", justify="right" if name in ("trials", "samples", "duration s") else "left"
        )
    samples = 0
    duration = 0.0
    for result in report.results:
        if not result.ok:
            table.add_row(result.path, "-", "-", "-", "[red]failed[/red]")
            continue
        metas = [json.loads(row["meta"]) for row in result.rows]
        dropped: dict[str, int] = {}
        for meta in metas:
            for reason, count in meta["counts"]["dropped"].items():
                dropped[reason] = dropped.get(reason, 0) + count
        n = sum(int(row["samples"]) for row in result.rows)
        d = sum(float(row["duration"]) for row in result.rows)
        samples += n
        duration += d
        table.add_row(
            result.path,
            str(len(result.rows)),
            str(n),
            f"{d:.2f}",
            "; ".join(f"{c} {r}" for r, c in dropped.items()) or "0",
        )
        for note in dict.fromkeys(n for meta in metas for n in meta["source"]["notes"]):
            if verbose or any(word in note for word in NOTEWORTHY):
                err.print(f"note: {Path(result.path).name}: {note}", markup=False)
    err.file.flush()
    console.print(table)
    trials = len(report.rows())
    console.print(
        f"{trials} trials, {samples} samples, {duration:.2f} s written to {report.out}; "
        f"{len(report.failed)} of {len(report.results)} inputs failed"
    )
    if report.skipped:
        err.print(
            f"note: {len(report.skipped)} files in the folders are no format ftlog reads, "
            f"passed over (first: {report.skipped[0]})",
            markup=False,
        )
    for result in report.failed:
        if _state["debug"] and result.detail:
            err.print(result.detail, markup=False)
        err.print(f"ftlog: error: {result.error}", markup=False)


@app.command("info")
@click.argument("path", type=click.Path(exists=True, path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="Print JSON for machines.")
@_input_options
def info_command(path: Path, as_json: bool, **kwargs: Any) -> int:  # noqa: ANN401
    """Print what a dataset folder or an input file holds: trials, rates, ranges, metadata."""
    format_, options, spec = _reader_args(kwargs)
    info = describe(path, format=format_, options=options, meta=spec)
    if as_json:
        console.print_json(json.dumps(info, default=str))
        return 0
    console.print(
        f"{info['kind']} {info['path']}: {info['trials']} trials, {info['samples']} "
        f"samples, {info['duration']:.2f} s"
    )
    if info["kind"] == "dataset":
        console.print(
            f"rates (Hz): {info['sample_rates']}; shapes: {info['shapes']}; formats: {info['formats']}"
        )
        table = Table("samples", "duration s", "rate Hz", "shape", "pose", "source file")
        table.add_column("id", overflow="fold", ratio=1)
        table.columns.insert(0, table.columns.pop())
        for t in info["list"]:
            table.add_row(
                t["id"],
                str(t["samples"]),
                f"{t['duration']:.2f}",
                f"{t['sample_rate'] or 0:g}",
                str(t["shape_sides"] or "-"),
                "yes" if t["has_pose"] else "no",
                Path(t["source"]).name,
            )
        console.print(table)
        console.print(_ranges_table(info["ranges"], "channel ranges over all trials"))
        return 0
    for trial in info["list"]:
        _print_trial(trial)
    return 0


def _ranges_table(ranges: dict[str, list[float] | None], title: str | None = None) -> Table:
    table = Table("channel", "unit", "min", "max", title=title, title_justify="left")
    for name, span in ranges.items():
        low, high = ("-", "-") if span is None else (f"{span[0] + 0.0:.6g}", f"{span[1] + 0.0:.6g}")
        table.add_row(name, UNITS[name], low, high)
    return table


def _print_trial(trial: dict[str, Any]) -> None:
    meta = trial["meta"]
    console.print(
        f"\n[bold]{escape(trial['id'])}[/bold]: {trial['samples']} samples, "
        f"{trial['duration']:.3f} s at {trial['sample_rate'] or 0:g} Hz; "
        f"pose: {'yes' if trial['has_pose'] else 'no'}"
    )
    console.print(_ranges_table(trial["ranges"]))
    source = meta["source"]
    console.print(f"source: {source['file']} ({source['format']}); streams: {source['topics']}")
    console.print(f"units read: {source['units']}", markup=False)
    counts = meta["counts"]
    console.print(
        f"read {counts['read']}, written {counts['written']}, merged {counts['merged']}, "
        f"dropped {counts['dropped'] or 0}",
        markup=False,
    )
    for key in ("shape_sides", "offset", "clearance", "sensor_frame", "labels", "user"):
        if meta.get(key):
            console.print(f"{key}: {meta[key]}", markup=False)
    for note in source["notes"]:
        console.print(f"note: {note}", markup=False)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code (0 ok, 1 bad input, 2 usage)."""
    try:
        code = app.main(
            args=list(argv) if argv is not None else None, prog_name="ftlog", standalone_mode=False
        )
    except click.exceptions.Exit as exc:
        return int(exc.exit_code)
    except click.ClickException as exc:
        exc.show()
        return exc.exit_code
    except click.Abort:
        err.print("aborted")
        return 130
    except FtlogError as exc:
        if _state["debug"]:
            traceback.print_exc()
        err.print(f"ftlog: error: {exc}", markup=False)
        return exc.exit_code
    return code if isinstance(code, int) else 0


def run() -> None:
    """Entry point of the `ftlog` script and `python -m ftlog`."""
    sys.exit(main())


__all__ = ["app", "main", "run"]

# The other commands live in their own modules; importing them registers them on `app`.
from ftlog import cli_learn, cli_segment, cli_tools  # noqa: E402, F401

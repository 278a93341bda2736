"""`ftlog convert` and `ftlog info`: recordings into a dataset (or .rrd), and what an input holds."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click
from rich.markup import escape

from ftlog.cli.common import (
    Location,
    console,
    engine_options,
    err,
    progress_bar,
    rate_of,
    read_spec,
    reader_options,
    safe_text,
    say,
    say_error,
    state,
    storage_options,
)
from ftlog.cli.live import follow_options
from ftlog.core.vocab import counted

if TYPE_CHECKING:
    from rich.table import Table

    from ftlog.batch.conversion import ConvertReport, InputResult
    from ftlog.inputs.spec import ReadSpec

# Notes printed without --verbose: choices among candidates and guesses the user may correct.
SKIPPED_SHOWN = 5  # files passed over listed without -v
LISTED = 40  # trials of a dataset `info` lists without -v (its sums and ranges cover them all)
NOTEWORTHY = ("chosen", "guessed", "assumed", "from ", "sorted", "moved", "pauses", "no pose", "WARNING")


@click.command("convert")
@click.argument("inputs", nargs=-1, required=True, type=Location(exists=True))
@click.option(
    "-o",
    "--out",
    required=True,
    type=Location(),
    help="The dataset folder to write (created; an existing dataset is updated), or X.rrd for Rerun.",
)
@click.option(
    "-j", "--jobs", type=click.IntRange(min=1), default=None, help="Worker processes (default: one per core)."
)
@click.option("-v", "--verbose", is_flag=True, help="Print every note about every trial.")
@click.option(
    "-q",
    "--quiet",
    is_flag=True,
    help="No progress bar and no notes but WARNINGs (the table, WARNINGs and errors stay).",
)
@click.option("--rrd", "rrd_dir", type=click.Path(file_okay=False, path_type=Path),
              help="Also write each trial converted as a Rerun recording DIR/ID.rrd.")  # fmt: skip
@follow_options
@engine_options
@storage_options
@reader_options
def convert_command(
    inputs: tuple[Path, ...],
    out: Path,
    jobs: int | None,
    verbose: bool,
    quiet: bool,
    rrd_dir: Path | None,
    follow: bool,
    idle: float | None,
    scheduler: str | None,
    cluster: str | None,
    **kwargs: Any,  # noqa: ANN401 - the shared input options
) -> int:
    """Convert recordings (bags, MCAP, CSV, … files or folders) into a dataset folder of Parquet trials.

    Folders are walked; inputs are converted in parallel, by this machine's worker processes or
    on a Dask cluster (--scheduler, --cluster); one bad input does not stop the others (it is
    reported and the exit code is 1). With -o X.rrd the trials go into one Rerun file instead,
    one recording each. With --follow, one recording being written is followed until its writer
    closes it (its phases said as they happen), then converted.
    """
    from ftlog.batch.cluster import engine  # noqa: PLC0415

    spec = read_spec(kwargs)
    state["quiet"] = quiet
    if follow:  # the dataset is then what `convert` makes of the finished file, sample for sample
        from ftlog.cli.live import follow_progress  # noqa: PLC0415
        from ftlog.errors import OptionsError  # noqa: PLC0415

        if len(inputs) != 1 or not isinstance(inputs[0], Path):
            raise OptionsError(
                "--follow converts one local recording being written (.mcap, a bag folder, .csv)"
            )
        inputs = (
            follow_progress(inputs[0], topic=spec.options.wrench_topic, idle=idle, options=spec.options),
        )
    elif idle is not None:
        from ftlog.errors import OptionsError  # noqa: PLC0415

        raise OptionsError("--idle goes with --follow")
    with engine(scheduler, cluster) as executor:
        return _convert_command(inputs, out, spec, Work(jobs, executor), verbose=verbose, rrd_dir=rrd_dir)


@dataclass(frozen=True)
class Work:
    """Who runs the tasks: `jobs` local processes, or `executor` (a Dask cluster's Client) when given."""

    jobs: int | None = None
    executor: object | None = None


def _convert_command(
    inputs: tuple[Path, ...], out: Path, spec: ReadSpec, work: Work, *, verbose: bool, rrd_dir: Path | None
) -> int:
    if (
        isinstance(out, Path) and out.suffix == ".rrd"
    ):  # the same conversion, into a dataset of its own that becomes the .rrd
        from ftlog.store.atomic import writable_file  # noqa: PLC0415

        writable_file(out)
        from ftlog.store.recovery import scratch_folder  # noqa: PLC0415

        with scratch_folder("convert", out.parent) as scratch:  # what a killed run left there removed first
            report = _convert(inputs, Path(scratch) / "dataset", spec, work, sink="rrd")
            _print_report(report, verbose=verbose, target=out)
            if report.rows():
                from ftlog.view.rrdfiles import merge_rrds  # noqa: PLC0415 - rerun loads only when needed

                merge_rrds([Path(report.out) / str(row["file"]) for row in report.rows()], out)
                written = counted(len(report.rows()), "trial")
                console.print(f"{written} written to {out}, one recording each", markup=False)
        return 0 if report.ok and report.rows() else 1
    report = _convert(inputs, out, spec, work)
    _print_report(report, verbose=verbose)
    if rrd_dir is not None:
        from ftlog.store.location import open_dataset  # noqa: PLC0415
        from ftlog.view.rrdfiles import save_rrd_dir  # noqa: PLC0415 - rerun loads only when needed

        dataset = open_dataset(report.out)
        save_rrd_dir(dataset.read_rows(report.rows()), rrd_dir)
        console.print(f"{len(report.rows())} Rerun recordings written to {rrd_dir}", markup=False)
    return 0 if report.ok else 1


def _convert(
    inputs: tuple[Path, ...], out: Path, spec: ReadSpec, work: Work, sink: str = "parquet"
) -> ConvertReport:
    """Run the batch conversion with the progress bar."""
    from ftlog.batch.conversion import convert  # noqa: PLC0415
    from ftlog.core.progress import reporting  # noqa: PLC0415

    progress = progress_bar()
    began = time.monotonic()
    with progress:
        task = progress.add_task("inputs", total=None, rate="")
        read = progress.add_task("messages read", total=None, rate="")  # inputs read in this process

        def done(result: InputResult) -> None:
            progress.update(task, advance=1, description=Path(result.path).name)

        def start(total: int) -> None:
            progress.update(task, total=total)

        def advance(messages: int) -> None:
            progress.update(read, advance=messages)
            got = progress.tasks[read].completed
            progress.update(read, rate=rate_of(got, time.monotonic() - began, "messages"))

        def expect(messages: int) -> None:  # a recording's index says how many are coming
            progress.update(read, total=(progress.tasks[read].total or 0) + messages)

        with reporting(advance, expect):
            return convert(
                inputs, out, format=spec.format, options=spec.options, meta=spec.meta, jobs=work.jobs,
                executor=work.executor, on_start=start, on_result=done, sink=sink,
            )  # fmt: skip


def _print_report(report: ConvertReport, *, verbose: bool, target: Path | None = None) -> None:
    from rich.table import Table  # noqa: PLC0415

    table = Table(title=f"ftlog convert -> {target or report.out}", title_justify="left")
    for name in ("input", "trials", "samples", "duration s", "dropped"):
        table.add_column(
            name, overflow="fold", justify="right" if name in ("trials", "samples", "duration s") else "left"
        )
    samples = 0
    duration = 0.0
    for result in report.results:
        if not result.ok:
            table.add_row(safe_text(result.path), "-", "-", "-", "[red]failed[/red]")
            continue
        if result.same_as is not None:
            table.add_row(
                safe_text(result.path), "0", "-", "-", f"same as {safe_text(Path(result.same_as).name)}"
            )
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
            safe_text(result.path),
            str(len(result.rows)),
            str(n),
            f"{d:.2f}",
            "; ".join(f"{c} {r}" for r, c in dropped.items()) or "0",
        )
        for note in dict.fromkeys(n for meta in metas for n in meta["source"]["notes"]):
            if verbose or any(word in note for word in NOTEWORTHY):
                say(f"note: {Path(result.path).name}: {note}")
    err.file.flush()
    console.print(table)
    trials = len(report.rows())
    console.print(
        f"{counted(trials, 'trial')}, {counted(samples, 'sample')}, {duration:.2f} s "
        f"{'read' if target else ('written to ' + str(report.out) if trials else '(nothing written)')}; "
        f"{len(report.failed)} of {counted(len(report.results), 'input')} failed"
    )
    for note in report.notes:
        say(f"note: {note}")
    if report.skipped:
        shown = report.skipped if verbose else report.skipped[:SKIPPED_SHOWN]
        more = (
            "" if len(shown) == len(report.skipped) else f" ({len(report.skipped) - len(shown)} more with -v)"
        )
        err.print(
            f"note: {len(report.skipped)} files in the folders are no recording ftlog reads, "
            f"passed over{more}:",
            markup=False,
        )
        for entry in shown:
            say(f"note:   {entry}")
    for result in report.failed:
        if state["debug"] and result.detail:
            err.print(result.detail, markup=False)
        say_error(result.error)


@click.command("info")
@click.argument("path", type=Location(exists=True))
@click.option("--json", "as_json", is_flag=True, help="Print JSON for machines.")
@click.option(
    "-v", "--verbose", is_flag=True, help="Print every note of every trial (else: choices and warnings)."
)
@storage_options
@reader_options
def info_command(path: Path, as_json: bool, verbose: bool, **kwargs: Any) -> int:  # noqa: ANN401
    """Print what a dataset folder or an input file holds: trials, rates, ranges, metadata.

    A dataset's sums and ranges cover every trial; its table lists the first 40 (-v: all).
    """
    from ftlog.inputs.describe import describe  # noqa: PLC0415

    info = describe(path, read_spec(kwargs), listed=None if as_json or verbose else LISTED)
    unlisted = info.get("unlisted", [])
    if unlisted:
        shown = ", ".join(unlisted[:3]) + (f" and {len(unlisted) - 3} more" if len(unlisted) > 3 else "")
        say(
            f"note: {len(unlisted)} entries of {path} are not in its index ({shown}): left as they are; "
            f"`ftlog repair {path} --dry-run` says what repair would do with them"
        )
    if as_json:
        console.print_json(json.dumps(info, default=str))
        return 0
    console.print(
        f"{info['kind']} {info['path']}: {counted(info['trials'], 'trial')}, "
        f"{counted(info['samples'], 'sample')}, {info['duration']:.2f} s"
    )
    if info["kind"] == "dataset":
        console.print(
            f"rates (Hz): {info['sample_rates']}; shapes: {info['shapes']}; formats: {info['formats']}"
        )
        from rich.table import Table  # noqa: PLC0415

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
        if len(info["list"]) < info["trials"]:
            console.print(f"... and {info['trials'] - len(info['list'])} more trials (-v lists every one)")
        console.print(_ranges_table(info["ranges"], "channel ranges over all trials"))
        for t in info["list"]:
            for note in t["notes"]:
                if verbose or any(word in note for word in NOTEWORTHY):
                    console.print(f"note: {t['id']}: {note}", markup=False)
        unlisted = info["warned"] - sum(any("WARNING" in n for n in t["notes"]) for t in info["list"])
        if unlisted > 0:
            say(f"note: {unlisted} trials not listed carry a WARNING; -v shows their notes")
        return 0
    for trial in info["list"]:
        _print_trial(trial, verbose=verbose)
    return 0


def _ranges_table(ranges: dict[str, list[float] | None], title: str | None = None) -> Table:
    from rich.table import Table  # noqa: PLC0415

    from ftlog.core.schema import UNITS  # noqa: PLC0415

    table = Table("channel", "unit", "min", "max", title=title, title_justify="left")
    for name, span in ranges.items():
        low, high = ("-", "-") if span is None else (f"{span[0] + 0.0:.6g}", f"{span[1] + 0.0:.6g}")
        table.add_row(name, UNITS[name], low, high)
    return table


def _print_trial(trial: dict[str, Any], *, verbose: bool) -> None:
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
        if verbose or any(word in note for word in NOTEWORTHY):
            console.print(f"note: {note}", markup=False)


__all__ = ["convert_command", "info_command"]

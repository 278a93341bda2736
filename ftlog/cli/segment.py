"""The `ftlog segment` command: batch phase segmentation with a CI gate (checks, baseline, JUnit)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from ftlog.cli.common import (
    Location,
    console,
    engine_options,
    err,
    progress_bar,
    read_spec,
    reader_options,
    say_error,
    storage_options,
)
from ftlog.core.vocab import MIN_CONFIDENCE, SEGMENT_METHODS, STATUSES, counted
from ftlog.errors import OptionsError

if TYPE_CHECKING:
    from ftlog.analysis.gate import Verdicts

TABLE_LIMIT = 40  # rows printed before the table is cut to the trials with problems


@click.command("segment")
@click.argument("inputs", nargs=-1, required=True, type=Location(exists=True))
@click.option(
    "--method",
    type=click.Choice(list(SEGMENT_METHODS)),
    default="threshold",
    show_default=True,
    help="threshold: noise floor, hysteresis, rolling spread and slope; ruptures: change points.",
)
@click.option(
    "--param",
    "param_pairs",
    multiple=True,
    metavar="KEY=VALUE,…",
    help="A segmenter parameter, e.g. --param k_on=8,settle_band=0.5 (see the README).",
)
@click.option(
    "--tare",
    type=click.Choice(["auto", "on", "off"]),
    default="auto",
    show_default=True,
    is_flag=False,
    flag_value="on",
    help="Subtract the pre-contact mean force: auto where the start is flat and 0.5-15 N from zero "
    "(a sensor's bias), on always (--tare alone), off never.",
)
@click.option(
    "--out",
    "table",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write the phases of every trial to this .csv, .json or .parquet table.",
)
@click.option(
    "--dataset",
    "dataset_out",
    type=click.Path(file_okay=False, path_type=Path),
    help="Write the segmented trials (phase column, boundaries) into this dataset folder.",
)
@click.option(
    "--rrd",
    "rrd_dir",
    type=click.Path(file_okay=False, path_type=Path),
    help="Write each segmented trial as a Rerun recording DIR/ID.rrd (with the phase lane).",
)
@click.option("--align", is_flag=True, help="Re-time the written trials so that t = 0 at contact onset.")
@click.option(
    "--check",
    "do_check",
    is_flag=True,
    help="Exit 1 if a trial has no contact, never settles, phases out of order or low confidence.",
)
@click.option(
    "--min-confidence",
    type=click.FloatRange(0, 1),
    default=MIN_CONFIDENCE,
    show_default=True,
    help="The confidence under which a trial is reported low-confidence, not ok (and --check fails it).",
)
@click.option(
    "--baseline",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="A phase table (from --out) to compare with: exit 1 on drift beyond --tolerance.",
)
@click.option(
    "--tolerance",
    default="0.02s",
    show_default=True,
    metavar="TIME",
    help="Largest boundary drift from --baseline (s unless given: 20ms).",
)
@click.option(
    "--junit",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write a JUnit XML report, one test case per trial.",
)
@click.option(
    "-j", "--jobs", type=click.IntRange(min=1), default=None, help="Worker processes (default: one per core)."
)
@click.option("-v", "--verbose", is_flag=True, help="Print every trial, not only those with problems.")
@engine_options
@storage_options
@reader_options
def segment_command(
    inputs: tuple[Path, ...],
    method: str,
    param_pairs: tuple[str, ...],
    tare: str,
    table: Path | None,
    dataset_out: Path | None,
    rrd_dir: Path | None,
    align: bool,
    do_check: bool,
    min_confidence: float,
    baseline: Path | None,
    tolerance: str,
    junit: Path | None,
    jobs: int | None,
    verbose: bool,
    scheduler: str | None,
    cluster: str | None,
    **kwargs: Any,  # noqa: ANN401 - the shared input options
) -> int:
    """Find the contact phases (non-contact, transient, steady) of every trial, from F/T alone.

    Inputs are dataset folders, files or folders of files; they are segmented in parallel (by
    this machine's processes, or one task per trial on a Dask cluster: --scheduler, --cluster)
    and reported in input order. --check, --baseline and --junit make it a CI gate.
    """
    from ftlog.analysis.gate import parse_params  # noqa: PLC0415
    from ftlog.batch.cluster import engine  # noqa: PLC0415
    from ftlog.batch.segmentation import Settings  # noqa: PLC0415
    from ftlog.batch.segmenting import Outputs, segment_all  # noqa: PLC0415 - the library loads with the command
    from ftlog.core.units import parse_quantity  # noqa: PLC0415

    spec = read_spec(kwargs)
    params = {"tare": tare, **parse_params(param_pairs)}
    try:
        tol = parse_quantity(tolerance, "time")
    except Exception as exc:  # noqa: BLE001 - any parse failure is a bad option value
        raise OptionsError(f"--tolerance {tolerance!r}: {exc}") from None
    settings = Settings(method=method, params=params, align=align, min_confidence=min_confidence)
    outputs = Outputs(table=table, dataset=dataset_out, rrd_dir=rrd_dir, junit=junit)
    progress = progress_bar()
    with engine(scheduler, cluster) as executor, progress:
        task = progress.add_task("segmenting", total=None, rate="")
        report = segment_all(
            inputs, spec, settings, outputs, checks=do_check, baseline=baseline, tolerance=tol, jobs=jobs,
            executor=executor, on_start=lambda n: progress.update(task, total=n),
            on_done=lambda _: progress.update(task, advance=1),
        )  # fmt: skip
    for r in report.failed:
        say_error(str(r.error).splitlines()[0])
    verdicts, rows, trials = report.verdicts, report.rows, report.trials
    _print_summary(verdicts, verbose=verbose)
    for trial_id in verdicts.missing:
        err.print(f"ftlog: error: {trial_id}: in the baseline but not among the inputs", markup=False)
    if verdicts.new:
        console.print(
            f"note: {len(verdicts.new)} trials not in the baseline: {', '.join(verdicts.new[:5])}",
            markup=False,
        )
    if table is not None:
        console.print(f"phases of {counted(len(rows), 'trial')} written to {table}", markup=False)
    if dataset_out is not None:
        console.print(f"{counted(len(trials), 'segmented trial')} written to {dataset_out}", markup=False)
    if rrd_dir is not None:
        console.print(f"{len(trials)} Rerun recordings written to {rrd_dir}", markup=False)
    return 1 if report.failed or not verdicts.ok else 0


def _print_summary(judged: Verdicts, *, verbose: bool) -> None:
    """Print a table of the trials (only those with problems when there are many) and the counts."""
    from rich.table import Table  # noqa: PLC0415

    verdicts = judged.results
    shown = [v for v in verdicts if verbose or len(verdicts) <= TABLE_LIMIT or v[1]]
    tared = [row for row, _ in verdicts if row.get("tare") is not None]
    heads = ["trial", "status", "contact s", "settled s", "loss s", "confidence", *(["tare N"] * bool(tared))]
    table = Table(*heads, "problems")
    for row, problems in shown:
        cells = [f"{row[k]:.3f}" if row[k] is not None else "-" for k in ("contact", "settled", "loss")]
        tare = [f"{row['tare']:.2f}" if row.get("tare") is not None else "-"] if tared else []
        table.add_row(
            str(row["trial"]), row["status"], *cells, f"{row['confidence']:.2f}", *tare, "; ".join(problems)
        )
    if shown:
        console.print(table)
    if tared:
        sizes = [float(row["tare"]) for row in tared]
        span = f"{min(sizes):.2f}" + (f"-{max(sizes):.2f}" if max(sizes) > min(sizes) else "")
        console.print(
            f"note: {len(tared)} trials tared: a flat start {span} N from zero, "
            "taken as the sensor's bias, subtracted (and from the trials written); --tare off keeps it",
            markup=False,
        )
    counts = {s: sum(1 for row, _ in verdicts if row["status"] == s) for s in STATUSES}
    summary = ", ".join(f"{n} {s}" for s, n in counts.items() if n)
    console.print(f"{len(verdicts)} trials: {summary}; {judged.bad} with problems", markup=False)


__all__ = ["segment_command"]

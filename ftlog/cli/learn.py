"""The learning commands: `ftlog label`, `ftlog train`, `ftlog predict`, `ftlog experiment paper`."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from ftlog.cli.common import (
    Location,
    console,
    engine_options,
    progress_bar,
    read_spec,
    reader_options,
    say,
    storage_options,
)
from ftlog.core.vocab import DEFAULT_CHANNELS, MODELS, TASKS, counted

if TYPE_CHECKING:
    from collections.abc import Iterable

    from ftlog.analysis.features import FeatureParams
    from ftlog.core.schema import TrialMeta

CHANNELS_HELP = f"F/T channels of the features, comma-separated (default {','.join(DEFAULT_CHANNELS)})."


def _feature_options(command: Any) -> Any:  # noqa: ANN401 - a click command
    """Add the options that choose the features (d, l, u, channels, window origin)."""
    for option in reversed(
        [
            click.option(
                "-d",
                "frame",
                type=click.IntRange(min=1),
                default=50,
                show_default=True,
                help="Samples per frame (each frame is averaged).",
            ),
            click.option(
                "-l",
                "lower",
                type=click.IntRange(min=0),
                default=200,
                show_default=True,
                help="Index of the first sample of the window.",
            ),
            click.option(
                "-u",
                "upper",
                type=click.IntRange(min=0),
                default=1000,
                show_default=True,
                help="Index of the last sample of the window.",
            ),
            click.option(
                "--channels", default=",".join(DEFAULT_CHANNELS), show_default=True, help=CHANNELS_HELP
            ),
            click.option(
                "--relative-to",
                type=click.Choice(["start", "contact"]),
                default="start",
                show_default=True,
                help="Count sample indices from the trial's start or its contact onset.",
            ),
        ]
    ):
        command = option(command)
    return command


def _features(frame: int, lower: int, upper: int, channels: str, relative_to: str) -> FeatureParams:
    from ftlog.analysis.features import FeatureParams  # noqa: PLC0415

    names = tuple(c.strip() for c in channels.split(",") if c.strip())
    return FeatureParams(d=frame, l=lower, u=upper, channels=names, relative_to=relative_to)


def _theta(theta_l: float | None) -> float | None:
    return None if theta_l is None else math.radians(theta_l)


@click.command("label")
@click.argument("dataset", type=Location(exists=True, file_okay=False))
@click.option(
    "--theta-l",
    type=float,
    default=None,
    help="T2's angle limit in degrees (default: from each trial's shape and clearance).",
)
@engine_options
@storage_options
def label_command(dataset: Path, theta_l: float | None, scheduler: str | None, cluster: str | None) -> int:
    """Label the trials of a dataset in place: T1 and T2 from the pose at contact, and the shape.

    One task per trial: in this process, or on a Dask cluster (--scheduler, --cluster) whose
    workers see the dataset folder.
    """
    from ftlog.batch.cluster import engine  # noqa: PLC0415
    from ftlog.batch.labelling import label_dataset  # noqa: PLC0415 - the library loads with the command

    with engine(scheduler, cluster) as executor:
        done = label_dataset(dataset, theta_l=_theta(theta_l), executor=executor)
    counts = done.counts()
    for name in TASKS:
        if name in counts:
            shown = ", ".join(f"{v} {n}" for v, n in sorted(counts[name].items()))
            console.print(f"{name}: {shown}", markup=False)
    console.print(f"{counted(len(done.rows), 'trial')} labelled in {dataset}", markup=False)
    if done.passed:
        first = done.passed[0]
        say(f"note: {counted(len(done.passed), 'trial')} left unlabelled, with nothing to label from "
            f"(first: {first.id}: {first.reason})")  # fmt: skip
    return 0


@click.command("train")
@click.argument("paths", nargs=-1, required=True, type=Location(exists=True))
@click.option(
    "--task", type=click.Choice(list(TASKS)), required=True, help="t1 (move), t2 (rotate) or shape."
)
@click.option(
    "--model",
    default="mlp",
    show_default=True,
    type=click.Choice(list(MODELS)),
    help="One of the paper's eight classifiers.",
)
@click.option(
    "-o",
    "--out",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="The model file to write (.skops).",
)
@_feature_options
@storage_options
@reader_options
def train_command(
    paths: tuple[Path, ...],
    task: str,
    model: str,
    out: Path,
    frame: int,
    lower: int,
    upper: int,
    channels: str,
    relative_to: str,
    **kwargs: Any,  # noqa: ANN401
) -> int:
    """Train a classifier on every trial of a dataset or input (labelled from the pose if need be)."""
    from ftlog.analysis.classify import model_path, save_model, train  # noqa: PLC0415 - scikit-learn loads only here
    from ftlog.inputs.read import read_all  # noqa: PLC0415

    model_path(out)  # a name that cannot be written is refused before the trials are read and trained on
    params = _features(frame, lower, upper, channels, relative_to)
    trials = read_all(paths, read_spec(kwargs))
    _warn_about(t.meta for t in trials)
    fitted = train(trials, task=task, model=model, params=params)
    save_model(fitted, out)
    console.print(
        f"{model} for {task} trained on {fitted.trained_on} trials ({', '.join(fitted.classes)}); "
        f"written to {out}",
        markup=False,
    )
    return 0


def _warn_about(metas: Iterable[TrialMeta]) -> None:
    """Say so when trials of several simulator versions, or with their own metadata replaced, are used.

    `--meta shape_sides=5` on a dataset is no filter: it relabels every trial of another shape.
    """
    from ftlog.inputs.meta import REPLACED  # noqa: PLC0415
    from ftlog.sim.version import mixed  # noqa: PLC0415

    metas = list(metas)
    warning = mixed(metas)
    if warning:
        say(warning)
    notes = [n for m in metas for n in m.source.notes if n.startswith(REPLACED)]
    if notes:
        first = notes[0][len(REPLACED) + 2 :]
        say(f"{REPLACED} values of {len(notes)} of {len(metas)} trials (the first: {first})")


@click.command("predict")
@click.argument("model_file", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.argument("paths", nargs=-1, required=True, type=Location(exists=True))
@click.option(
    "--dataset",
    "dataset_out",
    type=click.Path(file_okay=False, path_type=Path),
    help="Write the trials with their predictions into this dataset folder.",
)
@click.option(
    "--rrd",
    "rrd_dir",
    type=click.Path(file_okay=False, path_type=Path),
    help="Write each trial as DIR/ID.rrd with its prediction lane.",
)
@storage_options
@reader_options
def predict_command(
    model_file: Path,
    paths: tuple[Path, ...],
    dataset_out: Path | None,
    rrd_dir: Path | None,
    **kwargs: Any,  # noqa: ANN401
) -> int:
    """Apply a model to trials: print each prediction with its confidence (and store them)."""
    from ftlog.analysis.classify import load_model, predict  # noqa: PLC0415 - scikit-learn loads only here
    from ftlog.inputs.read import read_all  # noqa: PLC0415
    from ftlog.store.dataset import Dataset  # noqa: PLC0415

    model = load_model(model_file)
    trials = predict(model, read_all(paths, read_spec(kwargs)))
    _warn_about(t.meta for t in trials)
    hits = 0
    for trial in trials:
        made = trial.meta.predictions[model.task][-1]
        truth = trial.meta.labels.get(model.task)
        hits += truth is not None and str(truth) == made["label"]
        mark = "" if truth is None else f" (label {truth})"
        console.print(f"{trial.meta.id}: {made['label']} {made['confidence']:.2f}{mark}", markup=False)
    labelled = sum(1 for t in trials if model.task in t.meta.labels)
    if labelled:
        console.print(f"{hits} of {labelled} labelled trials predicted right", markup=False)
    if dataset_out is not None:
        Dataset.create(dataset_out).write(trials)
    if rrd_dir is not None:
        from ftlog.view.rrdfiles import save_rrd_dir  # noqa: PLC0415 - rerun loads only here

        save_rrd_dir(trials, rrd_dir)
    return 0


@click.group("experiment")
def experiment_group() -> None:
    """Run the paper's analyses on a dataset."""


@experiment_group.command("paper")
@click.argument("paths", nargs=-1, required=True, type=Location(exists=True))
@click.option(
    "-o",
    "--out",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="The report folder (README.md and tables.csv).",
)
@click.option(
    "--relative-to",
    type=click.Choice(["start", "contact"]),
    default="start",
    show_default=True,
    help="Count the windows' sample indices from the trial's start or its contact onset.",
)
@click.option("--folds", type=click.IntRange(min=2), default=5, show_default=True, help="Stratified k-fold.")
@click.option("--theta-l", type=float, default=None, help="Relabel T2 with this angle limit, degrees.")
@engine_options
@storage_options
@reader_options
def experiment_paper(
    paths: tuple[Path, ...],
    out: Path,
    relative_to: str,
    folds: int,
    theta_l: float | None,
    scheduler: str | None,
    cluster: str | None,
    **kwargs: Any,  # noqa: ANN401
) -> int:
    """Regenerate the paper's Tables 1, 2 and 4, the inputs study and shape recognition.

    Each accuracy is measured on one stratified split and by stratified k-fold, beside the
    paper's number; the report says which of the paper's findings hold on this data. On a Dask
    cluster (--scheduler, --cluster) each input is read and reduced to its features by a worker.
    """
    from ftlog.analysis.experiment import Experiment, gather, plan, report, run  # noqa: PLC0415 - sklearn
    from ftlog.batch.cluster import engine  # noqa: PLC0415

    spec = read_spec(kwargs)
    with engine(scheduler, cluster) as executor:
        trials = gather(paths, spec, theta_l=_theta(theta_l), relative_to=relative_to, executor=executor)
    _warn_about(t.meta for t in trials)
    exp = Experiment(trials, relative_to=relative_to, folds=folds)
    progress = progress_bar()
    with progress:
        total = len(plan(exp))
        task = progress.add_task("experiment", total=total, rate="")

        def step(name: str, done: int) -> None:
            progress.update(task, description=name.split(" (", maxsplit=1)[0], completed=done)

        run(exp, step)
        progress.update(task, completed=total)
    csv, md = report(exp, out)
    console.print(md.read_text(), markup=False)
    console.print(f"report written to {md} and {csv}", markup=False)
    return 0


__all__ = ["experiment_group", "label_command", "predict_command", "train_command"]

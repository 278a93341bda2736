"""The paper's experiment on any dataset: Tables 1, 2 and 4, the inputs study and shape recognition."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from sklearn.model_selection import StratifiedKFold, train_test_split

from ftlog.analysis.classify import MODELS, PAPER_NAMES, fit, pipeline, targets
from ftlog.analysis.features import DEFAULT_CHANNELS, Featured, FeatureParams, feature_matrix, featured
from ftlog.analysis.labels import label_trial
from ftlog.batch.engine import run_all
from ftlog.core.schema import Trial
from ftlog.errors import OptionsError
from ftlog.inputs.read import Input, find_inputs, read_all, read_input
from ftlog.inputs.spec import ReadSpec

Array = np.ndarray[Any, Any]

TEST_SIZE = 0.3  # the paper's test sets look like 158 of ~527 trials per shape
FOLDS = 5
SETTINGS_T2 = (
    (400, 200, 600),
    (400, 600, 1000),
    (800, 200, 1000),
    (50, 200, 600),
    (50, 600, 1000),
    (50, 200, 1000),
)
PAPER_T1 = {
    "svm": (62.66, 33.54),
    "dt": (63.92, 46.52),
    "rndf": (68.67, 45.57),
    "ada": (64.87, 44.62),
    "gaus": (60.76, 40.82),
    "lda": (63.92, 40.19),
    "qda": (62.97, 37.97),
    "mlp": (68.67, 53.16),
}
PAPER_T2 = {
    (400, 200, 600): (69.62, 56.33),
    (400, 600, 1000): (67.09, 46.52),
    (800, 200, 1000): (68.67, 53.16),
    (50, 200, 600): (70.57, 61.39),
    (50, 600, 1000): (65.51, 45.25),
    (50, 200, 1000): (72.47, 54.75),
}
PAPER_INPUTS = {"Fx Fy Mx My": 70.57, "+ Fz": 69.19, "+ Mz": 70.03}
PAPER_T4 = {3: (67.09, 67.72), 4: (72.47, 54.75), 5: (72.78, 65.19), 6: (75.00, 65.51), 200: (81.01, 62.66)}
PAPER_SHAPE = 85.34


@dataclass
class Cell:
    """One measured accuracy (%) beside the paper's."""

    table: str
    setting: str
    model: str
    task: str
    split: float | None
    kfold_mean: float | None
    kfold_std: float | None
    paper: float | None
    trials: int
    note: str = ""


def _score(model: str, params: FeatureParams, x: Array, y: Array, train: Array, test: Array) -> float:
    """Return the test accuracy (%) of `model` fitted on the train rows."""
    fitted = fit(pipeline(model, params), x[train], y[train])
    return 100 * float(np.mean(fitted.predict(x[test]) == y[test]))


# split %, k-fold mean and std %, trials used, note
Measured = tuple[float | None, float | None, float | None, int, str]


@dataclass
class Experiment:
    """The trials (labelled) and how to evaluate: split, folds, window origin."""

    trials: list[Trial | Featured]  # Featured: read and reduced by a cluster's workers
    relative_to: str = "start"
    folds: int = FOLDS
    test_size: float = TEST_SIZE
    cells: list[Cell] = field(default_factory=list)
    _measured: dict[tuple[Any, ...], Measured] = field(default_factory=dict, init=False, repr=False)
    _matrices: dict[tuple[Any, ...], Array] = field(default_factory=dict, init=False, repr=False)

    def of_shape(self, n: int | None) -> list[Trial | Featured]:
        """Return the trials of one shape (all for None)."""
        return [t for t in self.trials if n is None or t.meta.shape_sides == n]

    def _scores(self, model: str, params: FeatureParams, x: Array, y: Array) -> tuple[float, float, float]:
        """Return the single split's accuracy and the k-fold mean and std (%)."""
        rows = np.arange(len(y))
        train, test = train_test_split(rows, test_size=self.test_size, random_state=0, stratify=y)
        split = _score(model, params, x, y, train, test)
        folds = StratifiedKFold(self.folds, shuffle=True, random_state=0).split(x, y)
        scores = [_score(model, params, x, y, a, b) for a, b in folds]
        return split, float(np.mean(scores)), float(np.std(scores))

    def evaluate(
        self,
        table: str,
        setting: str,
        model: str,
        task: str,
        trials: Sequence[Trial | Featured],
        params: FeatureParams,
        paper: float | None,
    ) -> Cell:
        """Measure one accuracy: the single split, and stratified k-fold mean and std.

        A measurement the paper repeats in two tables (e.g. Table 2's d=50, l=200, u=1000 and
        Table 4's n = 4) is made once; so are the features of one set of trials.
        """
        key = (tuple(t.meta.id for t in trials), model, task, params)
        if key not in self._measured:
            self._measured[key] = self._measure(model, task, trials, params)
        split, mean, std, used, note = self._measured[key]
        cell = Cell(table, setting, PAPER_NAMES[model], task, split, mean, std, paper, used, note)
        self.cells.append(cell)
        return cell

    def _features(self, trials: Sequence[Trial | Featured], params: FeatureParams) -> Array:
        key = (tuple(t.meta.id for t in trials), params)
        if key not in self._matrices:
            self._matrices[key] = feature_matrix(trials, params)
        return self._matrices[key]

    def _measure(
        self, model: str, task: str, trials: Sequence[Trial | Featured], params: FeatureParams
    ) -> Measured:
        notes = []
        usable = [t for t in trials if len(t) >= params.l + params.frames * params.d]
        if len(usable) < len(trials):
            notes.append(f"{len(trials) - len(usable)} trials too short left out")
        if len(usable) < 2 * self.folds:
            return None, None, None, len(usable), "; ".join([*notes, f"only {len(usable)} trials"])
        x = self._features(usable, params)
        y = targets(usable, task)
        classes, counts = np.unique(y, return_counts=True)
        if len(classes) < 2:
            return None, None, None, len(y), "; ".join([*notes, f"one class only ({classes[0]})"])
        keep = np.isin(y, classes[counts >= self.folds])  # a class needs a member in every fold
        x, y = x[keep], y[keep]
        if not keep.all():
            notes.append(f"{int((~keep).sum())} trials of rare classes left out")
        try:
            split, mean, std = self._scores(model, params, x, y)
        except (ValueError, np.linalg.LinAlgError) as exc:  # e.g. QDA on a class of too few trials
            notes.append(f"{PAPER_NAMES[model]} failed: {str(exc).splitlines()[0][:80]}")
            return None, None, None, len(y), "; ".join(notes)
        return split, mean, std, len(y), "; ".join(notes)


def _params(
    d: int, lo: int, hi: int, relative_to: str, channels: Sequence[str] = DEFAULT_CHANNELS
) -> FeatureParams:
    return FeatureParams(d=d, l=lo, u=hi, channels=tuple(channels), relative_to=relative_to)


# One measurement: table, setting, model, task, trials, features, the paper's number.
Step = tuple[str, str, str, str, list[Trial | Featured], FeatureParams, float | None]


def plan(exp: Experiment) -> list[Step]:
    """Return every measurement of the paper's experiment (run each with `exp.evaluate(*step)`)."""
    rel = exp.relative_to
    square = exp.of_shape(4)
    steps: list[Step] = []
    table1 = _params(800, 200, 1000, rel)
    for model in MODELS:
        for k, task in enumerate(("t1", "t2")):
            steps.append(
                (
                    "Table 1 (n = 4, d = 800, l = 200, u = 1000)",
                    "",
                    model,
                    task,
                    square,
                    table1,
                    PAPER_T1[model][k],
                )
            )
    for d, lo, hi in SETTINGS_T2:
        for k, task in enumerate(("t1", "t2")):
            steps.append(
                (
                    "Table 2 (MLP, n = 4)",
                    f"d={d} l={lo} u={hi}",
                    "mlp",
                    task,
                    square,
                    _params(d, lo, hi, rel),
                    PAPER_T2[(d, lo, hi)][k],
                )
            )
    inputs = {
        "Fx Fy Mx My": DEFAULT_CHANNELS,
        "+ Fz": (*DEFAULT_CHANNELS, "Fz"),
        "+ Mz": (*DEFAULT_CHANNELS, "Mz"),
    }
    for name, channels in inputs.items():
        steps.append(
            (
                "Inputs (MLP, n = 4, d = 50, l = 200, u = 600, T1)",
                name,
                "mlp",
                "t1",
                square,
                _params(50, 200, 600, rel, channels),
                PAPER_INPUTS[name],
            )
        )
    table4 = _params(50, 200, 1000, rel)
    for n, paper in PAPER_T4.items():
        for k, task in enumerate(("t1", "t2")):
            steps.append(
                (
                    "Table 4 (MLP, d = 50, l = 200, u = 1000)",
                    f"n={n}",
                    "mlp",
                    task,
                    exp.of_shape(n),
                    table4,
                    paper[k],
                )
            )
    steps.append(
        (
            "Shape recognition (MLP, d = 50, l = 200, u = 1000)",
            "all shapes",
            "mlp",
            "shape",
            exp.trials,
            table4,
            PAPER_SHAPE,
        )
    )
    return steps


def _num(value: float | None) -> str:
    return "-" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.2f}"


def findings(cells: Sequence[Cell]) -> list[str]:
    """Return what holds of the paper's claims on this data, from the measured numbers."""
    lines = []
    by = {(c.table.split(" (")[0], c.setting, c.model, c.task): c.kfold_mean for c in cells}
    t4 = {
        n: (by.get(("Table 4", f"n={n}", "MLP", "t1")), by.get(("Table 4", f"n={n}", "MLP", "t2")))
        for n in PAPER_T4
    }
    pairs = [(a, b) for a, b in t4.values() if a is not None and b is not None]
    if pairs:
        easier = sum(a > b for a, b in pairs)
        lines.append(
            f"T1 is easier than T2 (k-fold, MLP) for {easier} of {len(pairs)} shapes (the paper: 5 of 5)."
        )
    ones = [(n, a) for n, (a, _) in t4.items() if a is not None]
    if len(ones) >= 3:
        rho = pd.Series([a for _, a in ones]).corr(pd.Series([float(n) for n, _ in ones]), method="spearman")
        lines.append(
            f"T1 accuracy against n: Spearman rho = {rho:+.2f} (the paper: rises with n, rho = +1.00)."
        )
    early, late = (
        by.get(("Table 2", "d=50 l=200 u=600", "MLP", "t2")),
        by.get(("Table 2", "d=50 l=600 u=1000", "MLP", "t2")),
    )
    if early is not None and late is not None:
        verdict = (
            "the earlier window is more informative, as in the paper"
            if early > late
            else "unlike the paper, the earlier window is not more informative"
        )
        lines.append(f"T2 from samples 200..600: {early:.1f} %, from 600..1000: {late:.1f} % ({verdict}).")
    return lines


def report(exp: Experiment, out: Path) -> tuple[Path, Path]:
    """Write the cells as report/tables.csv and report/README.md (Markdown beside the paper's numbers)."""
    out.mkdir(parents=True, exist_ok=True)
    frame = pd.DataFrame([c.__dict__ for c in exp.cells])
    csv = out / "tables.csv"
    frame.to_csv(csv, index=False)
    lines = [
        f"# The paper's experiment on {len(exp.trials)} trials",
        "",
        (
            f"Accuracy on the test set, %. `split`: one stratified split ({int(exp.test_size * 100)} % "
            f"test, seed 0); `k-fold`: stratified {exp.folds}-fold mean ± std; `paper`: the paper's "
            f"number. Windows counted from the trial's {exp.relative_to}."
        ),
        "",
    ]
    tables = list(dict.fromkeys(c.table for c in exp.cells))
    for table in tables:
        lines += [
            f"## {table}",
            "",
            "| setting | model | task | split | k-fold | paper | trials | note |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for cell in (c for c in exp.cells if c.table == table):
            kfold = "-" if cell.kfold_mean is None else f"{cell.kfold_mean:.2f} ± {cell.kfold_std or 0:.2f}"
            lines.append(
                f"| {cell.setting} | {cell.model} | {cell.task.upper()} | {_num(cell.split)} | {kfold} | "
                f"{_num(cell.paper)} | {cell.trials} | {cell.note} |"
            )
        lines.append("")
    lines += ["## What holds on this data", "", *[f"- {line}" for line in findings(exp.cells)], ""]
    md = out / "README.md"
    md.write_text("\n".join(lines))
    return csv, md


def feature_params(relative_to: str = "start") -> list[FeatureParams]:
    """Return every set of feature parameters the paper's experiment measures with."""
    return list(dict.fromkeys(step[5] for step in plan(Experiment([], relative_to=relative_to))))


def featured_input(
    source: Input, spec: ReadSpec, *, theta_l: float | None, relative_to: str = "start"
) -> list[Featured]:
    """Read one input, label its trials as `prepare` does, and reduce them to their features (a task)."""
    trials = read_input(source, spec)
    return (
        [featured(t, feature_params(relative_to)) for t in prepare(trials, theta_l=theta_l)] if trials else []
    )


def prepare(trials: Sequence[Trial], *, theta_l: float | None = None) -> list[Trial]:
    """Return the trials labelled (existing labels kept unless theta_l asks to redo T2)."""
    if not trials:
        raise OptionsError("no trials to run the experiment on")
    return [
        label_trial(t, theta_l=theta_l) if theta_l is not None or "t1" not in t.meta.labels else t
        for t in trials
    ]


def gather(
    paths: Iterable[Path | str],
    spec: ReadSpec,
    *,
    theta_l: float | None = None,
    relative_to: str = "start",
    executor: object | None = None,
) -> list[Trial | Featured]:
    """Return what the experiment runs on: every input's trials labelled, here; on `executor` (a Dask
    cluster) each input is read, labelled and reduced to its features by a worker, only those sent back.
    """  # noqa: D205
    if executor is None:
        return list(prepare(read_all(paths, spec), theta_l=theta_l))
    found, _ = find_inputs(paths, spec)
    failed: list[str] = []
    reduce = partial(featured_input, spec=spec, theta_l=theta_l, relative_to=relative_to)
    got: list[Trial | Featured] = []
    for part in run_all(reduce, found, lambda s, why: failed.append(f"{s.path}: {why}"), executor=executor):
        got.extend(part or [])
    if failed:
        raise OptionsError(f"{len(failed)} of {len(found)} inputs not read, first: {failed[0]}")
    if not got:
        raise OptionsError("no trials to run the experiment on")
    return got


def run(exp: Experiment, on_step: Callable[[str, int], None] | None = None) -> Experiment:
    """Evaluate every step of the experiment's plan; `on_step(name, steps done)` is told before each."""
    for done, step in enumerate(plan(exp)):
        if on_step is not None:
            on_step(step[0], done)
        exp.evaluate(*step)
    return exp


__all__ = [
    "Cell",
    "Experiment",
    "Step",
    "feature_params",
    "featured_input",
    "findings",
    "gather",
    "plan",
    "prepare",
    "report",
    "run",
]

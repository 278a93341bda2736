"""The paper's eight classifiers as scikit-learn Pipelines; training, safe model files, predictions."""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.discriminant_analysis import LinearDiscriminantAnalysis, QuadraticDiscriminantAnalysis
from sklearn.ensemble import AdaBoostClassifier, RandomForestClassifier
from sklearn.exceptions import ConvergenceWarning
from sklearn.naive_bayes import GaussianNB
from sklearn.neural_network import MLPClassifier
from sklearn.pipeline import Pipeline
from sklearn.svm import SVC
from sklearn.tree import DecisionTreeClassifier

from ftlog import __version__
from ftlog.analysis.features import Featured, FeatureParams, feature_matrix, window
from ftlog.analysis.labels import TASKS, label_trial
from ftlog.analysis.modelcheck import ModelError, check_pipeline
from ftlog.analysis.scaling import ChannelMaxAbs
from ftlog.core.schema import Trial
from ftlog.core.vocab import MODELS
from ftlog.errors import OptionsError
from ftlog.store.atomic import writable_file, write_atomically

SEED = 0
MODEL_SUFFIX = ".skops"


def _classifiers() -> dict[str, Callable[[], Any]]:
    return {
        "svm": lambda: SVC(kernel="linear", random_state=SEED),
        "dt": lambda: DecisionTreeClassifier(random_state=SEED),
        "rndf": lambda: RandomForestClassifier(random_state=SEED),
        "ada": lambda: AdaBoostClassifier(random_state=SEED),
        "gaus": GaussianNB,
        "lda": LinearDiscriminantAnalysis,
        # Shrunk covariances: a class may have fewer trials than there are features.
        "qda": lambda: QuadraticDiscriminantAnalysis(solver="eigen", shrinkage=0.1),
        # The paper's MLP: scikit-learn's defaults (200 lbfgs iterations) but for the layers.
        "mlp": lambda: MLPClassifier(
            hidden_layer_sizes=(100, 50), solver="lbfgs", activation="relu", random_state=SEED
        ),
    }


PAPER_NAMES = {
    "svm": "SVM",
    "dt": "DT",
    "rndf": "RNDF",
    "ada": "ADA",
    "gaus": "GAUS",
    "lda": "LDA",
    "qda": "QDA",
    "mlp": "MLP",
}


def pipeline(model: str, params: FeatureParams) -> Pipeline:
    """Return the pipeline of `model`: the channel scaling of Eq. 1, then the classifier."""
    makers = _classifiers()
    if model not in makers:
        raise OptionsError(f"unknown model {model!r}; known: {', '.join(MODELS)}")
    return Pipeline([("scale", ChannelMaxAbs(frames=params.frames)), ("classify", makers[model]())])


def targets(trials: Sequence[Trial | Featured], task: str) -> np.ndarray[Any, Any]:
    """Return the labels of `task` for trials (labelled from their pose when they lack it)."""
    if task not in TASKS:
        raise OptionsError(f"unknown task {task!r}; known: {', '.join(TASKS)}")
    values = []
    for trial in trials:
        labels = trial.meta.labels
        if task not in labels and isinstance(trial, Trial):  # a Featured was labelled where it was read
            labels = label_trial(trial).meta.labels
        if task not in labels:
            raise OptionsError(f"{trial.meta.id}: no {task} label (it needs the shape and clearance)")
        values.append(str(labels[task]))
    return np.array(values)


def fit(estimator: Pipeline, x: np.ndarray[Any, Any], y: np.ndarray[Any, Any]) -> Pipeline:
    """Fit quietly: lbfgs and QDA warnings on small datasets are expected, not news."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        warnings.filterwarnings("ignore", message="Variables are collinear")
        return estimator.fit(x, y)


@dataclass
class Model:
    """A trained classifier with what it was trained on: task, features, classes, data size."""

    task: str
    model: str
    params: FeatureParams
    pipeline: Pipeline
    classes: list[str]
    trained_on: int
    rate: float | None = None  # Hz of the training trials: the features count samples
    ftlog_version: str = __version__

    def check(self, trial: Trial) -> None:
        """Refuse a trial whose sample rate differs from the training data's (its frames would differ)."""
        rate = trial.meta.sample_rate
        if self.rate is not None and rate is not None and abs(rate - self.rate) > 0.02 * self.rate:
            raise OptionsError(
                f"{trial.meta.id}: sampled at {rate:g} Hz, but the model was trained on {self.rate:g} Hz "
                f"trials (its features count samples: d={self.params.d}, l={self.params.l}, "
                f"u={self.params.u}); "
                "resample the trial or train a model at its rate"
            )

    def predict(self, trials: Sequence[Trial]) -> list[tuple[str, float]]:
        """Return the predicted label and its probability for each trial."""
        for trial in trials:
            self.check(trial)
        x = feature_matrix(trials, self.params)
        if hasattr(self.pipeline, "predict_proba"):
            probabilities = self.pipeline.predict_proba(x)
        else:  # the linear SVM: a softmax of its decision scores (a score, not a calibrated probability)
            scores = np.asarray(self.pipeline.decision_function(x)).reshape(len(x), -1)
            if scores.shape[1] == 1:
                scores = np.column_stack([-scores[:, 0], scores[:, 0]])
            exp = np.exp(scores - scores.max(axis=1, keepdims=True))
            probabilities = exp / exp.sum(axis=1, keepdims=True)
        best = probabilities.argmax(axis=1)
        classes = self.pipeline.classes_
        return [(str(classes[k]), float(p[k])) for k, p in zip(best, probabilities, strict=True)]


def train(
    trials: Sequence[Trial], *, task: str, model: str = "mlp", params: FeatureParams | None = None
) -> Model:
    """Train `model` for `task` on all of `trials`."""
    features = params or FeatureParams()
    x = feature_matrix(trials, features)
    y = targets(trials, task)
    if len(set(y)) < 2:
        raise OptionsError(f"all {len(y)} trials have the {task} label {str(y[0])!r}: nothing to learn")
    fitted = fit(pipeline(model, features), x, y)
    classes = sorted({str(v) for v in y})
    rates = [t.meta.sample_rate for t in trials if t.meta.sample_rate]
    rate = float(np.median(rates)) if rates else None
    return Model(
        task=task,
        model=model,
        params=features,
        pipeline=fitted,
        classes=classes,
        trained_on=len(y),
        rate=rate,
    )


def predict(model: Model, trials: Sequence[Trial]) -> list[Trial]:
    """Return the trials with the model's prediction added to `meta.predictions` (at the window's end)."""
    out = []
    for trial, (label, confidence) in zip(trials, model.predict(trials), strict=True):
        start, stop = window(trial, model.params)  # the samples the model looked at (it read them all)
        made = {
            "start": float(trial["t"][start]),  # the window's first sample: where its bar begins
            "time": float(trial["t"][stop - 1]),  # its last: when the prediction could be made
            "label": label,
            "confidence": confidence,
            "model": f"{model.model} ({model.task})",
        }
        before = trial.meta.predictions.get(model.task, [])
        predictions = {**trial.meta.predictions, model.task: [*before, made]}
        out.append(trial.with_meta(replace(trial.meta, predictions=predictions)))
    return out


def model_path(path: Path | str) -> Path:
    """Return `path` when a model file can be written there (its ending, its folder), before any training."""
    path = Path(path)
    if path.suffix != MODEL_SUFFIX:
        raise OptionsError(f"{path}: a model file must end in {MODEL_SUFFIX}")
    return writable_file(path)


def save_model(model: Model, path: Path | str) -> Path:
    """Write a model as a skops file (no pickle): the pipeline and what it was trained with."""
    import skops.io as sio  # noqa: PLC0415 - only to save and load models

    path = model_path(path)
    state = {
        "task": model.task,
        "model": model.model,
        "params": model.params.to_dict(),
        "pipeline": model.pipeline,
        "classes": list(model.classes),
        "trained_on": model.trained_on,
        "rate": model.rate,
        "ftlog_version": model.ftlog_version,
    }
    write_atomically(path, lambda target: sio.dump(state, target))
    return path


def load_model(path: Path | str) -> Model:
    """Read a model file, constructing only the types ftlog's own pipelines hold (analysis.modelfile)."""
    from ftlog.analysis.modelfile import load_state  # noqa: PLC0415 - skops loads only here

    state = load_state(Path(path))
    if not isinstance(state.get("pipeline"), Pipeline):
        raise OptionsError(f"{path}: not an ftlog model file (no scikit-learn pipeline in it)")
    try:
        params = FeatureParams(**{**state["params"], "channels": tuple(state["params"]["channels"])})
        check_pipeline(state["pipeline"], len(params.channels) * params.frames)
        return Model(
            task=state["task"],
            model=state["model"],
            params=params,
            pipeline=state["pipeline"],
            classes=list(state["classes"]),
            trained_on=int(state["trained_on"]),
            rate=state.get("rate"),
            ftlog_version=str(state.get("ftlog_version", "")),
        )
    except (KeyError, TypeError) as exc:
        raise OptionsError(f"{path}: not an ftlog model file (missing {exc})") from None
    except (
        ModelError,
        AttributeError,
        ValueError,
    ) as exc:  # an array or a field off its estimator's invariants
        raise OptionsError(f"{path}: a damaged or foreign model file: {exc}") from None


__all__ = [
    "MODELS",
    "PAPER_NAMES",
    "Model",
    "load_model",
    "model_path",
    "pipeline",
    "predict",
    "save_model",
    "targets",
    "train",
]

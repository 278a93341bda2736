"""A loaded model's every array checked against its estimator's invariants, before anything runs on it.

scikit-learn's compiled predictors trust their arrays: a tree node whose child is out of range
reads outside memory, a node that is its own child loops forever, an SVC whose support counts
disagree with its vectors crashes libsvm. A model file from a stranger is refused in one line
when any array has the wrong shape, dtype or range, or holds NaN or infinity.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from sklearn.discriminant_analysis import LinearDiscriminantAnalysis, QuadraticDiscriminantAnalysis
from sklearn.ensemble import AdaBoostClassifier, RandomForestClassifier
from sklearn.naive_bayes import GaussianNB
from sklearn.neural_network import MLPClassifier
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import LabelBinarizer
from sklearn.svm import SVC
from sklearn.tree import DecisionTreeClassifier

from ftlog.analysis.scaling import ChannelMaxAbs
from ftlog.errors import FtlogError

MAX_ESTIMATORS = 10_000  # trees of a forest or a boosted ensemble
MAX_NODES = 10_000_000  # nodes of one tree
KERNELS = ("linear", "rbf", "poly", "sigmoid")
ACTIVATIONS = ("identity", "logistic", "tanh", "relu")
OUT_ACTIVATIONS = ("softmax", "logistic", "identity")


class ModelError(FtlogError):
    """An array of a model breaks its estimator's invariants; the text says which."""


def _array(
    owner: str,
    name: str,
    value: object,
    *,
    dtype: type | None = np.float64,
    shape: tuple[int | None, ...] | None = None,
) -> np.ndarray[Any, Any]:
    """Return `value` checked: an ndarray of `dtype` and `shape` (None: any size there), finite if float."""
    if not isinstance(value, np.ndarray):
        raise ModelError(f"{owner}.{name} is a {type(value).__name__}, not an array")
    if dtype is not None and value.dtype != np.dtype(dtype):
        raise ModelError(f"{owner}.{name} is of {value.dtype}, not {np.dtype(dtype)}")
    if shape is not None and (
        value.ndim != len(shape)
        or any(w is not None and w != s for w, s in zip(shape, value.shape, strict=True))
    ):
        wanted = "(" + ", ".join("any" if w is None else str(w) for w in shape) + ")"
        raise ModelError(f"{owner}.{name} has the shape {value.shape}, not {wanted}")
    if value.dtype.kind == "f" and not np.isfinite(value).all():
        raise ModelError(f"{owner}.{name} holds NaN or infinity")
    return value


def _integer(owner: str, name: str, value: object, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not low <= int(value) <= high:
        raise ModelError(f"{owner}.{name} is {value!r}, not a whole number in [{low}, {high}]")
    return int(value)


def _real(owner: str, name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ModelError(f"{owner}.{name} is {value!r}, not a number")
    if not np.isfinite(float(value)):
        raise ModelError(f"{owner}.{name} is {value!r}, not a finite number")
    return float(value)


def _choice(owner: str, name: str, value: object, allowed: tuple[object, ...]) -> None:
    if not isinstance(value, str | bool | type(None)) or value not in allowed:
        raise ModelError(f"{owner}.{name} is {value!r}, not one of {', '.join(map(repr, allowed))}")


def _classes(owner: str, est: Any, k: int | None = None) -> int:  # noqa: ANN401 - an estimator
    classes = getattr(est, "classes_", None)
    if not isinstance(classes, np.ndarray) or classes.ndim != 1 or classes.dtype.kind not in "Uiuf":
        raise ModelError(f"{owner}.classes_ is not a 1-D array of labels")
    if classes.dtype.kind == "f":
        _array(owner, "classes_", classes, dtype=None)
    if (
        len(set(classes.tolist())) != len(classes)
        or len(classes) < 2
        or (k is not None and len(classes) != k)
    ):
        raise ModelError(
            f"{owner}.classes_ holds {len(classes)} labels, not {k or 'two or more'} distinct ones"
        )
    return len(classes)


def check_tree(owner: str, tree: Any, n_features: int, k: int) -> None:  # noqa: ANN401 - a fitted tree
    """Check a decision tree: its nodes form one tree from the root, every split reads a feature there is."""
    if not isinstance(tree, DecisionTreeClassifier):
        raise ModelError(f"{owner} is a {type(tree).__name__}, not a decision tree")
    _classes(owner, tree, k)
    _integer(owner, "n_features_in_", getattr(tree, "n_features_in_", None), n_features, n_features)
    _integer(owner, "n_outputs_", getattr(tree, "n_outputs_", None), 1, 1)
    _integer(owner, "n_classes_", getattr(tree, "n_classes_", None), k, k)
    inner = getattr(tree, "tree_", None)
    if inner is None or type(inner).__name__ != "Tree":
        raise ModelError(f"{owner}.tree_ is not a fitted tree")
    if inner.n_features != n_features or inner.n_outputs != 1 or list(inner.n_classes) != [k]:
        raise ModelError(
            f"{owner}.tree_ is shaped for {inner.n_features} features and {list(inner.n_classes)} classes"
        )
    state = inner.__getstate__()
    count = _integer(owner, "tree_.node_count", state.get("node_count"), 1, MAX_NODES)
    nodes = state.get("nodes")
    if not isinstance(nodes, np.ndarray) or nodes.shape != (count,) or nodes.dtype.names is None:
        raise ModelError(f"{owner}.tree_ holds no node array of {count} nodes")
    _array(owner, "tree_.values", state.get("values"), shape=(count, 1, k))
    left, right = nodes["left_child"], nodes["right_child"]
    leaf = left == -1
    if not np.array_equal(leaf, right == -1):
        raise ModelError(f"{owner}.tree_ has a node with one child")
    inside = (left[~leaf] >= 1) & (left[~leaf] < count) & (right[~leaf] >= 1) & (right[~leaf] < count)
    if not inside.all():
        raise ModelError(f"{owner}.tree_ has a child outside its {count} nodes")
    features, thresholds = nodes["feature"][~leaf], nodes["threshold"][~leaf]
    if ((features < 0) | (features >= n_features)).any():
        raise ModelError(f"{owner}.tree_ splits on a feature it does not have")
    if not np.isfinite(thresholds).all():
        raise ModelError(f"{owner}.tree_ has a split at NaN or infinity")
    if "missing_go_to_left" in nodes.dtype.names and (nodes["missing_go_to_left"] > 1).any():
        raise ModelError(f"{owner}.tree_ has a node that sends missing values neither left nor right")
    seen = np.zeros(count, dtype=bool)
    seen[0] = True
    frontier = np.array([0])
    reached = 1
    while len(frontier):  # breadth first from the root: every node once, none twice (no cycle, no sharing)
        inner_nodes = frontier[left[frontier] != -1]
        children = np.concatenate([left[inner_nodes], right[inner_nodes]])
        if seen[children].any() or len(np.unique(children)) != len(children):
            raise ModelError(f"{owner}.tree_ reaches a node twice (a cycle, or a shared child)")
        seen[children] = True
        reached += len(children)
        frontier = children
    if reached != count:
        raise ModelError(f"{owner}.tree_ has {count - reached} nodes its root does not reach")


def _ensemble(owner: str, est: Any, n_features: int, k: int) -> int:  # noqa: ANN401
    trees = getattr(est, "estimators_", None)
    if not isinstance(trees, list) or not 1 <= len(trees) <= MAX_ESTIMATORS:
        raise ModelError(f"{owner}.estimators_ is not a list of 1 to {MAX_ESTIMATORS} trees")
    _integer(owner, "n_classes_", getattr(est, "n_classes_", None), k, k)
    for i, tree in enumerate(trees):
        check_tree(f"{owner}.estimators_[{i}]", tree, n_features, k)
    return len(trees)


def _forest(owner: str, est: Any, n_features: int, k: int) -> None:  # noqa: ANN401
    _ensemble(owner, est, n_features, k)
    _integer(owner, "n_outputs_", getattr(est, "n_outputs_", None), 1, 1)
    if est.n_jobs is not None:
        _integer(owner, "n_jobs", est.n_jobs, -1, 1)  # a file does not choose how many processes run


def _boost(owner: str, est: Any, n_features: int, k: int) -> None:  # noqa: ANN401
    n = _ensemble(owner, est, n_features, k)
    weights = _array(owner, "estimator_weights_", getattr(est, "estimator_weights_", None), shape=(None,))
    if len(weights) < n:
        raise ModelError(f"{owner} has {n} trees but {len(weights)} weights")
    _real(owner, "learning_rate", est.learning_rate)


def _svc(owner: str, est: Any, n_features: int, k: int) -> None:  # noqa: ANN401
    _choice(owner, "kernel", est.kernel, KERNELS)
    if est._sparse is not False:  # noqa: SLF001 - libsvm's own fields, read as it reads them
        raise ModelError(f"{owner} is a sparse SVC, which ftlog never writes")
    vectors = _array(owner, "support_vectors_", est.support_vectors_, shape=(None, n_features))
    if not vectors.flags.c_contiguous:
        raise ModelError(f"{owner}.support_vectors_ is not contiguous")
    n_sv = len(vectors)
    counts = _array(owner, "_n_support", est._n_support, dtype=np.int32, shape=(k,))  # noqa: SLF001
    if (counts < 0).any() or int(counts.sum()) != n_sv:
        raise ModelError(f"{owner}: the support counts {counts.tolist()} do not add up to {n_sv} vectors")
    pairs = k * (k - 1) // 2
    for name in ("_dual_coef_", "dual_coef_"):
        _array(owner, name, getattr(est, name), shape=(k - 1, n_sv))
    for name in ("_intercept_", "intercept_"):
        _array(owner, name, getattr(est, name), shape=(pairs,))
    for name in ("_probA", "_probB"):
        if len(_array(owner, name, getattr(est, name), shape=(None,))) not in (0, pairs):
            raise ModelError(f"{owner}.{name} has neither 0 nor {pairs} values")
    fit = est.shape_fit_
    if not isinstance(fit, tuple) or len(fit) != 2:
        raise ModelError(f"{owner}.shape_fit_ is not a (samples, features) pair")
    samples = _integer(owner, "shape_fit_[0]", fit[0], max(n_sv, 1), 1 << 40)
    _integer(owner, "shape_fit_[1]", fit[1], n_features, n_features)
    support = _array(owner, "support_", est.support_, dtype=np.int32, shape=(n_sv,))
    if ((support < 0) | (support >= samples)).any():
        raise ModelError(f"{owner}.support_ points outside the {samples} training samples")
    _array(owner, "class_weight_", est.class_weight_, shape=(k,))
    _real(owner, "_gamma", est._gamma)  # noqa: SLF001
    _real(owner, "coef0", est.coef0)
    _integer(owner, "degree", est.degree, 0, 100)
    _integer(owner, "fit_status_", est.fit_status_, 0, 0)
    _choice(owner, "decision_function_shape", est.decision_function_shape, ("ovr", "ovo"))
    _choice(owner, "break_ties", est.break_ties, (True, False))


def _gaussian_nb(owner: str, est: Any, n_features: int, k: int) -> None:  # noqa: ANN401
    _array(owner, "theta_", est.theta_, shape=(k, n_features))
    if (_array(owner, "var_", est.var_, shape=(k, n_features)) <= 0).any():
        raise ModelError(f"{owner}.var_ holds a variance that is not positive")
    if (_array(owner, "class_prior_", est.class_prior_, shape=(k,)) < 0).any():
        raise ModelError(f"{owner}.class_prior_ holds a negative prior")
    _array(owner, "class_count_", est.class_count_, shape=(k,))
    _real(owner, "epsilon_", est.epsilon_)


def _lda(owner: str, est: Any, n_features: int, k: int) -> None:  # noqa: ANN401
    rows = 1 if k == 2 else k
    _array(owner, "coef_", est.coef_, shape=(rows, n_features))
    _array(owner, "intercept_", est.intercept_, shape=(rows,))
    _array(owner, "priors_", est.priors_, shape=(k,))
    _array(owner, "means_", est.means_, shape=(k, n_features))
    _choice(owner, "solver", est.solver, ("svd", "lsqr", "eigen"))
    if hasattr(est, "scalings_"):
        _array(owner, "scalings_", est.scalings_, shape=(n_features, None))
    if hasattr(est, "xbar_"):
        _array(owner, "xbar_", est.xbar_, shape=(n_features,))


def _qda(owner: str, est: Any, n_features: int, k: int) -> None:  # noqa: ANN401
    _array(owner, "means_", est.means_, shape=(k, n_features))
    if (_array(owner, "priors_", est.priors_, shape=(k,)) <= 0).any():
        raise ModelError(f"{owner}.priors_ holds a prior that is not positive")
    rotations, scalings = est.rotations_, est.scalings_
    if not (
        isinstance(rotations, list) and isinstance(scalings, list) and len(rotations) == k == len(scalings)
    ):
        raise ModelError(f"{owner}: rotations_ and scalings_ are not lists of {k} arrays")
    for i, (rotation, scaling) in enumerate(zip(rotations, scalings, strict=True)):
        s = _array(owner, f"scalings_[{i}]", scaling, shape=(None,))
        _array(owner, f"rotations_[{i}]", rotation, shape=(n_features, len(s)))
        if (s <= 0).any():
            raise ModelError(f"{owner}.scalings_[{i}] holds a scale that is not positive")
    _real(owner, "reg_param", est.reg_param)


def _mlp(owner: str, est: Any, n_features: int, k: int) -> None:  # noqa: ANN401
    coefs, intercepts = est.coefs_, est.intercepts_
    if not isinstance(coefs, list) or not isinstance(intercepts, list) or not 1 <= len(coefs) <= 100:
        raise ModelError(f"{owner}: coefs_ and intercepts_ are not lists of layers")
    if len(intercepts) != len(coefs):
        raise ModelError(f"{owner} has {len(coefs)} weight layers but {len(intercepts)} bias layers")
    width = n_features
    for i, (coef, intercept) in enumerate(zip(coefs, intercepts, strict=True)):
        out = _array(owner, f"coefs_[{i}]", coef, shape=(width, None)).shape[1]
        _array(owner, f"intercepts_[{i}]", intercept, shape=(out,))
        width = out
    outputs = 1 if k == 2 else k
    if width != outputs:
        raise ModelError(f"{owner}: its last layer has {width} outputs, not {outputs} for {k} classes")
    _integer(owner, "n_layers_", est.n_layers_, len(coefs) + 1, len(coefs) + 1)
    _integer(owner, "n_outputs_", est.n_outputs_, outputs, outputs)
    _choice(owner, "activation", est.activation, ACTIVATIONS)
    _choice(owner, "out_activation_", est.out_activation_, OUT_ACTIVATIONS)
    binarizer = getattr(est, "_label_binarizer", None)
    if not isinstance(binarizer, LabelBinarizer):
        raise ModelError(f"{owner} has no label binarizer")
    _classes(f"{owner}._label_binarizer", binarizer, k)


CHECKS: dict[type, Callable[[str, Any, int, int], None]] = {
    SVC: _svc,
    DecisionTreeClassifier: check_tree,
    RandomForestClassifier: _forest,
    AdaBoostClassifier: _boost,
    GaussianNB: _gaussian_nb,
    LinearDiscriminantAnalysis: _lda,
    QuadraticDiscriminantAnalysis: _qda,
    MLPClassifier: _mlp,
}


def check_pipeline(pipeline: Any, n_features: int) -> None:  # noqa: ANN401 - whatever the file held
    """Check an ftlog pipeline (Eq. 1's scaling, then one classifier) for inputs of `n_features`."""
    if type(pipeline) is not Pipeline or not isinstance(pipeline.steps, list) or len(pipeline.steps) != 2:
        raise ModelError("the pipeline is not the two steps ftlog writes (scaling, classifier)")
    (_, scale), (_, classify) = pipeline.steps
    if type(scale) is not ChannelMaxAbs:
        raise ModelError("the pipeline's first step is not ftlog's channel scaling")
    frames = _integer("scale", "frames", scale.frames, 1, n_features)
    values = _array("scale", "scale_", getattr(scale, "scale_", None), shape=(None,))
    if len(values) * frames != n_features or (values <= 0).any():
        raise ModelError(
            f"scale.scale_ holds {len(values)} channel scales, not {n_features // frames} positive ones"
        )
    check = CHECKS.get(type(classify))
    if check is None:
        raise ModelError(f"the classifier is a {type(classify).__name__}, which ftlog never writes")
    owner = type(classify).__name__
    k = _classes(owner, classify)
    _integer(owner, "n_features_in_", getattr(classify, "n_features_in_", None), n_features, n_features)
    check(owner, classify, n_features, k)


__all__ = ["ModelError", "check_pipeline", "check_tree"]

"""Model files from strangers: every node of a skops file checked against an explicit allow-list."""

from __future__ import annotations

import importlib
import io
import json
import re
import warnings
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from ftlog.errors import OptionsError

# (defining module, class, skops loader): exactly what ftlog's eight pipelines hold when saved,
# plus the harmless builtin scalars. A name is matched where the class is defined, never where
# it is merely imported (numpy.distutils.fcompiler.gnu.Popen is subprocess.Popen).
_BUILTINS = ("str", "int", "float", "bool", "NoneType")
_NUMPY_SCALARS = ("float64", "float32", "int64", "int32", "int8", "uint8", "bool")
ALLOWED_TYPES: frozenset[tuple[str, str, str]] = frozenset(
    {
        ("builtins", "dict", "DictNode"),
        ("builtins", "list", "ListNode"),
        ("builtins", "tuple", "TupleNode"),
        *(("builtins", name, loader) for name in _BUILTINS for loader in ("JsonNode", "TypeNode")),
        ("numpy", "ndarray", "NdArrayNode"),
        *(("numpy", name, "NdArrayNode") for name in _NUMPY_SCALARS),
        ("numpy.random.mtrand", "RandomState", "RandomStateNode"),
        ("ftlog.analysis.scaling", "ChannelMaxAbs", "ObjectNode"),
        ("sklearn.pipeline", "Pipeline", "ObjectNode"),
        ("sklearn.svm._classes", "SVC", "ObjectNode"),
        ("sklearn.tree._classes", "DecisionTreeClassifier", "ObjectNode"),
        ("sklearn.tree._tree", "Tree", "TreeNode"),
        ("sklearn.ensemble._forest", "RandomForestClassifier", "ObjectNode"),
        ("sklearn.ensemble._weight_boosting", "AdaBoostClassifier", "ObjectNode"),
        ("sklearn.naive_bayes", "GaussianNB", "ObjectNode"),
        ("sklearn.discriminant_analysis", "LinearDiscriminantAnalysis", "ObjectNode"),
        ("sklearn.discriminant_analysis", "QuadraticDiscriminantAnalysis", "ObjectNode"),
        ("sklearn.neural_network._multilayer_perceptron", "MLPClassifier", "ObjectNode"),
        ("sklearn.preprocessing._label", "LabelBinarizer", "ObjectNode"),
    }
)
# Where ftlog's own classes stood in earlier versions: such files are read as naming the new place
# (ftlog.features first, then ftlog.scaling until the package per stage).
MOVED = {(old, "ChannelMaxAbs"): ("ftlog.analysis.scaling", "ChannelMaxAbs")
         for old in ("ftlog.features", "ftlog.scaling")}  # fmt: skip
SCHEMA = "schema.json"
MAX_FILE = 1 << 31  # bytes of a model file (a forest of 10^4 deep trees is far less)
MAX_UNPACKED = 1 << 31  # bytes a model file may unpack to at the most, whatever it declares
MAX_RATIO = 20  # and at most this many times its own size, plus SLACK (ftlog writes them stored, ratio ~1)
SLACK = 1 << 20
MAX_DEPTH = 100  # nesting of its schema's brackets (ftlog's own files: under 30)
MAX_NODES = 2_000_000
_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"')


def read_bytes(path: Path) -> bytes:
    """Return a model file's bytes, read once: what is checked is what is loaded."""
    try:
        with path.open("rb") as stream:
            data = stream.read(MAX_FILE + 1)
    except OSError as exc:
        raise OptionsError(f"{path}: cannot read the model file ({exc.strerror or exc})") from None
    if len(data) > MAX_FILE:
        raise OptionsError(
            f"{path}: the model file is larger than {MAX_FILE:,} bytes; it is not a model ftlog wrote"
        )
    return data


def _depth(text: bytes) -> int:
    """Return how deep a JSON text's brackets nest (strings left out), without parsing it."""
    codes = np.frombuffer(_STRING.sub(b'""', text), dtype=np.uint8)
    steps = np.isin(codes, (ord("["), ord("{"))).astype(np.int64) - np.isin(codes, (ord("]"), ord("}")))
    return int(np.cumsum(steps).max(initial=0))


def schema_types(path: Path, data: bytes | None = None) -> set[tuple[str, str, str]]:
    """Return every (module, class, loader) a skops file names (its bytes, if read), after checking sizes."""
    data = read_bytes(path) if data is None else data
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            unpacked = sum(item.file_size for item in archive.infolist())
            limit = min(MAX_UNPACKED, MAX_RATIO * len(data) + SLACK)
            if unpacked > limit:
                raise OptionsError(
                    f"{path}: the model file unpacks to {unpacked:,} bytes, past the {limit:,} ftlog allows "
                    "for a file of its size; it is not a model ftlog wrote"
                )
            text = archive.read(SCHEMA)
        if len(text) > limit:  # what the directory declared was not what the entry held
            raise OptionsError(f"{path}: its schema unpacks past the size it declares")
        if _depth(text) > MAX_DEPTH:
            raise OptionsError(
                f"{path}: the model file's schema nests deeper than {MAX_DEPTH}; it is not a model"
            )
        schema = json.loads(text)
    except (zipfile.BadZipFile, KeyError, ValueError, OSError, RecursionError, EOFError) as exc:
        raise OptionsError(f"{path}: not an ftlog model file ({type(exc).__name__}: {exc})") from None
    found: set[tuple[str, str, str]] = set()
    stack: list[Any] = [schema]
    seen = 0
    while stack:
        item = stack.pop()
        seen += 1
        if seen > MAX_NODES:
            raise OptionsError(f"{path}: the model file has more than {MAX_NODES:,} nodes")
        if isinstance(item, dict):
            if "__class__" in item or "__loader__" in item:
                found.add(
                    (str(item.get("__module__")), str(item.get("__class__")), str(item.get("__loader__")))
                )
            stack.extend(item.values())
        elif isinstance(item, list):
            stack.extend(item)
    return found


def _defined_there(module: str, name: str) -> bool:
    """Return True when `module.name` is a class defined in `module` itself (imported only if listed)."""
    if module == "builtins":
        return True  # builtins are never re-exports, and NoneType has no name there
    try:
        found = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError):
        return False
    return isinstance(found, type) and (found.__module__, found.__qualname__) == (module, name)


def refused_types(types: set[tuple[str, str, str]]) -> list[str]:
    """Return the dotted names among `types` that ftlog will not construct, sorted."""
    pairs = {(m, c) for m, c, _ in ALLOWED_TYPES}
    refused = set()
    for old_module, old_name, loader in types:
        module, name = MOVED.get((old_module, old_name), (old_module, old_name))
        if (module, name, loader) not in ALLOWED_TYPES or not _defined_there(module, name):
            refused.add(f"{old_module}.{old_name}" + (f" as {loader}" if (module, name) in pairs else ""))
    return sorted(refused)


def load_state(path: Path) -> dict[str, Any]:
    """Read a skops file whose every node is on the allow-list; refuse any other, naming its types."""
    import skops.io as sio  # noqa: PLC0415 - only to load models

    data = read_bytes(path)  # read once: what is checked is what is loaded
    nodes = schema_types(path, data)  # its sizes checked, every node listed
    refused = refused_types(nodes)
    if refused:
        named = ", ".join(refused[:3]) + (f" and {len(refused) - 3} more" if len(refused) > 3 else "")
        raise OptionsError(f"{path}: the model file holds types ftlog does not trust: {named}")
    trusted = sorted({f"{m}.{c}" for m, c, _ in nodes if m != "builtins"})
    try:
        with warnings.catch_warnings():  # a file of an earlier release names old module paths: data, not code
            warnings.filterwarnings("ignore", r"ftlog\.\S+ is now ", DeprecationWarning)
            state = sio.loads(data, trusted=trusted)
    except Exception as exc:  # noqa: BLE001 - whatever skops raises, the file is not one of ours
        raise OptionsError(f"{path}: not an ftlog model file ({type(exc).__name__}: {exc})") from None
    if not isinstance(state, dict):
        raise OptionsError(f"{path}: not an ftlog model file (it holds a {type(state).__name__})")
    return state


__all__ = ["ALLOWED_TYPES", "MAX_UNPACKED", "load_state", "refused_types", "schema_types"]

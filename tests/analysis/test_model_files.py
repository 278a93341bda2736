"""Model files from strangers: only the types ftlog's own pipelines hold are ever constructed."""

from __future__ import annotations

import importlib
import io
import json
import pkgutil
import subprocess
import sys
import warnings
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from ftlog.analysis.classify import MODELS, Model, load_model, pipeline, save_model
from ftlog.analysis.features import FeatureParams
from ftlog.analysis.modelfile import ALLOWED_TYPES, refused_types, schema_types
from ftlog.errors import OptionsError

from ..conftest import ROOT

sys.path.insert(0, str(ROOT / "benchmarks"))
from fuzz_models import run_cases

SMALL = FeatureParams(d=10, l=20, u=119)
LABELS = ("move down", "move left", "move right", "move up")


def _model(name: str, classes: tuple[str, ...] = LABELS) -> Model:
    rng = np.random.default_rng(0)
    x = rng.normal(size=(8 * len(classes), 4 * SMALL.frames))
    y = np.array(list(classes) * 8)
    fitted = pipeline(name, SMALL).fit(x, y)
    return Model(task="t1", model=name, params=SMALL, pipeline=fitted, classes=sorted(classes),
                 trained_on=len(y), rate=100.0, ftlog_version="test")  # fmt: skip


@pytest.fixture(scope="module")
def genuine(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return save_model(_model("mlp"), tmp_path_factory.mktemp("model") / "t1.skops")


def _with_node(source: Path, target: Path, node: dict[str, object]) -> Path:
    """Copy a model file, adding `node` to its top-level state under the key 'payload'."""
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "schema.json":
                schema = json.loads(data)
                schema["content"]["payload"] = node
                key_types = schema["key_types"]["content"]
                key_types.append(dict(key_types[0]))  # skops pairs each key with its type
                data = json.dumps(schema).encode()
            zout.writestr(item, data)
    return target


def _strings(*values: str) -> dict[str, object]:
    items = [{"__class__": "str", "__module__": "builtins", "__loader__": "JsonNode",
              "content": json.dumps(v), "is_json": True, "__id__": 10_000 + i}
             for i, v in enumerate(values)]  # fmt: skip
    return {"__class__": "tuple", "__module__": "builtins", "__loader__": "TupleNode",
            "content": [{"__class__": "list", "__module__": "builtins", "__loader__": "ListNode",
                         "content": items, "__id__": 9_998}], "__id__": 9_999}  # fmt: skip


def _popen_module() -> str:
    """A module under numpy or sklearn that merely imports subprocess.Popen (the attack's way in)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name in ("numpy.distutils.fcompiler.gnu", "numpy.distutils.exec_command"):
            try:
                if getattr(importlib.import_module(name), "Popen", None) is subprocess.Popen:
                    return name
            except ImportError:
                continue
    pytest.skip("no module under numpy re-exports subprocess.Popen in this numpy")
    return ""


def test_every_pipeline_ftlog_trains_loads_back(tmp_path: Path) -> None:
    for name in MODELS:
        for classes in (LABELS, ("rotate left", "rotate right")):
            path = save_model(_model(name, classes), tmp_path / f"{name}-{len(classes)}.skops")
            assert not refused_types(schema_types(path)), name
            back = load_model(path)
            assert back.classes == sorted(classes)
            assert (
                type(back.pipeline.named_steps["classify"]).__name__
                == type(_model(name, classes).pipeline.named_steps["classify"]).__name__
            )


def test_a_reexported_popen_never_runs(genuine: Path, tmp_path: Path) -> None:
    marker = tmp_path / "ran"
    node = {"__class__": "Popen", "__module__": _popen_module(), "__loader__": "ConstructorFromReduceNode",
            "content": _strings("touch", str(marker)), "__id__": 9_997}  # fmt: skip
    evil = _with_node(genuine, tmp_path / "popen.skops", node)
    with pytest.raises(OptionsError, match=r"types ftlog does not trust: numpy\.distutils\..*Popen"):
        load_model(evil)
    assert not marker.exists()


def test_a_memmap_node_never_touches_a_file(genuine: Path, tmp_path: Path) -> None:
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    node = {"__class__": "memmap", "__module__": "numpy", "__loader__": "ConstructorFromReduceNode",
            "content": _strings(str(victim), "uint8", "w+"), "__id__": 9_997}  # fmt: skip
    evil = _with_node(genuine, tmp_path / "memmap.skops", node)
    with pytest.raises(OptionsError, match=r"types ftlog does not trust: numpy\.memmap"):
        load_model(evil)
    assert victim.read_text() == "precious\n"


def test_an_allowed_class_under_another_loader_is_refused(genuine: Path, tmp_path: Path) -> None:
    node = {"__class__": "SVC", "__module__": "sklearn.svm._classes",
            "__loader__": "ConstructorFromReduceNode", "content": _strings("x"), "__id__": 9_997}  # fmt: skip
    with pytest.raises(OptionsError, match="does not trust"):
        load_model(_with_node(genuine, tmp_path / "loader.skops", node))


def test_a_zip_that_claims_more_than_it_holds_is_refused(genuine: Path, tmp_path: Path) -> None:
    bomb = tmp_path / "bomb.skops"
    with zipfile.ZipFile(genuine) as zin, zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            zout.writestr(item.filename, zin.read(item))
        zout.writestr("filler.npy", b"\0" * (80 << 20))
    with pytest.raises(OptionsError, match="unpacks to"):
        load_model(bomb)


def _reachable_classes(package: str) -> set[str]:
    """Every class named by `module.attr` over the importable modules of `package`."""
    names: set[str] = set()
    root = importlib.import_module(package)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for info in pkgutil.walk_packages(root.__path__, prefix=f"{package}."):
            if any(part in info.name for part in (".tests", "conftest", "._pyinstaller", "__main__")):
                continue
            try:
                module = importlib.import_module(info.name)
            except (Exception, SystemExit):  # noqa: BLE001, S112 - modules needing optional dependencies
                continue
            for attr, value in vars(module).items():
                if isinstance(value, type):
                    names.add(f"{info.name}.{attr}")
    return names


def test_no_class_reachable_under_sklearn_or_numpy_passes_unless_listed() -> None:
    allowed = {f"{m}.{c}" for m, c, _ in ALLOWED_TYPES}
    reachable = _reachable_classes("sklearn") | _reachable_classes("numpy")
    assert len(reachable) > 2000  # the scan really walked both trees
    loaders = {loader for _, _, loader in ALLOWED_TYPES} | {"ObjectNode", "ConstructorFromReduceNode"}
    passed = []
    for name in sorted(reachable - allowed):
        module, _, cls = name.rpartition(".")
        passed += [name for loader in loaders if not refused_types({(module, cls, loader)})]
    assert passed == []


def _rewritten(source: Path, target: Path, change: Callable[[str, np.ndarray], np.ndarray | None]) -> Path:
    """Copy a model file, passing each array through `change` (None: keep it)."""
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename.endswith(".npy"):
                array = np.load(io.BytesIO(data), allow_pickle=False)
                changed = change(item.filename, array)
                if changed is not None:
                    out = io.BytesIO()
                    np.save(out, changed, allow_pickle=False)
                    data = out.getvalue()
            zout.writestr(item, data)
    return target


def _tree_nodes(field: str, value: int, at: int = 0) -> Callable[[str, np.ndarray], np.ndarray | None]:
    def change(_name: str, array: np.ndarray) -> np.ndarray | None:
        if array.dtype.names is None or field not in array.dtype.names:
            return None
        array = array.copy()
        array[field][at] = value
        return array

    return change


@pytest.fixture(scope="module")
def every_kind(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("kinds")
    return {name: save_model(_model(name), folder / f"{name}.skops") for name in ("dt", "svm", "rndf")}


def test_hostile_arrays_are_refused_in_one_line_in_a_child_that_survives(every_kind, tmp_path: Path) -> None:
    """Each case crashed or hung scikit-learn's compiled code: now each is one line, run in a child."""

    def svc_counts(_name: str, array: np.ndarray) -> np.ndarray | None:
        return array + np.int32(5) if array.dtype == np.int32 and array.shape == (4,) else None

    cases = {
        "child-out-of-range": _rewritten(
            every_kind["dt"], tmp_path / "a.skops", _tree_nodes("left_child", 10**6)
        ),
        "own-child": _rewritten(every_kind["dt"], tmp_path / "b.skops", _tree_nodes("right_child", 0)),
        "feature-out-of-range": _rewritten(
            every_kind["rndf"], tmp_path / "c.skops", _tree_nodes("feature", 999)
        ),
        "svc-support-counts": _rewritten(every_kind["svm"], tmp_path / "d.skops", svc_counts),
    }
    counts, outcomes = run_cases(list(cases.values()), timeout=60)
    assert counts == {"refused": len(cases)}, outcomes
    said = {name: outcomes[str(path)] for name, path in cases.items()}
    assert "outside its" in said["child-out-of-range"]
    assert "node twice" in said["own-child"] or "outside its" in said["own-child"]
    assert "feature it does not have" in said["feature-out-of-range"]
    assert "do not add up" in said["svc-support-counts"]


def test_a_schema_of_nested_brackets_is_refused_without_recursing(genuine: Path, tmp_path: Path) -> None:
    nested = tmp_path / "nested.skops"
    with zipfile.ZipFile(genuine) as zin, zipfile.ZipFile(nested, "w") as zout:
        for item in zin.infolist():
            data = b"[" * 263 + b"]" * 264 if item.filename == "schema.json" else zin.read(item)
            zout.writestr(item.filename, data)
    with pytest.raises(OptionsError, match="nests deeper than"):
        load_model(nested)


def test_a_small_file_that_unpacks_to_a_large_schema_is_refused_before_parsing(
    genuine: Path, tmp_path: Path
) -> None:
    """61 KB that inflate to 64 MB of JSON peaked at 1.9 GB: the ratio is checked before a byte is parsed."""
    bomb = tmp_path / "schema-bomb.skops"
    with zipfile.ZipFile(genuine) as zin, zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = b"[" + b"0," * (32 << 20) + b"0]" if item.filename == "schema.json" else zin.read(item)
            zout.writestr(item.filename, data)
    assert bomb.stat().st_size < 1 << 20
    with pytest.raises(OptionsError, match="unpacks to"):
        load_model(bomb)


def test_the_file_is_read_once_so_a_swap_after_the_check_loads_nothing_else(
    genuine: Path, tmp_path: Path, monkeypatch
):
    """What is checked is what is loaded: a file replaced between the check and the load changes nothing."""
    from ftlog.analysis import modelfile

    victim = tmp_path / "swapped.skops"
    victim.write_bytes(genuine.read_bytes())
    marker = tmp_path / "ran"
    node = {"__class__": "Popen", "__module__": _popen_module(), "__loader__": "ConstructorFromReduceNode",
            "content": _strings("touch", str(marker)), "__id__": 9_997}  # fmt: skip
    evil = _with_node(genuine, tmp_path / "evil.skops", node).read_bytes()
    checked = modelfile.schema_types

    def check_then_swap(path: Path, data: bytes | None = None) -> set[tuple[str, str, str]]:
        found = checked(path, data)
        victim.write_bytes(evil)  # the attacker's moment
        return found

    monkeypatch.setattr(modelfile, "schema_types", check_then_swap)
    model = load_model(victim)
    assert model.classes == sorted(LABELS)
    assert not marker.exists()

"""Model files from strangers: only the types ftlog's own pipelines hold are ever constructed."""

from __future__ import annotations

import importlib
import json
import pkgutil
import subprocess
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest

from ftlog.classify import MODELS, Model, load_model, pipeline, save_model
from ftlog.errors import OptionsError
from ftlog.features import FeatureParams
from ftlog.modelfile import ALLOWED_TYPES, refused_types, schema_types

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

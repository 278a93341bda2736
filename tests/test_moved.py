"""Module paths of earlier releases: each still imports (the same module), with a DeprecationWarning."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest

from ftlog import moved
from ftlog.analysis.classify import Model, load_model, pipeline, save_model
from ftlog.analysis.features import FeatureParams

from .conftest import ROOT


def test_every_old_path_is_gone_and_its_new_place_exists() -> None:
    for old, new in {**moved.MOVED, **moved.BECAME_PACKAGE}.items():
        assert not (ROOT / Path(*old.split("."))).with_suffix(".py").exists(), old
        assert (ROOT / Path(*new.split("."))).with_suffix(".py").is_file(), new


@pytest.mark.slow  # a new process imports every old path: ~3 s
def test_every_old_path_imports_its_new_module_with_a_warning() -> None:
    script = """if True:
        import importlib, json, sys, warnings
        import ftlog.moved as moved
        out = {}
        for old, new in moved.MOVED.items():
            with warnings.catch_warnings(record=True) as said:
                warnings.simplefilter("always")
                module = importlib.import_module(old)
            out[old] = [str(w.message) for w in said], module is importlib.import_module(new)
        print(json.dumps(out))
    """
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True,
                          cwd=ROOT)  # fmt: skip
    found = json.loads(done.stdout)
    assert sorted(found) == sorted(moved.MOVED)
    for old, (said, same) in found.items():
        assert said == [f"{old} is now {moved.MOVED[old]}: the old name goes in the next release"], old
        assert same, old


def test_a_package_answers_its_old_modules_names_and_imports_its_submodules() -> None:
    import ftlog.batch
    import ftlog.batch.conversion

    moved = r"ftlog\.batch\.convert is now ftlog\.batch\.conversion\.convert"
    with pytest.warns(DeprecationWarning, match=moved):
        from ftlog.batch import convert
    assert convert is ftlog.batch.conversion.convert
    from ftlog.batch import cluster

    assert cluster.__name__ == "ftlog.batch.cluster"
    with pytest.raises(ImportError, match="nothing_here"):
        from ftlog.inputs import nothing_here  # noqa: F401


def test_a_model_file_that_names_the_old_scaling_module_loads(tmp_path: Path) -> None:
    sys.modules.pop("ftlog.scaling", None)  # as in a new process
    params = FeatureParams(d=10, l=20, u=119)
    x = np.random.default_rng(0).normal(size=(32, 4 * params.frames))
    y = np.array(["move down", "move left", "move right", "move up"] * 8)
    model = Model(task="t1", model="mlp", params=params, pipeline=pipeline("mlp", params).fit(x, y),
                  classes=sorted(set(y.tolist())), trained_on=len(y), rate=100.0,
                  ftlog_version="0.1.0")  # fmt: skip
    new = save_model(model, tmp_path / "new.skops")
    old = tmp_path / "old.skops"
    with zipfile.ZipFile(new) as zin, zipfile.ZipFile(old, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "schema.json":
                assert b'"ftlog.analysis.scaling"' in data
                data = data.replace(b'"ftlog.analysis.scaling"', b'"ftlog.scaling"')  # as 0.1 wrote it
            zout.writestr(item, data)
    assert "ftlog.scaling" in json.dumps(json.loads(zipfile.ZipFile(old).read("schema.json")))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a file is data: its old names say nothing to the user
        back = load_model(old)
    np.testing.assert_array_equal(back.pipeline.predict(x), model.pipeline.predict(x))

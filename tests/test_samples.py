"""The bundled samples are what samples/make_samples.py writes: CSVs byte for byte, bags by content."""

import importlib.util

import numpy as np

from ftlog.converters import read

from .conftest import SAMPLES


def _module():
    spec = importlib.util.spec_from_file_location("make_samples", SAMPLES / "make_samples.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_csv_samples_are_reproducible(tmp_path):
    module = _module()
    module.write_paper(tmp_path / "paper")
    module.write_rostopic(tmp_path / "rostopic")
    module.write_plotjuggler(tmp_path / "plotjuggler")
    made = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    shipped = sorted(
        p.relative_to(SAMPLES)
        for p in SAMPLES.rglob("*")
        if p.is_file() and p.parent != SAMPLES and p.relative_to(SAMPLES).parts[0] != "sim"
    )
    assert made == shipped
    for rel in made:
        assert (tmp_path / rel).read_bytes() == (SAMPLES / rel).read_bytes(), rel


def test_simulated_samples_are_reproducible(tmp_path):
    """MuJoCo's numbers may move in the last bits between versions: compare what the bags hold."""
    _module().write_simulated(tmp_path)
    made = sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith("."))
    assert made == sorted(p.name for p in (SAMPLES / "sim").iterdir())
    for name in (n for n in made if not n.endswith(".json")):
        (ours,) = read(tmp_path / name)
        (shipped,) = read(SAMPLES / "sim" / name)
        assert len(ours) == len(shipped)
        # Contact is chaotic in the last bits: compare the steady push, not sample by sample.
        steady = slice(len(ours) // 2, None)
        assert np.allclose(ours.wrench[steady].mean(axis=0), shipped.wrench[steady].mean(axis=0), atol=0.05)
        sidecar = (SAMPLES / "sim" / name / "meta.json") if (SAMPLES / "sim" / name).is_dir() else None
        sidecar = sidecar or SAMPLES / "sim" / (name + ".json")
        assert sidecar.read_text() == (tmp_path / sidecar.relative_to(SAMPLES / "sim")).read_text()

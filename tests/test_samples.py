"""The bundled samples are what samples/make_samples.py writes, byte for byte."""

import importlib.util

from .conftest import SAMPLES


def test_samples_are_reproducible(tmp_path):
    spec = importlib.util.spec_from_file_location("make_samples", SAMPLES / "make_samples.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.write_paper(tmp_path / "paper")
    module.write_rostopic(tmp_path / "rostopic")
    module.write_plotjuggler(tmp_path / "plotjuggler")
    made = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    shipped = sorted(
        p.relative_to(SAMPLES) for p in SAMPLES.rglob("*") if p.is_file() and p.parent != SAMPLES
    )
    assert made == shipped
    for rel in made:
        assert (tmp_path / rel).read_bytes() == (SAMPLES / rel).read_bytes(), rel

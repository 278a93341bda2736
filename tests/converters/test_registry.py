"""The converter registry: third-party formats through the ftlog.converters entry points."""

import sys
import textwrap

import pytest

from ftlog.converters import ENTRY_POINT_GROUP, registry


@pytest.fixture
def plugin(tmp_path, monkeypatch):
    """A third-party package with a converter, installed as a dist-info on sys.path."""
    (tmp_path / "ftlog_fake.py").write_text(
        textwrap.dedent(
            """
            import numpy as np
            from ftlog import Trial, TrialMeta

            class FakeConverter:
                name = "fake"
                suffixes = (".fake",)

                def probe(self, path):
                    return path.suffix == ".fake"

                def read(self, path, *, gain=1.0):
                    n = int(path.read_text())
                    cols = {"t": np.arange(n) / 10.0}
                    cols.update({k: np.full(n, gain) for k in ("Fx", "Fy", "Fz", "Mx", "My", "Mz")})
                    yield Trial(cols, TrialMeta(id=path.stem))

            converter = FakeConverter()
            """
        )
    )
    dist = tmp_path / "ftlog_fake-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: ftlog-fake\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text(f"[{ENTRY_POINT_GROUP}]\nfake = ftlog_fake:converter\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    registry.converters.cache_clear()
    yield tmp_path
    registry.converters.cache_clear()
    sys.modules.pop("ftlog_fake", None)


def test_entry_point_converter_is_used(plugin, cli):
    (plugin / "run.fake").write_text("7")
    assert "fake" in registry.converters()
    assert registry.detect(plugin / "run.fake").name == "fake"
    (trial,) = registry.read(plugin / "run.fake", gain=2.0)
    assert len(trial) == 7
    assert trial["Fx"][0] == 2.0
    run = cli("convert", plugin / "run.fake", "-o", plugin / "ds")
    assert run.code == 0, run.err
    run = cli("convert", plugin / "run.fake", "-o", plugin / "ds", "--rate", "5")
    assert run.code == 1
    assert "--rate does not apply to fake input" in run.err


def test_builtins_are_registered():
    assert set(registry.converters()) >= {"csv", "parquet"}


def test_every_converter_keyword_is_declared_once():
    from ftlog.converters import converters
    from ftlog.converters.options import CONVERTER_KEYWORDS, FLAGS

    taken: set[str] = set()
    from ftlog.converters.registry import _keywords

    for converter in converters().values():
        keywords = _keywords(converter)
        assert keywords <= set(CONVERTER_KEYWORDS), (converter.name, keywords - set(CONVERTER_KEYWORDS))
        taken |= keywords
    assert set(CONVERTER_KEYWORDS) == taken  # no declared option that no converter takes
    assert all(FLAGS[k].startswith("--") for k in CONVERTER_KEYWORDS)

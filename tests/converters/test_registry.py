"""The converter registry: third-party formats through the ftlog.converters entry points."""

import sys
import textwrap

import pytest

from ftlog.converters import ENTRY_POINT_GROUP, registry
from ftlog.errors import OptionsError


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


def test_every_option_a_converter_accepts_is_a_field_of_read_options():
    from ftlog.converters import converters
    from ftlog.converters.options import CONVERTER_KEYWORDS, FLAGS
    from ftlog.converters.registry import accepts

    taken: set[str] = set()
    for converter in converters().values():
        accepted = accepts(converter)
        assert isinstance(converter.accepts, frozenset), converter.name  # the built-ins declare theirs
        assert accepted <= CONVERTER_KEYWORDS, (converter.name, accepted - CONVERTER_KEYWORDS)
        taken |= accepted
    assert taken == CONVERTER_KEYWORDS  # no declared option that no converter takes
    assert all(FLAGS[k].startswith("--") for k in CONVERTER_KEYWORDS)


def test_a_converter_sees_only_the_options_it_accepts(tmp_path):
    from ftlog.converters.options import ReadOptions

    options = ReadOptions(rate=100.0, split_gap=1.0, reorder=True, hole_pose=(0.0, 0.0, 0.0, 0.0))
    seen = options.only(frozenset({"rate"}))
    assert (seen.rate, seen.split_gap, seen.reorder) == (100.0, None, False)
    assert seen.hole_pose == options.hole_pose  # the input layer's own, not a converter's
    assert options.given() == {"rate": 100.0, "split_gap": 1.0, "reorder": True}
    path = tmp_path / "t.csv"
    path.write_text("t,Fx,Fy,Fz,Mx,My,Mz\n" + "".join(f"{i / 100},1,2,3,4,5,{i}\n" for i in range(20)))
    with pytest.raises(OptionsError, match=r"--split-gap does not apply to csv input .*: --split-gap applies "
                                           r"to bags and MCAP, echo dumps"):  # fmt: skip
        list(registry.read(path, options=ReadOptions(split_gap=1.0)))
    (trial,) = registry.read(path, options=ReadOptions(rate=100.0))
    assert len(trial) == 20
    with pytest.raises(OptionsError, match="unknown reader option split_gapp"):
        ReadOptions.of({"split_gapp": 1.0})

"""A seeded slice of the fuzz harness (benchmarks/fuzz.py): no bug, no hang, no silent loss in any reader."""

from __future__ import annotations

import sys

import pytest

from ..conftest import ROOT

sys.path.insert(0, str(ROOT / "benchmarks"))
import fuzz

CASES = 25  # per reader here; `python benchmarks/fuzz.py` runs 1000


EDIT_LOOP = ("ros1", "csv")  # the others' slices run in `make test` (marked slow): ~1.5 s each


@pytest.mark.parametrize(
    "reader", [r if r in EDIT_LOOP else pytest.param(r, marks=pytest.mark.slow) for r in fuzz.READERS]
)
def test_a_seeded_slice_of_mutations(reader: str) -> None:
    counts = fuzz.fuzz(reader, CASES, seed=7)
    assert sum(counts.values()) == CASES
    assert counts["other exception"] == 0, counts
    assert counts["hang or out of memory"] == 0, counts
    if reader in fuzz.FRAMED:
        assert counts["silent loss"] == 0, counts
    if reader in ("mcap", "mcap-zstd"):  # chunks with CRCs, indexes cross-checked: nothing changes unseen
        assert counts["changed values"] == 0, counts
    assert counts["clean error"] > 0  # the mutations did damage something


@pytest.mark.slow  # eight models trained, 200 mutations each loaded and used in a child: ~20 s
def test_model_file_mutations_never_crash_hang_or_raise_a_traceback(tmp_path) -> None:
    import fuzz_models

    counts, outcomes = fuzz_models.fuzz_models(200, seed=1, folder=tmp_path)
    assert sum(counts.values()) == 200
    bad = {path: said for path, said in outcomes.items() if not said.startswith(("ok", "refused"))}
    assert bad == {}
    assert counts["refused"] > 50  # the mutations did damage something


@pytest.mark.parametrize("reader", ["dataset", pytest.param("ros2-sqlite3", marks=pytest.mark.slow)])
def test_the_same_seed_gives_the_same_figures(reader: str) -> None:
    """The README's table is what the script prints: a seed means the same counts every run."""
    assert fuzz.fuzz(reader, 12, seed=3) == fuzz.fuzz(reader, 12, seed=3)

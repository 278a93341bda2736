"""A dataset opened the one way, at a folder or a URL."""

from __future__ import annotations

from pathlib import Path

import pytest

from ftlog.errors import OptionsError
from ftlog.sim.synthetic import make_trial
from ftlog.store.dataset import Dataset
from ftlog.store.location import open_dataset
from ftlog.store.remote import RemoteDataset


def test_a_folder_is_opened_made_or_refused(tmp_path: Path) -> None:
    with pytest.raises(OptionsError, match="is not an ftlog dataset"):
        open_dataset(tmp_path / "none")
    assert not (tmp_path / "none").exists()  # refusing wrote nothing
    made = open_dataset(tmp_path / "ds", create=True)
    assert isinstance(made, Dataset)
    made.write([make_trial(shape_sides=4, seed=1)])
    again = open_dataset(tmp_path / "ds")
    assert [r["id"] for r in again.index().to_pylist()] == [r["id"] for r in made.index().to_pylist()]


def test_a_url_is_a_remote_dataset() -> None:
    opened = open_dataset("memory://bucket/ds", create=True)
    assert isinstance(opened, RemoteDataset)
    with pytest.raises(OptionsError, match="is not an ftlog dataset"):
        open_dataset("memory://bucket/nothing-here")

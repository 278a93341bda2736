"""Where a dataset is: a folder on this machine or a URL on object storage, opened the one way."""

from __future__ import annotations

from pathlib import Path

from ftlog.errors import OptionsError
from ftlog.store.dataset import Dataset
from ftlog.store.remote import RemoteDataset, is_url


def open_dataset(
    location: Path | str, *, create: bool = False, check: bool = True
) -> Dataset | RemoteDataset:
    """Return the dataset at a folder or URL: made when `create`, else refused when none is there.

    `check=False` skips the look for its index (a worker given the dataset its caller checked).
    """
    if is_url(location):
        remote = RemoteDataset(str(location))
        if check and not create and not RemoteDataset.is_dataset(str(location)):
            raise OptionsError(f"{location} is not an ftlog dataset (convert the recordings first)")
        return remote
    if create:
        return Dataset.create(Path(location))
    if check and not Dataset.is_dataset(location):
        raise OptionsError(f"{location} is not an ftlog dataset (convert the recordings first)")
    return Dataset(Path(location))


__all__ = ["open_dataset"]

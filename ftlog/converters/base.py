"""The converter interface: `probe(path) -> bool` and `read(path, **options) -> Iterator[Trial]`."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Protocol, runtime_checkable

from ftlog.core.schema import Trial


@runtime_checkable
class Converter(Protocol):
    """One input format.

    `name` is what `--format` takes; `suffixes` are the file endings it claims (lower case, with
    the dot; a folder format is found by probing the folder). `probe` looks at the path
    (suffix and content) and says whether it is this format; it must be cheap and never raise.
    `read` yields the trials in the file; it takes its options as keyword arguments and raises
    an `FtlogError` subclass (usually `FormatError`) on bad input.
    """

    name: str
    suffixes: tuple[str, ...]

    @property
    def read(self) -> Callable[..., Iterator[Trial]]:
        """`read(path, *, option=..., ...)`: each converter names the options it takes."""
        ...

    def probe(self, path: Path) -> bool:
        """Return True when `path` looks like this format."""
        ...

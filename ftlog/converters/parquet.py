"""Trial Parquet files of ftlog itself, so that datasets can be merged, re-read and described."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from ftlog.converters.options import ReadOptions
from ftlog.core.schema import Trial
from ftlog.errors import FtlogError
from ftlog.store.trialfile import INDEX, read_meta, read_trial


class ParquetConverter:
    """One trial per Parquet file, with ftlog metadata in its footer."""

    name: str = "parquet"
    suffixes: tuple[str, ...] = (".parquet",)
    accepts: frozenset[str] = frozenset()

    def probe(self, path: Path) -> bool:
        """Return True for a Parquet file that carries ftlog trial metadata."""
        if not path.is_file() or path.name == INDEX or path.suffix.lower() != ".parquet":
            return False
        try:
            read_meta(path)
        except FtlogError:
            return False
        return True

    def read(self, path: Path, options: ReadOptions) -> Iterator[Trial]:  # noqa: ARG002 - it takes none
        """Yield the trial stored in the file."""
        yield read_trial(path)


converter = ParquetConverter()

"""The registry of converters: the built-in ones plus those of the `ftlog.converters` entry points."""

from __future__ import annotations

import inspect
from collections.abc import Iterator
from functools import cache
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

from ftlog.converters.options import FLAGS
from ftlog.core.schema import Trial
from ftlog.errors import FormatError, OptionsError

from .base import Converter

ENTRY_POINT_GROUP = "ftlog.converters"


def _builtin() -> list[Converter]:
    from ftlog.converters.bags.reader import mcap_converter, rosbag1_converter, rosbag2_converter  # noqa: PLC0415
    from ftlog.converters.csv.reader import converter as csv_converter  # noqa: PLC0415 - import cycles stay out

    from .echo import converter as echo_converter  # noqa: PLC0415
    from .parquet import converter as parquet_converter  # noqa: PLC0415

    # The echo dumps before CSV: both claim .txt, and a dump is the stricter probe.
    return [
        echo_converter,
        csv_converter,
        parquet_converter,
        rosbag1_converter,
        rosbag2_converter,
        mcap_converter,
    ]


@cache
def converters() -> dict[str, Converter]:
    """Return every known converter by name: built-ins first, then entry points."""
    found: dict[str, Converter] = {c.name: c for c in _builtin()}
    for point in entry_points(group=ENTRY_POINT_GROUP):
        if point.name in found:
            continue
        loaded = point.load()
        candidate = loaded() if inspect.isclass(loaded) else loaded
        if not isinstance(candidate, Converter):
            msg = f"entry point {point.value!r} is not an ftlog converter (needs name, probe, read)"
            raise FormatError(msg)
        found[candidate.name] = candidate
    return found


def get(name: str) -> Converter:
    """Return the converter called `name`."""
    known = converters()
    if name not in known:
        raise OptionsError(f"unknown format {name!r}; known: {', '.join(sorted(known))}")
    return known[name]


def detect(path: Path) -> Converter:
    """Return the converter for `path`: by content and suffix, suffix matches tried first."""
    if path.is_file() and path.stat().st_size == 0:
        raise FormatError(f"{path}: the file is empty (0 bytes)")
    candidates = list(converters().values())
    suffix = path.suffix.lower()
    candidates.sort(key=lambda c: suffix not in c.suffixes)
    for candidate in candidates:
        if candidate.probe(path):
            return candidate
    names = ", ".join(sorted(c.name for c in candidates))
    raise FormatError(f"{path}: not a format ftlog reads (tried {names}); pass --format NAME to force one")


def recognized(path: Path) -> bool:
    """Return True when some converter's probe recognizes `path`."""
    return any(c.probe(path) for c in converters().values())


def claims(path: Path) -> bool:
    """Return True when some converter claims the suffix of `path` (for walking folders)."""
    suffix = path.suffix.lower()
    return any(suffix in c.suffixes for c in converters().values())


def read(path: Path, format: str | None = None, **options: Any) -> Iterator[Trial]:  # noqa: A002, ANN401
    """Yield the trials of `path` through its converter, refusing options it does not take."""
    converter = get(format) if format else detect(path)
    accepted = _keywords(converter)
    given = {k: v for k, v in options.items() if v is not None}
    refused = sorted(k for k in given if k not in accepted)
    if refused:
        flags = ", ".join(FLAGS.get(k, k) for k in refused)
        raise OptionsError(f"{flags} does not apply to {converter.name} input ({path})")
    return converter.read(path, **given)


def _keywords(converter: Converter) -> set[str]:
    """Return the keyword-only options `read` takes."""
    params = inspect.signature(converter.read).parameters.values()
    return {p.name for p in params if p.kind is inspect.Parameter.KEYWORD_ONLY}

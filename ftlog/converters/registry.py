"""The registry of converters: the built-in ones plus those of the `ftlog.converters` entry points."""

from __future__ import annotations

import inspect
from collections.abc import Iterator
from functools import cache
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

from ftlog.converters.options import CONVERTER_KEYWORDS, FLAGS, META_OPTIONS, READER_OPTIONS, ReadOptions
from ftlog.core.parts import Parts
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


def read(
    path: Path,
    format: str | None = None,  # noqa: A002 - the --format option
    options: ReadOptions | None = None,
    **keywords: Any,  # noqa: ANN401 - a plugin's own options (and ReadOptions fields, as keywords)
) -> Iterator[Trial]:
    """Yield the trials of `path` through its converter, refusing options it does not take.

    A converter that declares `accepts` is given the options whole (`read(path, options)`), as
    it sees them: the fields it does not accept unset. One without (a plugin's) takes keywords.
    """
    converter, options, given = _checked(path, format, options, keywords)
    if isinstance(getattr(converter, "accepts", None), frozenset):
        return converter.read(path, options)
    return converter.read(path, **given)


def read_parts(
    path: Path,
    format: str | None = None,  # noqa: A002 - the --format option
    options: ReadOptions | None = None,
) -> Iterator[Trial | Parts]:
    """Yield the trials of `path` as `read` does, a long one as `Parts` where its converter reads in parts."""
    converter, options, _ = _checked(path, format, options, {})
    reader = getattr(converter, "read_parts", None)
    if callable(reader):
        return reader(path, options)  # type: ignore[no-any-return]
    return read(path, format, options)


def _checked(
    path: Path,
    format: str | None,  # noqa: A002 - the --format option
    options: ReadOptions | None,
    keywords: dict[str, Any],
) -> tuple[Converter, ReadOptions, dict[str, Any]]:
    """Return the converter of `path`, the options it sees, and the keywords of one without `accepts`."""
    converter = get(format) if format else detect(path)
    ours = {k: v for k, v in keywords.items() if k in CONVERTER_KEYWORDS}
    options = (options or ReadOptions()).but(**ours) if ours else options or ReadOptions()
    given = {**options.given(), **{k: v for k, v in keywords.items() if k not in ours and v is not None}}
    accepted = accepts(converter)
    refused = sorted(k for k in given if k not in accepted)
    if refused:
        flags = ", ".join(FLAGS.get(k, k) for k in refused)
        where = "; ".join(f"{FLAGS[k]} applies to {applies_to()[k]}" for k in refused if k in FLAGS)
        said = f"{flags} does not apply to {converter.name} input ({path})"
        raise OptionsError(said + (f": {where}" if where else ""))
    if isinstance(getattr(converter, "accepts", None), frozenset):
        options = options.only(accepted)
    return converter, options, given


def accepts(converter: Converter) -> frozenset[str]:
    """Return the options a converter takes: its `accepts`, or (a plugin's) the keywords its `read` names."""
    declared = getattr(converter, "accepts", None)
    if isinstance(declared, frozenset):
        return declared
    params = inspect.signature(converter.read).parameters.values()
    return frozenset(p.name for p in params if p.kind is inspect.Parameter.KEYWORD_ONLY)


# The built-in converters by the family the docs name them with.
FAMILIES = {"csv": "CSV", "rosbag1": "bags and MCAP", "rosbag2": "bags and MCAP", "mcap": "bags and MCAP",
            "rostopic-echo": "echo dumps", "parquet": "datasets"}  # fmt: skip


@cache
def applies_to() -> dict[str, str]:
    """Return where each reader option applies, by keyword, from what the built-in converters accept."""
    found: dict[str, str] = {}
    for option in READER_OPTIONS:
        if option in META_OPTIONS:
            found[option.keyword] = "metadata"
        elif not option.converter:
            found[option.keyword] = "any input"
        else:
            takers = {FAMILIES[c.name] for c in _builtin() if option.keyword in accepts(c)}
            found[option.keyword] = ", ".join(f for f in dict.fromkeys(FAMILIES.values()) if f in takers)
    return found

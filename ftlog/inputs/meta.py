"""Trial metadata from the user: `--meta key=value`, sidecar JSON/YAML files, and file-name patterns."""

from __future__ import annotations

import copy
import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ftlog.core.schema import Offset, TrialMeta
from ftlog.core.units import parse_quantity, parse_unit_map
from ftlog.errors import FormatError, OptionsError, SchemaError

SIDECAR_SUFFIXES = (".json", ".yaml", ".yml")
# Metadata keys and the quantity of their value (None: not a physical quantity).
LENGTHS = {"offset_x", "offset_y", "clearance"}
ANGLES = {"offset_angle"}
KNOWN = {"id", "shape_sides", "sensor_frame", "sample_rate", *LENGTHS, *ANGLES}
_FIELD = re.compile(r"\{(\w+)(?::([^}]*))?\}")
# The note on a trial whose own metadata the user's replaced (a known field that had another value).
REPLACED = "WARNING: the metadata given (--meta, a sidecar, --name-pattern) replaced the trial's own"


@dataclass(frozen=True)
class MetaSpec:
    """Where a conversion takes metadata from, applied in order: file name, sidecar, options."""

    values: Mapping[str, str] = field(default_factory=dict)
    sidecar: Path | None = None
    name_pattern: str | None = None

    @property
    def given(self) -> bool:
        """Return True when the user gave metadata (values, a sidecar file or a name pattern)."""
        return bool(self.values or self.sidecar or self.name_pattern)

    def fields_for(self, path: Path, *, discover: bool = True) -> dict[str, Any]:
        """Return the metadata fields for the input at `path`, later sources winning.

        With `discover` a sidecar beside the input (NAME.json/.yaml) is used when none was given.
        """
        merged: dict[str, Any] = {}
        if self.name_pattern:
            merged.update(fields_from_name(path, self.name_pattern))
        sidecar = self.sidecar or (find_sidecar(path) if discover else None)
        if sidecar is not None:
            merged.update(read_sidecar(sidecar))
        merged.update(parse_values(self.values))
        return merged


def parse_values(values: Mapping[str, Any]) -> dict[str, Any]:
    """Turn raw key/values (strings from the command line, or sidecar data) into typed fields."""
    out: dict[str, Any] = {}
    for key, raw in values.items():
        out[key] = _typed(key, raw)
        try:
            json.dumps(out[key], allow_nan=False)
        except (TypeError, ValueError):
            raise OptionsError(
                f"metadata {key}={raw!r}: not a value a dataset can store (NaN, infinity or an object)"
            ) from None
    return out


def _typed(key: str, raw: Any) -> Any:  # noqa: ANN401 - metadata values are free-form
    try:
        if key == "shape_sides":
            return int(str(raw))
        if key in LENGTHS:
            return parse_quantity(str(raw), "length") if isinstance(raw, str) else float(raw)
        if key in ANGLES:
            return parse_quantity(str(raw), "angle") if isinstance(raw, str) else float(raw)
        if key == "sample_rate":
            return float(str(raw).lower().removesuffix("hz"))
    except (ValueError, SchemaError) as exc:
        raise OptionsError(f"metadata {key}={raw!r}: {exc}") from exc
    if key == "units":
        return raw
    if isinstance(raw, str) and key not in ("id", "sensor_frame"):
        try:
            return json.loads(raw)
        except ValueError:
            return raw
    return raw


def unit_map(values: Mapping[str, Any]) -> dict[str, str]:
    """Check a sidecar's `units` mapping ({'length': 'mm', …}) like --units does."""
    try:
        return parse_unit_map(",".join(f"{k}={v}" for k, v in values.items()))
    except SchemaError as exc:
        raise FormatError(f"sidecar units: {exc}") from exc


def sidecar_candidates(path: Path, *, folder: bool) -> list[Path]:
    """Return where an input's sidecar may be, first first: 'trial.csv.json', 'trial.json', …."""
    if folder:
        return [path / f"meta{s}" for s in SIDECAR_SUFFIXES]
    candidates = [path.with_name(path.name + s) for s in SIDECAR_SUFFIXES]
    return candidates + [path.with_suffix(s) for s in SIDECAR_SUFFIXES if path.suffix != s]


def find_sidecar(path: Path) -> Path | None:
    """Return the sidecar beside an input: 'trial.csv.json', 'trial.json', 'trial.yaml', …."""
    return next((c for c in sidecar_candidates(path, folder=path.is_dir()) if c.is_file()), None)


def read_sidecar(path: Path) -> dict[str, Any]:
    """Read a sidecar JSON or YAML mapping into typed metadata fields."""
    try:
        text = path.read_text(encoding="utf-8")
        data = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
    except (OSError, ValueError, yaml.YAMLError) as exc:
        raise FormatError(f"{path}: unreadable sidecar metadata ({exc})") from exc
    if not isinstance(data, dict):
        raise FormatError(f"{path}: sidecar metadata must be a mapping of keys to values")
    flat = dict(data)
    offset = flat.pop("offset", None)
    if isinstance(offset, dict):
        for axis in ("x", "y", "angle"):
            if axis in offset:
                flat[f"offset_{axis}"] = offset[axis]
    return parse_values(flat)


def fields_from_name(path: Path, pattern: str) -> dict[str, Any]:
    """Read fields from a file name: '{shape_sides}gon_x{offset_x:mm}' matches '4gon_x1.5'."""
    regex, units = "", {}
    last = 0
    for match in _FIELD.finditer(pattern):
        regex += re.escape(pattern[last : match.start()])
        regex += f"(?P<{match.group(1)}>.+?)"
        if match.group(2):
            units[match.group(1)] = match.group(2)
        last = match.end()
    regex += re.escape(pattern[last:])
    name = path.name if path.is_dir() else path.stem
    found = re.fullmatch(regex, name)
    if found is None:
        raise FormatError(f"{path}: file name {name!r} does not match --name-pattern {pattern!r}")
    raw = {k: v + units.get(k, "") for k, v in found.groupdict().items()}
    return parse_values(raw)


def _replaced(meta: TrialMeta, changes: Mapping[str, Any]) -> str:
    """Return what `changes` replaces of the trial's own known values ('shape_sides 4 -> 5'), or ''."""
    said = []
    for key in ("shape_sides", "sensor_frame", "sample_rate", "clearance"):
        old = getattr(meta, key)
        if key in changes and old is not None and not _same(old, changes[key]):
            said.append(f"{key} {old} -> {changes[key]}")
    if meta.offset is not None and "offset" in changes:
        for key in ("x", "y", "angle"):
            old, new = getattr(meta.offset, key), getattr(changes["offset"], key)
            if not _same(old, new):
                said.append(f"offset_{key} {old:.6g} -> {new:.6g}")
    return ", ".join(said)


def _same(a: Any, b: Any) -> bool:  # noqa: ANN401 - metadata values are free-form
    if isinstance(a, int | float) and isinstance(b, int | float):
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
    return bool(a == b)


def apply(meta: TrialMeta, fields: Mapping[str, Any]) -> TrialMeta:
    """Return `meta` with user fields applied: known keys to their place, labels, the rest to user.

    A known field that had another value of the trial's own is replaced, with a WARNING note.
    """
    if not fields:
        return meta
    changes: dict[str, Any] = {}
    offset = meta.offset or Offset()
    offset_given = {
        k[len("offset_") :]: float(v)
        for k, v in fields.items()
        if k in ("offset_x", "offset_y", "offset_angle")
    }
    if offset_given:
        changes["offset"] = Offset(**{**offset.__dict__, **offset_given})
    labels = dict(meta.labels)
    user = dict(meta.user)
    for key, value in fields.items():
        if key in ("offset_x", "offset_y", "offset_angle"):
            continue
        if key in ("id", "shape_sides", "sensor_frame", "sample_rate", "clearance"):
            changes[key] = value
        elif key == "labels" and isinstance(value, dict):
            labels.update(value)
        elif key.startswith("label."):
            labels[key[len("label.") :]] = value
        elif key == "user" and isinstance(value, dict):
            user.update(value)
        else:
            user[key] = value
    changes["labels"], changes["user"] = labels, user
    replaced = _replaced(meta, changes)
    if replaced:
        source = copy.deepcopy(meta.source)
        source.notes.append(f"{REPLACED}: {replaced}")
        changes["source"] = source
    try:
        return meta.replaced(**changes)
    except SchemaError as exc:
        raise OptionsError(f"metadata for {meta.id!r}: {exc}") from exc

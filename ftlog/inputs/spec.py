"""How to read inputs, as the input layer takes it: a forced format, converter options, metadata."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ftlog.converters.options import FIELD_OPTIONS, ReadOptions


@dataclass(frozen=True)
class ReadSpec:
    """How to read inputs: a forced format, the converter's options, the reader's and the metadata's."""

    format: str | None = None
    options: ReadOptions = field(default_factory=ReadOptions)  # passed whole to the converter
    meta: Any = None  # an ftlog.inputs.meta.MetaSpec (kept untyped here so that this module stays light)

    def __post_init__(self) -> None:
        object.__setattr__(self, "options", ReadOptions.of(self.options))  # keywords are taken too

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> ReadSpec:
        """Build a spec from parsed option values by keyword (missing and None values left out)."""
        from ftlog.inputs.meta import MetaSpec  # noqa: PLC0415

        options = ReadOptions.of({o.keyword: values.get(o.keyword) for o in FIELD_OPTIONS})
        meta = MetaSpec(values=values.get("meta") or {}, sidecar=values.get("sidecar"),
                        name_pattern=values.get("name_pattern"))  # fmt: skip
        return cls(format=values.get("format"), options=options, meta=meta)


__all__ = ["ReadSpec"]

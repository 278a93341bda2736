"""How to read inputs, as the input layer takes it: a forced format, converter options, metadata."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ftlog.converters.options import CONVERTER_KEYWORDS


@dataclass(frozen=True)
class ReadSpec:
    """How to read inputs: a forced format, the converter's options, the reader's and the metadata's."""

    format: str | None = None
    options: Mapping[str, Any] | None = None  # converter keywords (and hole_pose), None left out
    meta: Any = None  # an ftlog.inputs.meta.MetaSpec (kept untyped here so that this module stays light)

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> ReadSpec:
        """Build a spec from parsed option values by keyword (missing and None values left out)."""
        from ftlog.inputs.meta import MetaSpec  # noqa: PLC0415

        options = {k: values[k] for k in (*CONVERTER_KEYWORDS, "hole_pose") if values.get(k) is not None}
        meta = MetaSpec(values=values.get("meta") or {}, sidecar=values.get("sidecar"),
                        name_pattern=values.get("name_pattern"))  # fmt: skip
        return cls(format=values.get("format"), options=options, meta=meta)


__all__ = ["ReadSpec"]

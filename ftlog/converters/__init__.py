"""Input formats of ftlog: one module per format behind the `Converter` interface, and a registry.

Names are imported when first used, so that the light modules here (the reader options) load alone.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .base import Converter
    from .registry import ENTRY_POINT_GROUP, converters, detect, get, read

_REGISTRY = ("ENTRY_POINT_GROUP", "converters", "detect", "get", "read")


def __getattr__(name: str) -> Any:  # noqa: ANN401 - whatever the named module defines
    """Import the interface and the registry's names the first time one is asked for."""
    if name == "Converter" or name in _REGISTRY:
        return getattr(
            import_module("ftlog.converters.base" if name == "Converter" else "ftlog.converters.registry"),
            name,
        )
    msg = f"module 'ftlog.converters' has no attribute {name!r}"
    raise AttributeError(msg)


__all__ = ["ENTRY_POINT_GROUP", "Converter", "converters", "detect", "get", "read"]

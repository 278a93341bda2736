"""Input formats of ftlog: one module per format behind the `Converter` interface, and a registry."""

from .base import Converter
from .registry import ENTRY_POINT_GROUP, converters, detect, get, read

__all__ = ["ENTRY_POINT_GROUP", "Converter", "converters", "detect", "get", "read"]

"""MuJoCo simulation of the paper's protocol: synthetic trials with ground truth (loaded on first use)."""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ftlog.sim.protocol import Protocol, simulate
    from ftlog.sim.scene import SHAPES, SceneParams

_WHERE = {"Protocol": "ftlog.sim.protocol", "simulate": "ftlog.sim.protocol", "SHAPES": "ftlog.sim.scene",
          "SceneParams": "ftlog.sim.scene"}  # fmt: skip


def __getattr__(name: str) -> Any:  # noqa: ANN401 - whatever the named module defines
    """Import a public name from its module the first time it is asked for."""
    if name not in _WHERE:
        msg = f"module 'ftlog.sim' has no attribute {name!r}"
        raise AttributeError(msg)
    return getattr(import_module(_WHERE[name]), name)


__all__ = ["SHAPES", "Protocol", "SceneParams", "simulate"]

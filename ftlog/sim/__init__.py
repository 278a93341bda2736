"""MuJoCo simulation of the paper's protocol: synthetic trials with ground truth."""

from ftlog.sim.protocol import Protocol, simulate
from ftlog.sim.scene import SHAPES, SceneParams

__all__ = ["SHAPES", "Protocol", "SceneParams", "simulate"]

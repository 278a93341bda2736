"""The paper's Eq. 1 as a scikit-learn step: each channel divided by its largest |value| in training."""

from __future__ import annotations

from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin

Array = np.ndarray[Any, Any]


class ChannelMaxAbs(TransformerMixin, BaseEstimator):  # type: ignore[misc]
    """Divide each channel by its largest |value| in the training data (Eq. 1), all its frames alike.

    Fitted on the training split only (it is the first step of every pipeline), so no
    information from the test split leaks into the scaling.
    """

    def __init__(self, frames: int = 1) -> None:
        self.frames = frames

    def fit(self, x: Array, y: Any = None) -> ChannelMaxAbs:  # noqa: ANN401, ARG002 - sklearn's signature
        """Learn each channel's max |value|."""
        channels = np.abs(np.asarray(x)).reshape(len(x), -1, self.frames)
        scale = channels.max(axis=(0, 2))
        self.scale_ = np.where(scale > 0, scale, 1.0)
        return self

    def transform(self, x: Array) -> Array:
        """Scale the features."""
        data = np.asarray(x, dtype=np.float64).reshape(len(x), -1, self.frames)
        return (data / self.scale_[None, :, None]).reshape(len(x), -1)


__all__ = ["ChannelMaxAbs"]

"""Gathers of many small slices of one byte buffer with numpy: strided views, one copy."""

from __future__ import annotations

from typing import Any

import numpy as np

Array = np.ndarray[Any, Any]


def strided(buffer: Array, dtype: str | np.dtype[Any]) -> Array:
    """Return `buffer` seen as a value of `dtype` at every byte: view[i] reads buffer[i : i + size].

    Indexing this view copies whole values at once, about ten times faster than indexing the
    bytes with an (n, size) array of offsets.
    """
    kind = np.dtype(dtype)
    contiguous = np.ascontiguousarray(buffer, np.uint8)  # no copy for a message buffer
    count = max(0, len(contiguous) - kind.itemsize + 1)
    return np.ndarray((count,), kind, buffer=contiguous, offset=0, strides=(1,))


def gather(buffer: Array, starts: Array, lengths: Array) -> Array:
    """Return the bytes of the slices [start, start + length) of `buffer`, back to back."""
    if not len(starts):
        return np.zeros(0, np.uint8)
    if np.all(lengths == lengths[0]):
        size = int(lengths[0])
        steps = np.diff(starts)
        if len(steps) and np.all(steps == steps[0]) and steps[0] >= size:  # evenly spaced: a strided view
            view = np.lib.stride_tricks.as_strided(
                buffer[starts[0] :], shape=(len(starts), size), strides=(int(steps[0]), 1)
            )
            return view.ravel()
        if not size:
            return np.zeros(0, np.uint8)
        return strided(buffer, np.dtype((np.void, size)))[starts].view(np.uint8).ravel()
    begins = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    picked: Array = buffer[np.repeat(starts - begins, lengths) + np.arange(int(lengths.sum()))]
    return picked

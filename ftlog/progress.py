"""How far a long read has got: readers report the messages they read, the command line draws it.

The hook is set for conversions that run in this process (one input, or `-j 1`); in a process
pool each worker's input is counted when it ends instead.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

_hooks: list[Callable[[int], None]] = []


def report(messages: int) -> None:
    """Say that `messages` more messages (or rows) were read."""
    for hook in _hooks:
        hook(messages)


@contextmanager
def reporting(hook: Callable[[int], None]) -> Iterator[None]:
    """Send what the readers report to `hook` while the block runs."""
    _hooks.append(hook)
    try:
        yield
    finally:
        _hooks.remove(hook)


__all__ = ["report", "reporting"]

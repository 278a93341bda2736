"""How far a long read has got: readers report the messages they read, the command line draws it.

The hook is set for conversions that run in this process (one input, or `-j 1`); in a process
pool each worker's input is counted when it ends instead.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

_hooks: list[Callable[[int], None]] = []
_expectations: list[Callable[[int], None]] = []


def report(messages: int) -> None:
    """Say that `messages` more messages (or rows) were read."""
    for hook in _hooks:
        hook(messages)


def expect(messages: int) -> None:
    """Say that about `messages` more messages are to be read (from a file's index), for the bar's total."""
    for hook in _expectations:
        hook(messages)


@contextmanager
def reporting(hook: Callable[[int], None], expected: Callable[[int], None] | None = None) -> Iterator[None]:
    """Send what the readers report to `hook`, and what they expect to read to `expected`, meanwhile."""
    _hooks.append(hook)
    if expected is not None:
        _expectations.append(expected)
    try:
        yield
    finally:
        _hooks.remove(hook)
        if expected is not None:
            _expectations.remove(expected)


__all__ = ["expect", "report", "reporting"]

"""What every follower of a recording being written shares: a name, a tally, a stop, an idle limit."""

from __future__ import annotations

import time
from pathlib import Path
from threading import Event

from ftlog.live.samples import Tally

POLL_SECONDS = 0.005  # how long a follower waits for more when nothing new has landed
MOST_PER_BATCH = 4096  # samples of one batch at most (a backlog goes out in pieces)


class Following:
    """What every follower shares: a name, a tally, a stop, an idle limit, the topic followed."""

    def __init__(self, path: Path, *, topic: str | None = None, idle: float | None = None) -> None:
        self.path = path
        self.name = str(path)
        self.topic = topic
        self.idle = idle
        self.tally = Tally()
        self._stop = Event()
        self.followed: str | None = None

    def stop(self) -> None:
        """End after the batch in progress."""
        self._stop.set()

    def _idle_out(self, since: float) -> bool:
        """Return True (with a note) when nothing landed for `idle` s."""
        if self.idle is not None and time.monotonic() - since > self.idle:
            self.tally.note(f"{self.name}: nothing written for {self.idle:g} s; following ends (--idle)")
            return True
        return False

    def _choose(self, topic: str, carries: bool) -> bool:
        """Return whether messages of `topic` are followed (the one asked for, else the first wrench)."""
        if self.followed is None and carries and (self.topic is None or topic == self.topic):
            self.followed = topic
        return topic == self.followed


__all__ = ["MOST_PER_BATCH", "POLL_SECONDS", "Following"]

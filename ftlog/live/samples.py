"""What a live source yields: batches of wrench samples, and a tally of what it read, lost and dropped."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ftlog.core.schema import WRENCH

Array = np.ndarray[Any, Any]


@dataclass(frozen=True)
class Batch:
    """Samples that landed together: their own times, their F/T (N, N·m), when they were read.

    `stamp` is int64 ns (the sensor's or the message's own clock, else the time of receipt);
    `landed` is the wall clock (time.time) when ftlog read them, for latency; `sequence` holds
    the source's sample numbers where it has them (an ATI box's rdt_sequence).
    """

    stamp: Array
    wrench: Array
    landed: float
    sequence: Array | None = None

    def __post_init__(self) -> None:
        if self.wrench.shape != (len(self.stamp), len(WRENCH)):
            raise ValueError(f"a batch of {len(self.stamp)} stamps holds wrench {self.wrench.shape}")

    def __len__(self) -> int:
        return len(self.stamp)


def batch_of(stamps: list[int], rows: list[tuple[float, ...]], sequence: list[int] | None = None) -> Batch:
    """Return a batch of samples gathered one by one."""
    return Batch(
        stamp=np.asarray(stamps, dtype=np.int64),
        wrench=np.asarray(rows, dtype=np.float64).reshape(len(rows), len(WRENCH)),
        landed=time.time(),
        sequence=None if sequence is None else np.asarray(sequence, dtype=np.int64),
    )


@dataclass
class Tally:
    """What a live source read, and everything it did not pass on, counted with the reason.

    `lost`: samples the source's own numbering says never arrived; `late`: samples that arrived
    after later ones had been passed on (counted, not passed: the stream is in time order);
    `malformed`: records that could not be read; `faults`: samples whose status word said an
    error (passed on, with a WARNING). `notes` says the rest, once each.
    """

    read: int = 0
    lost: int = 0
    late: int = 0
    duplicated: int = 0
    malformed: int = 0
    faults: int = 0
    other: dict[str, int] = field(default_factory=dict)  # messages of topics not followed, by topic
    notes: list[str] = field(default_factory=list)

    def note(self, text: str) -> None:
        """Add a note once."""
        if text not in self.notes:
            self.notes.append(text)

    def lines(self) -> list[str]:
        """Return the tally as the lines of a report."""
        said = [f"read {self.read}"]
        said += [f"{name} {n}" for name, n in (("lost", self.lost), ("late", self.late),
                 ("duplicated", self.duplicated), ("malformed", self.malformed),
                 ("with a fault status", self.faults)) if n]  # fmt: skip
        said += [f"not followed {topic}: {n}" for topic, n in sorted(self.other.items())]
        return [", ".join(said), *self.notes]


class Source(Protocol):
    """A live source: batches in time order until it ends or `stop()` is called."""

    tally: Tally
    name: str

    def batches(self) -> Any:  # noqa: ANN401 - an iterator of Batch
        """Yield batches as they land."""
        ...

    def stop(self) -> None:
        """Ask the source to end after the batch in progress."""
        ...


__all__ = ["Batch", "Source", "Tally", "batch_of"]

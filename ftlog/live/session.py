"""One live session: a source's batches recorded, sent to Rerun, segmented and classified as they land."""

from __future__ import annotations

import json
import signal
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np

from ftlog.live.online import OnlinePhases, OnlinePredictor, PhaseChange, Prediction
from ftlog.live.samples import Batch, Source
from ftlog.live.sensors import implausible

SEND_SECONDS = 0.05  # F/T goes into the Rerun stream at most this often (a chunk per entity each time)

if TYPE_CHECKING:
    import rerun as rr

    from ftlog.analysis.classify import Model
    from ftlog.live.recorder import McapRecorder


@dataclass
class Report:
    """What a live session did: samples, their span, phase changes, predictions, what was dropped."""

    source: str
    samples: int = 0
    seconds: float = 0.0
    changes: list[PhaseChange] = field(default_factory=list)
    predictions: list[Prediction] = field(default_factory=list)
    backwards: int = 0  # samples older than one already passed on: dropped, counted
    cpu: float = 0.0
    lines: list[str] = field(default_factory=list)

    def summary(self) -> list[str]:
        """Return the report as lines for the terminal."""
        said = [f"{self.source}: {self.samples} samples over {self.seconds:.2f} s"]
        said += [f"  {c.name} from {c.at:.3f} s (said {c.latency * 1000:.0f} ms after)" for c in self.changes]
        said += [
            f"  {p.task} prediction {p.label!r} ({p.confidence:.2f}), window {p.start:.2f}-{p.time:.2f} s"
            for p in self.predictions
        ]
        if self.backwards:
            said.append(f"  dropped {self.backwards} samples older than ones already passed on")
        said += [f"  {line}" for line in self.lines]
        if self.samples:
            said.append(f"  CPU {self.cpu / self.samples * 1000 * 1000:.0f} µs per sample ({self.cpu:.2f} s)")
        return said


class LiveView:
    """Send a live session to a Rerun recording: the F/T as it lands, phases and predictions as said."""

    def __init__(self, rec: rr.RecordingStream) -> None:
        import rerun as rr  # noqa: PLC0415

        from ftlog.core.schema import PHASES  # noqa: PLC0415
        from ftlog.view.entities import FORCE, FORCE_COLORS, PHASE_COLORS, PHASE_LANE, TORQUE, TORQUE_COLORS  # noqa: PLC0415

        self.rr, self.rec = rr, rec
        rec.log(FORCE, rr.SeriesLines(names=["Fx", "Fy", "Fz"], colors=FORCE_COLORS, widths=1.5), static=True)
        rec.log(
            TORQUE, rr.SeriesLines(names=["Mx", "My", "Mz"], colors=TORQUE_COLORS, widths=1.5), static=True
        )
        states = rr.StateConfiguration(
            values=[str(k) for k in PHASES], labels=list(PHASES.values()), colors=list(PHASE_COLORS)
        )
        rec.log(PHASE_LANE, states, static=True)
        self.force, self.torque, self.lane = FORCE, TORQUE, PHASE_LANE
        self.trace: IO[str] | None = None
        self._pending: list[tuple[np.ndarray[Any, Any], Batch]] = []
        self._sent = time.monotonic()

    def _times(self, t: np.ndarray[Any, Any], stamp: np.ndarray[Any, Any]) -> list[Any]:
        rr = self.rr
        return [
            rr.TimeColumn("time", duration=np.round(t * 1e9).astype(np.int64).astype("timedelta64[ns]")),
            rr.TimeColumn("stamp", timestamp=stamp.astype("datetime64[ns]")),
        ]

    def samples(self, t: np.ndarray[Any, Any], batch: Batch) -> None:
        """Take one batch's F/T; send what is pending once SEND_SECONDS have passed since the last send.

        Each send is a chunk per entity, and the Rerun SDK keeps about 270 bytes per chunk sent
        (100,000 one-row chunks: +27 MB): sending every few ms made a long session grow 5 MB a minute.
        """
        self._pending.append((t, batch))
        if time.monotonic() - self._sent >= SEND_SECONDS:
            self.flush()

    def flush(self) -> None:
        """Send the F/T taken and not sent yet (and trace when each batch went)."""
        if not self._pending:
            return
        rr = self.rr
        t = np.concatenate([p[0] for p in self._pending])
        stamp = np.concatenate([p[1].stamp for p in self._pending])
        wrench = np.concatenate([p[1].wrench for p in self._pending])
        times = self._times(t, stamp)
        self.rec.send_columns(self.force, indexes=times, columns=rr.Scalars.columns(scalars=wrench[:, :3]))
        self.rec.send_columns(self.torque, indexes=times, columns=rr.Scalars.columns(scalars=wrench[:, 3:]))
        self._sent = time.monotonic()
        if self.trace is not None:
            for _, batch in self._pending:
                _trace(self.trace, batch)
        self._pending = []

    def phase(self, change: PhaseChange, origin: int) -> None:
        """Send a phase change at its boundary."""
        t = np.array([change.at])
        stamp = np.array([origin + round(change.at * 1e9)], dtype=np.int64)
        columns = self.rr.StateChange.columns(state=[str(change.phase)])
        self.rec.send_columns(self.lane, indexes=self._times(t, stamp), columns=columns)

    def prediction(self, made: Prediction, origin: int) -> None:
        """Send a prediction: its bar from its window's first sample, its confidence."""
        from ftlog.view.entities import CONFIDENCE, PREDICTIONS  # noqa: PLC0415

        rr = self.rr
        t = np.array([made.start])
        stamp = np.array([origin + round(made.start * 1e9)], dtype=np.int64)
        text = f"{made.label} ({made.confidence:.2f})"
        self.rec.send_columns(f"{PREDICTIONS}/{made.task}", indexes=self._times(t, stamp),
                              columns=rr.StateChange.columns(state=[text]))  # fmt: skip
        self.rec.send_columns(f"{CONFIDENCE}/{made.task}", indexes=self._times(t, stamp),
                              columns=rr.Scalars.columns(scalars=[made.confidence]))  # fmt: skip


@contextmanager
def stopped_by_signals(source: Source) -> Iterator[list[int]]:
    """Turn Ctrl-C and SIGTERM into a stop of `source` (what landed is kept, the summary said).

    Yield the list the signals received are added to (a SIGTERM also closes the viewer).
    """
    received: list[int] = []

    def handler(number: int, _frame: object) -> None:
        received.append(number)
        source.stop()

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield received
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def run(
    source: Source,
    *,
    recorder: McapRecorder | None = None,
    view: LiveView | None = None,
    model: Model | None = None,
    phases: bool = True,
    trace: IO[str] | None = None,
    seconds: float | None = None,
    said: Callable[[str], None] | None = None,
) -> Report:
    """Run a live session until the source ends, `seconds` pass, or a stop; return its report.

    `trace`: one JSON line per batch (when it landed, when it was sent on, its sequence numbers),
    for the latency benchmark. `said` gets each phase change and prediction as a line.
    """
    report = Report(source.name)
    if view is not None:
        view.trace = trace
    online = OnlinePhases() if phases or model is not None else None
    predictor = OnlinePredictor(model) if model is not None else None
    origin: int | None = None
    last = -1
    began, cpu = time.monotonic(), time.process_time()
    warned: set[str] = set()
    for landed in source.batches():
        if origin is None:
            origin = int(landed.stamp[0])
        batch = _in_order(landed, last, report)
        if not len(batch):
            continue
        last = int(batch.stamp[-1])
        t = (batch.stamp - origin) / 1e9
        wrong = implausible(batch)
        if wrong and wrong not in warned:
            warned.add(wrong)
            source.tally.note(wrong)
            if said:
                said(wrong)
        if recorder is not None:
            recorder.write(batch)
        if view is not None:
            view.samples(t, batch)
        if trace is not None and view is None:
            _trace(trace, batch)
        report.samples += len(batch)
        report.seconds = float(t[-1])
        if online is not None:
            for found in online.looks(t, batch.wrench):
                for change in found:
                    _said_change(change, view, origin, said)
                if predictor is not None and (made := predictor.look(online)) is not None:
                    _said_prediction(made, view, origin, said)
        if seconds is not None and time.monotonic() - began >= seconds:
            source.stop()
    if view is not None:
        view.flush()
    if online is not None and origin is not None:
        for change in online.finish():
            _said_change(change, view, origin, said)
        if predictor is not None and (made := predictor.look(online)) is not None:
            _said_prediction(made, view, origin, said)
        report.changes = list(online.changes)
    if predictor is not None:
        report.predictions = list(predictor.made)
        if predictor.refused:
            source.tally.note(predictor.refused)
        elif online is not None and (note := predictor.unmade(online)) is not None:
            source.tally.note(note)
    report.cpu = time.process_time() - cpu
    report.lines = source.tally.lines()
    return report


def _trace(trace: IO[str], batch: Batch) -> None:
    """Write when a batch landed and when it went on (now), with its sequence numbers."""
    seq = batch.sequence
    first, last = (None, None) if seq is None else (int(seq[0]), int(seq[-1]))
    line = {"landed": batch.landed, "sent": time.time(), "n": len(batch), "first": first, "last": last}
    trace.write(json.dumps(line) + "\n")


def _in_order(batch: Batch, last: int, report: Report) -> Batch:
    """Return the batch without samples no later than one passed on before (counted in the report)."""
    before = np.maximum.accumulate(np.r_[last, batch.stamp[:-1]])
    keep = batch.stamp > before
    if keep.all():
        return batch
    report.backwards += int((~keep).sum())  # a file's samples out of time order: dropped, counted
    sequence = None if batch.sequence is None else batch.sequence[keep]
    return Batch(batch.stamp[keep], batch.wrench[keep], batch.landed, sequence)


def _said_change(
    change: PhaseChange, view: LiveView | None, origin: int, said: Callable[[str], None] | None
) -> None:
    if view is not None:
        view.phase(change, origin)
    if said:
        said(f"{change.at:8.3f} s  {change.name} (said {change.latency * 1000:.0f} ms after)")


def _said_prediction(
    made: Prediction, view: LiveView | None, origin: int, said: Callable[[str], None] | None
) -> None:
    if view is not None:
        view.prediction(made, origin)
    if said:
        said(
            f"{made.time:8.3f} s  {made.task}: {made.label} ({made.confidence:.2f}), "
            f"window from {made.start:.3f} s"
        )


def write_report(report: Report, path: Path) -> None:
    """Write a report as JSON (for scripts and tests)."""
    data = {
        "source": report.source,
        "samples": report.samples,
        "seconds": report.seconds,
        "changes": [{"phase": c.name, "at": c.at, "decided": c.decided} for c in report.changes],
        "predictions": [vars(p) for p in report.predictions],
        "backwards": report.backwards,
        "cpu": report.cpu,
        "lines": report.lines,
    }
    path.write_text(json.dumps(data, indent=1))


__all__ = ["LiveView", "Report", "run", "stopped_by_signals", "write_report"]

"""F/T sensors read off the network: an ATI Net F/T box over UDP (RDT), a Robotiq sensor's TCP stream."""

from __future__ import annotations

import contextlib
import math
import re
import socket
import struct
import time
import urllib.request
import xml.etree.ElementTree as ET  # a calibration page of a few numbers; expat refuses entity bombs
from collections.abc import Iterator
from dataclasses import dataclass
from threading import Event

from ftlog.core.plausible import MAX_FORCE, MAX_TORQUE
from ftlog.core.units import factor
from ftlog.errors import FormatError, OptionsError
from ftlog.live.samples import Batch, Tally, batch_of

RDT_PORT = 49152
ROBOTIQ_PORT = 63351
RDT_HEADER = 0x1234
START_STREAMING, STOP_STREAMING = 2, 0
REQUEST = struct.Struct(">HHI")  # header, command, sample count (0: endless)
RECORD = struct.Struct(">III6i")  # rdt_sequence, ft_sequence, status, Fx Fy Fz Tx Ty Tz counts
BATCH_SECONDS = 0.005  # samples that land within this go out together
ATI_DEFAULT_COUNTS = 1_000_000.0  # counts per N and per N·m of the Net F/T's factory setting


@dataclass(frozen=True)
class Calibration:
    """Counts per unit of an ATI box, and the units they are per (its calibration page's cfgcpf etc.)."""

    counts_per_force: float = ATI_DEFAULT_COUNTS
    counts_per_torque: float = ATI_DEFAULT_COUNTS
    force_unit: str = "N"
    torque_unit: str = "N·m"

    def scales(self) -> tuple[float, float]:
        """Return what turns counts into N and into N·m."""
        if self.counts_per_force <= 0 or self.counts_per_torque <= 0:
            raise OptionsError(
                f"counts per unit must be positive, got force {self.counts_per_force:g}, "
                f"torque {self.counts_per_torque:g}"
            )
        return (
            factor("force", self.force_unit) / self.counts_per_force,
            factor("torque", self.torque_unit) / self.counts_per_torque,
        )


def read_calibration(url: str, timeout: float = 3.0) -> Calibration:
    """Return the counts per unit an ATI box states on its calibration page (netftapi2.xml)."""
    if not url.startswith(("http://", "https://")):
        raise OptionsError(
            f"--calibration {url!r}: give the box's page, e.g. http://192.168.1.1/netftapi2.xml"
        )
    try:
        with urllib.request.urlopen(url, timeout=timeout) as answer:  # noqa: S310 - http(s) checked above
            page = answer.read(1 << 20)
        root = ET.fromstring(page)  # noqa: S314 - see the import
    except (OSError, ET.ParseError) as exc:
        raise FormatError(f"--calibration {url}: could not read the box's page ({exc}); "
                          "give --counts-per-force and --counts-per-torque instead") from None  # fmt: skip

    def text(tag: str) -> str:
        found = root.findtext(tag)
        if found is None:
            raise FormatError(f"--calibration {url}: the page has no <{tag}>; is it the box's netftapi2.xml?")
        return found.strip()

    try:
        cpf, cpt = float(text("cfgcpf")), float(text("cfgcpt"))
    except ValueError:
        raise FormatError(f"--calibration {url}: cfgcpf/cfgcpt are not numbers") from None
    # The page's unit names ("N", "lbf", "Nm", "Nmm", "lbf-in") are spellings ftlog.core.units reads.
    found = Calibration(
        cpf, cpt, (root.findtext("scfgfu") or "N").strip(), (root.findtext("scfgtu") or "Nm").strip()
    )
    found.scales()  # an unknown unit or a count of 0: said here, with the units ftlog knows
    return found


def _endpoint(source: str, default_port: int, scheme: str) -> tuple[str, int]:
    """Return the host and port of 'scheme://host[:port]'."""
    rest = source.removeprefix(f"{scheme}://")
    host, _, port = rest.rpartition(":") if rest.count(":") == 1 else (rest, "", "")
    try:
        return host or rest, int(port) if port else default_port
    except ValueError:
        example = f"{scheme}://127.0.0.1:{default_port}"
        raise OptionsError(f"{source!r}: the port must be a number, e.g. {example}") from None


class NetFT:
    """An ATI Net F/T box streaming RDT records over UDP (`netft://HOST[:PORT]`).

    Sends the 8-byte start request (header 0x1234, command 2, sample count), reads 36-byte
    records in network byte order, and sends the stop request at the end. rdt_sequence gaps are
    counted as lost, records that arrive after a later one as late (dropped, counted), a
    non-zero status word as a fault (kept, WARNING). Times come from the sequence at `rate` Hz
    when given (the box's own clock), else from the receipt of each record.
    """

    def __init__(
        self,
        source: str,
        *,
        calibration: Calibration | None = None,
        rate: float | None = None,
        samples: int = 0,
        timeout: float = 2.0,
    ) -> None:
        self.host, self.port = _endpoint(source, RDT_PORT, "netft")
        self.name = f"netft://{self.host}:{self.port}"
        self.calibration = calibration or Calibration()
        self.force_scale, self.torque_scale = self.calibration.scales()
        self.rate, self.samples, self.timeout = rate, samples, timeout
        self.tally = Tally()
        self._stop = Event()
        if calibration is None:
            self.tally.note(f"counts per unit: the box's factory {ATI_DEFAULT_COUNTS:g} per N and per N·m "
                            "(give --calibration URL or --counts-per-force/--counts-per-torque)")  # fmt: skip
        if rate is None:
            self.tally.note("times are those of receipt; --rate HZ times samples by the box's sequence")

    def stop(self) -> None:
        """End the stream after the batch in progress."""
        self._stop.set()

    def batches(self) -> Iterator[Batch]:
        """Yield batches of samples as they land, until the count asked for, a stop, or silence."""
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)  # 7 kHz bursts while we draw
            sock.settimeout(BATCH_SECONDS)
            target = (self.host, self.port)
            sock.sendto(REQUEST.pack(RDT_HEADER, START_STREAMING, self.samples), target)
            try:
                yield from self._read(sock)
            finally:
                with contextlib.suppress(OSError):  # the box may be gone: nothing to stop
                    sock.sendto(REQUEST.pack(RDT_HEADER, STOP_STREAMING, 0), target)

    def _read(self, sock: socket.socket) -> Iterator[Batch]:
        """Read records, put those of one batch in sequence order, and pass each batch on."""
        self._last: int | None = None  # the last sequence passed on
        self._first: int | None = None
        self._gaps: set[int] = set()  # sequences counted lost, recent ones: one that comes late was not lost
        heard = time.monotonic()
        pending: dict[int, tuple[int, tuple[float, ...]]] = {}  # sequence -> (stamp, values)
        opened = heard
        while not self._stop.is_set():
            try:
                packet = sock.recv(65536)
            except TimeoutError:
                packet = b""
            now = time.monotonic()
            if packet:
                heard = now
                self._take(packet, pending)
            if pending and (not packet or now - opened >= BATCH_SECONDS or len(pending) >= 256):
                yield self._batch(pending)
                pending = {}
                opened = now
            if self.samples and (self.tally.read >= self.samples or self._span() >= self.samples):
                break  # as many as asked for, counting those lost
            if now - heard > self.timeout:
                if self._last is None and not pending:
                    raise FormatError(f"{self.name}: no RDT record in {self.timeout:g} s; is the box there "
                                      "and its RDT output on (port 49152)?")  # fmt: skip
                self.tally.note(silent(self.name, self.timeout))
                break
        if pending:
            yield self._batch(pending)

    def _span(self) -> int:
        """Return how many sequence numbers the samples passed on so far span."""
        return 0 if self._first is None or self._last is None else self._last - self._first + 1

    def _take(self, packet: bytes, pending: dict[int, tuple[int, tuple[float, ...]]]) -> None:
        """Unpack the records of one packet into `pending`, counting what cannot be passed on."""
        if len(packet) % RECORD.size:
            self.tally.malformed += 1
            self.tally.note(f"WARNING: a packet of {len(packet)} bytes is no whole number of 36-byte records")
        fs, ts = self.force_scale, self.torque_scale
        for at in range(0, len(packet) - len(packet) % RECORD.size, RECORD.size):
            seq, _ft_seq, status, *counts = RECORD.unpack_from(packet, at)
            self.tally.read += 1
            if seq in pending or (self._last is not None and seq <= self._last):
                if seq in self._gaps:  # counted lost, came late: dropped, as late
                    self._gaps.discard(seq)
                    self.tally.lost -= 1
                    self.tally.late += 1
                else:
                    self.tally.duplicated += 1
                continue
            if status:
                self.tally.faults += 1
                self.tally.note(f"WARNING: the box reported status 0x{status:08x} (an error bit set) "
                                f"from sample {seq} on; see its manual's status codes")  # fmt: skip
            values = (*(c * fs for c in counts[:3]), *(c * ts for c in counts[3:]))
            pending[seq] = (time.time_ns(), values)

    def _batch(self, pending: dict[int, tuple[int, tuple[float, ...]]]) -> Batch:
        """Return the pending records in sequence order, the gaps before each counted lost."""
        order = sorted(pending)
        if self._first is None:
            self._first = order[0]
            self._origin = pending[order[0]][0]  # the wall clock of the first record: where times start
        previous = self._last
        for seq in order:
            if previous is not None and seq > previous + 1:
                self.tally.lost += seq - previous - 1
                if seq - previous - 1 <= 64:
                    self._gaps.update(range(previous + 1, seq))
            previous = seq
        if len(self._gaps) > 4096:
            self._gaps = {g for g in self._gaps if g > order[-1] - 4096}
        self._last = order[-1]
        first = self._first
        if self.rate:
            stamps = [self._origin + round((seq - first) * 1e9 / self.rate) for seq in order]
        else:
            stamps = [pending[seq][0] for seq in order]
        return batch_of(stamps, [pending[seq][1] for seq in order], order)


def silent(name: str, timeout: float) -> str:
    """Return the note of a source that stopped sending."""
    return f"WARNING: {name} went silent for {timeout:g} s; the stream ends there"


_LINE = re.compile(rb"^\s*\(\s*([^,()]+(?:,[^,()]+){5})\)\s*$")


class RobotiqStream:
    """A Robotiq FT sensor's TCP stream (`robotiq://HOST[:PORT]`): ASCII `(Fx , Fy , …, Mz)` lines.

    Values are N and N·m. A line that is not six numbers in brackets is counted as malformed;
    the stream ends when the sensor closes it, on a stop, or after `timeout` s of silence.
    """

    def __init__(
        self, source: str, *, rate: float | None = None, samples: int = 0, timeout: float = 2.0
    ) -> None:
        self.host, self.port = _endpoint(source, ROBOTIQ_PORT, "robotiq")
        self.name = f"robotiq://{self.host}:{self.port}"
        self.rate, self.samples, self.timeout = rate, samples, timeout
        self.tally = Tally()
        self._stop = Event()
        if rate is None:
            self.tally.note("times are those of receipt; give --rate HZ to time samples by their count")

    def stop(self) -> None:
        """End the stream after the batch in progress."""
        self._stop.set()

    def batches(self) -> Iterator[Batch]:
        """Yield the lines that landed together as one batch each."""
        try:
            sock = socket.create_connection((self.host, self.port), timeout=self.timeout)
        except OSError as exc:
            raise FormatError(f"{self.name}: cannot connect ({exc.strerror or exc}); is the sensor's "
                              f"stream on (port {ROBOTIQ_PORT})?") from None  # fmt: skip
        with sock:
            sock.settimeout(0.05)
            yield from self._read(sock)

    def _read(self, sock: socket.socket) -> Iterator[Batch]:
        pending = b""
        count = 0
        origin = 0  # the wall clock of the first line: where times by count start
        heard = time.monotonic()
        while not self._stop.is_set():
            try:
                data = sock.recv(65536)
                if not data:
                    break  # the sensor closed the stream
                heard = time.monotonic()
            except TimeoutError:
                if time.monotonic() - heard > self.timeout:
                    self.tally.note(silent(self.name, self.timeout))
                    break
                continue
            pending += data
            *lines, pending = pending.split(b"\n")
            stamps: list[int] = []
            rows: list[tuple[float, ...]] = []
            for line in lines:
                if not line.strip():
                    continue
                self.tally.read += 1
                values = _values(line)
                if values is None:
                    self.tally.malformed += 1
                    self.tally.note(f"WARNING: lines that are not six numbers in brackets, "
                                    f"first {line[:60].decode('ascii', 'replace')!r}")  # fmt: skip
                    continue
                now_ns = time.time_ns()
                origin = now_ns if count == 0 else origin
                stamps.append(origin + round(count * 1e9 / self.rate) if self.rate else now_ns)
                rows.append(values)
                count += 1
            if rows:
                yield batch_of(stamps, rows)
            if self.samples and count >= self.samples:
                break
        if pending.strip():
            self.tally.read += 1
            self.tally.malformed += 1
            self.tally.note("the stream ended inside a line (counted as malformed)")


def _values(line: bytes) -> tuple[float, ...] | None:
    """Return the six numbers of one stream line, or None."""
    found = _LINE.match(line.strip())
    if found is None:
        return None
    try:
        values = tuple(float(v) for v in found.group(1).split(b","))
    except ValueError:
        return None
    if not all(math.isfinite(v) for v in values):
        return None
    return values


def implausible(batch: Batch) -> str | None:
    """Return what is wrong when a batch's values are past any F/T sensor's (a unit or count mistake)."""
    force = float(abs(batch.wrench[:, :3]).max(initial=0.0))
    torque = float(abs(batch.wrench[:, 3:]).max(initial=0.0))
    if force > MAX_FORCE or torque > MAX_TORQUE:
        return (f"WARNING: {force:.4g} N / {torque:.4g} N·m is past any F/T sensor of a contact task "
                "(check the counts per unit or the units)")  # fmt: skip
    return None


__all__ = [
    "RDT_PORT",
    "ROBOTIQ_PORT",
    "Calibration",
    "NetFT",
    "RobotiqStream",
    "implausible",
    "read_calibration",
    "silent",
]

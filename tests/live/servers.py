"""Emulated F/T sensors on 127.0.0.1 replaying a trial: an ATI Net F/T box (RDT, UDP), a Robotiq TCP stream.

Each runs in a thread of the test, on a real socket, and can lose, reorder and garble what it sends.
"""

from __future__ import annotations

import http.server
import socket
import struct
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

REQUEST = struct.Struct(">HHI")
RECORD = struct.Struct(">III6i")


@dataclass
class Faults:
    """What an emulated box does wrong: sequences never sent, one sent late, a pair in one packet swapped."""

    lost: set[int] = field(default_factory=set)
    late: dict[int, int] = field(default_factory=dict)  # sequence -> sent right after this one
    swapped: set[int] = field(default_factory=set)  # k: k+1 and k go in one packet, in that order
    status: dict[int, int] = field(default_factory=dict)  # sequence -> status word


def counts_of(wrench: np.ndarray, counts_per_force: float, counts_per_torque: float) -> np.ndarray:
    """Return the int32 counts a box sends for F/T values."""
    scale = np.array([counts_per_force] * 3 + [counts_per_torque] * 3)
    return np.round(wrench * scale).astype(np.int64)


class RdtBox:
    """An ATI Net F/T box: answers the start request with one RDT record per packet at `rate` Hz."""

    def __init__(self, wrench: np.ndarray, *, rate: float = 1000.0, cpf: float = 1e6, cpt: float = 1e6,
                 faults: Faults | None = None, endless: bool = False, first: int = 1) -> None:  # fmt: skip
        self.counts = counts_of(wrench, cpf, cpt)
        self.rate, self.faults, self.endless, self.first = rate, faults or Faults(), endless, first
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.requests: list[tuple[int, int, int]] = []
        self.sent: dict[int, float] = {}  # sequence -> when it was sent (the benchmark's landing)
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def _record(self, seq: int) -> bytes:
        k = (seq - self.first) % len(self.counts)
        return RECORD.pack(seq, seq, self.faults.status.get(seq, 0), *self.counts[k].tolist())

    def _serve(self) -> None:
        try:
            self._stream()
        except OSError:  # closed by the test: the box is switched off
            return

    def _stream(self) -> None:
        data, peer = self.sock.recvfrom(64)
        self.requests.append(REQUEST.unpack(data[:8]))
        _, command, wanted = self.requests[-1]
        if command != 2:
            return
        self.sock.settimeout(0.0)
        total = wanted or (10**9 if self.endless else len(self.counts))
        began = time.monotonic()
        held: dict[int, bytes] = {}
        seq = self.first
        while seq < self.first + total:
            wait = began + (seq - self.first) / self.rate - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            try:  # a stop request ends the stream
                more, _ = self.sock.recvfrom(64)
                if REQUEST.unpack(more[:8])[1] == 0:
                    return
            except BlockingIOError:
                pass
            if seq in self.faults.swapped:
                packet = self._record(seq + 1) + self._record(seq)
                self.sock.sendto(packet, peer)
                self.sent[seq] = self.sent[seq + 1] = time.time()
                seq += 2
                continue
            if seq in self.faults.late:
                held[self.faults.late[seq]] = self._record(seq)
            elif seq not in self.faults.lost:
                self.sock.sendto(self._record(seq), peer)
                self.sent[seq] = time.time()
            if seq in held:
                self.sock.sendto(held.pop(seq), peer)
            seq += 1

    def close(self) -> None:
        self.sock.close()


class RobotiqServer:
    """A Robotiq FT sensor's stream: `( Fx , Fy , Fz , Mx , My , Mz )` lines over TCP at `rate` Hz."""

    def __init__(self, wrench: np.ndarray, *, rate: float = 100.0, garbled: set[int] | None = None) -> None:
        self.wrench, self.rate, self.garbled = wrench, rate, garbled or set()
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        try:
            self._stream()
        except OSError:  # closed by the test, or the reader hung up
            return

    def _stream(self) -> None:
        conn, _ = self.sock.accept()
        with conn:
            began = time.monotonic()
            pending = b""
            for k, row in enumerate(self.wrench):
                line = "( " + " , ".join(f"{v:.4f}" for v in row) + " )\r\n"
                pending += b"( 1.0 , oops )\r\n" if k in self.garbled else line.encode()
                if k % 3 == 2 or k == len(self.wrench) - 1:  # a few lines a packet, cut anywhere
                    wait = began + k / self.rate - time.monotonic()
                    if wait > 0:
                        time.sleep(wait)
                    cut = len(pending) // 2
                    conn.sendall(pending[:cut])
                    conn.sendall(pending[cut:])
                    pending = b""

    def close(self) -> None:
        self.sock.close()


@contextmanager
def calibration_page(cpf: float, cpt: float, force_unit: str = "N", torque_unit: str = "Nm") -> Iterator[str]:
    """Serve an ATI box's netftapi2.xml on 127.0.0.1; yield its URL."""
    page = (f'<?xml version="1.0"?><netft><cfgcpf>{cpf:g}</cfgcpf><cfgcpt>{cpt:g}</cfgcpt>'
            f"<scfgfu>{force_unit}</scfgfu><scfgtu>{torque_unit}</scfgtu></netft>").encode()  # fmt: skip

    class Page(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:
            self.send_response(200)
            self.send_header("Content-Type", "text/xml")
            self.end_headers()
            self.wfile.write(page)

        def log_message(self, *_: object) -> None:
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Page)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/netftapi2.xml"
    finally:
        server.shutdown()
        server.server_close()

"""The Rerun viewer: ftlog's child process (native or web, loopback unless told), or a running one fed."""

from __future__ import annotations

import ipaddress
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.parse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ftlog.core.vocab import LOCAL_VIEWER
from ftlog.errors import OptionsError

LOOPBACK = "127.0.0.1"


def rerun_binary() -> str:
    """Return the `rerun` binary of the installed rerun-sdk.

    The bundled binary itself, not the `rerun` script in bin/, which runs it as a child: a
    child that would outlive a viewer stopped by ftlog.
    """
    try:
        import rerun_cli  # noqa: PLC0415 - only to find where it lies

        bundled = Path(rerun_cli.__file__).with_name("rerun")
        if bundled.exists():
            return str(bundled)
    except ImportError:
        pass
    beside = Path(sys.executable).with_name("rerun")
    found = str(beside) if beside.exists() else shutil.which("rerun")
    if found is None:
        raise OptionsError("the rerun viewer is not installed (pip install rerun-sdk)")
    return found


def has_display() -> bool:
    """Return True where a native window can open (an X or Wayland display)."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def is_loopback(bind: str) -> bool:
    """Return True when `bind` is reachable from this machine only."""
    if bind == "localhost":
        return True
    try:
        return ipaddress.ip_address(bind).is_loopback
    except ValueError:
        return False


def check_free(bind: str, port: int) -> None:
    """Refuse a port something already listens on, in one line (before the viewer says it its own way)."""
    with socket.socket(socket.AF_INET6 if ":" in bind else socket.AF_INET) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind((bind, port))
        except OSError as exc:
            raise OptionsError(
                f"{bind}:{port} is in use or cannot be bound ({exc.strerror}); pass another --port"
            ) from None


def web_command(recordings: Sequence[Path], *, bind: str, port: int) -> tuple[list[str], str]:
    """Return the command that serves the web viewer on `port` (its data on port + 1) and its URL."""
    data_port = port + 1
    for one in (port, data_port):
        check_free(bind, one)
    url = f"http://{bind}:{port}/?url=" + urllib.parse.quote(
        f"rerun+http://{bind}:{data_port}/proxy", safe=""
    )
    command = [rerun_binary(), "--serve-web", "--bind", bind, "--web-viewer-port", str(port),
               "--port", str(data_port), *map(str, recordings)]  # fmt: skip
    return command, url


def listening(url: str) -> tuple[str, int]:
    """Return (host, port) of a viewer's gRPC URL, or an OptionsError in one line when none listens there."""
    parsed = urllib.parse.urlparse(url.replace("rerun+", "", 1))
    if parsed.scheme not in ("http", "https") or not parsed.hostname:
        raise OptionsError(f"--connect {url}: not a Rerun viewer URL (like {LOCAL_VIEWER})")
    if not url.startswith(("rerun+http://", "rerun+https://")) or parsed.path.rstrip("/") != "/proxy":
        grpc = f"rerun+{parsed.scheme}://{parsed.netloc}/proxy"
        raise OptionsError(
            f"--connect {url}: that is no viewer's gRPC address; give its gRPC URL, like {grpc} "
            f"(`rerun` listens on {LOCAL_VIEWER}; a web viewer's data port is the one after its page's)"
        )
    port = parsed.port or (443 if parsed.scheme == "https" else 80)
    try:
        with socket.create_connection((parsed.hostname, port), timeout=2.0):
            pass
    except OSError as exc:
        raise OptionsError(
            f"--connect {url}: no Rerun viewer listens there ({exc.strerror or exc}); start one with "
            "`rerun` (or `rerun --serve-web` on a machine without a display), or pass its URL"
        ) from None
    return parsed.hostname, port


def send_to_viewer(recordings: Sequence[tuple[Path, Any]], url: str) -> int:
    """Stream the recordings of .rrd files to a running viewer at `url`, each file with its layout.

    `recordings` holds (file, blueprint or None); each recording keeps its application and
    recording id. Return how many recordings were sent.
    """
    import rerun as rr  # noqa: PLC0415
    from rerun.chunk import RrdReader  # noqa: PLC0415

    listening(url)
    sent = 0
    for path, blueprint in recordings:
        reader = RrdReader(path)
        for store in reader.recordings():
            rec = rr.RecordingStream(store.application_id, recording_id=store.recording_id)
            try:
                rec.connect_grpc(url, default_blueprint=blueprint)
                rr.send_chunks(reader.stream(store=store), recording=rec)
                rec.flush()
            except RuntimeError as exc:  # rerun's gRPC client: what listens there speaks no Rerun
                said = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                raise OptionsError(
                    f"--connect {url}: what listens there is no Rerun viewer's gRPC port ({said}); "
                    f"start one with `rerun` and give its URL ({LOCAL_VIEWER} by default)"
                ) from None
            finally:
                rec.disconnect()
            sent += 1
    return sent


def native_command(recordings: Sequence[Path]) -> list[str]:
    """Return the command that opens the native viewer on some recordings."""
    return [rerun_binary(), *map(str, recordings)]


def spawn_viewer(command: list[str]) -> subprocess.Popen[bytes]:
    """Start the viewer in its own process group, its log lines down to warnings."""
    env = {**os.environ, "RUST_LOG": os.environ.get("RUST_LOG", "warn")}  # its INFO lines buried ftlog's URL
    return subprocess.Popen(command, start_new_session=True, env=env)  # noqa: S603 - our own viewer binary


def wait_viewer(viewer: subprocess.Popen[bytes]) -> int:
    """Wait until the viewer ends or the user stops it; it never outlives ftlog."""
    previous = signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))  # a stopped ftlog stops its viewer too
    try:
        return viewer.wait()
    except KeyboardInterrupt:
        return 0
    finally:
        signal.signal(signal.SIGTERM, previous)
        if viewer.poll() is None:
            os.killpg(viewer.pid, signal.SIGTERM)
            viewer.wait(timeout=10)


def run_viewer(command: list[str]) -> int:
    """Run the viewer until it ends or the user stops it; it never outlives ftlog."""
    return wait_viewer(spawn_viewer(command))


def start_viewer(
    *, web: bool, bind: str, port: int, wait: float = 30.0
) -> tuple[subprocess.Popen[bytes], str]:
    """Start a viewer that data is streamed to (native where there is a display, else the web viewer).

    Return it and the gRPC URL it listens on, once it accepts connections.
    """
    data_port = port + 1
    if not web and has_display():
        check_free("127.0.0.1", data_port)
        viewer = spawn_viewer([rerun_binary(), "--port", str(data_port)])
        host = "127.0.0.1"
    else:
        command, page = web_command([], bind=bind, port=port)
        viewer = spawn_viewer(command)
        print(f"serving the Rerun web viewer at {page} (Ctrl-C to stop)", flush=True)
        host = "127.0.0.1" if bind in ("0.0.0.0", "::") else bind  # noqa: S104 - where it listens, not a bind
    url = f"rerun+http://{host}:{data_port}/proxy"
    deadline = time.monotonic() + wait
    while True:
        try:
            with socket.create_connection((host, data_port), timeout=1.0):
                return viewer, url
        except OSError:
            if viewer.poll() is not None or time.monotonic() > deadline:
                if viewer.poll() is None:
                    os.killpg(viewer.pid, signal.SIGTERM)
                raise OptionsError(
                    f"the viewer did not come up on port {data_port}; pass another --port"
                ) from None
            time.sleep(0.1)


__all__ = [
    "LOCAL_VIEWER",
    "check_free",
    "has_display",
    "is_loopback",
    "listening",
    "native_command",
    "rerun_binary",
    "run_viewer",
    "send_to_viewer",
    "spawn_viewer",
    "start_viewer",
    "wait_viewer",
    "web_command",
]

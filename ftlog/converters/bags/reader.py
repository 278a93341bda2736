"""ROS 1 bags, ROS 2 bags (sqlite3 or MCAP storage) and ROS MCAP files, read through rosbags."""

from __future__ import annotations

import sqlite3
import struct
from collections.abc import Iterator
from functools import partial
from pathlib import Path
from typing import Any

import yaml

from ftlog.converters.bags.backends.db3 import Db3Recording
from ftlog.converters.bags.backends.mcapbulk import McapBulkRecording
from ftlog.converters.bags.backends.ros1 import BulkUnavailable
from ftlog.converters.options import ReadOptions
from ftlog.core.parts import Parts
from ftlog.core.schema import Trial
from ftlog.errors import BugError, FormatError, FtlogError, OptionsError

from .recordings import Recording, Ros1BulkRecording
from .session import Session
from .streams import (
    TIME_SOURCES,
)
from .typebook import one_line

ROSBAG1_MAGIC = b"#ROSBAG V2.0"
MAX_METADATA = 16 << 20  # bytes of a metadata.yaml: a bag of 10^4 topics needs a few MB
# What damaged bytes raise on the way through the readers: anything else is a bug of ftlog's. The
# readers' own exception types (rosbags, mcap, zstandard) count as damage too, by their module.
DAMAGE: tuple[type[BaseException], ...] = (
    struct.error, EOFError, ValueError, OSError, RuntimeError, sqlite3.DatabaseError, yaml.YAMLError,
    BulkUnavailable,
)  # fmt: skip
DAMAGE_MODULES = ("rosbags.", "mcap.", "zstandard")


def is_damage(exc: BaseException) -> bool:
    """Return True for what damaged bytes raise (as opposed to a bug of ftlog's)."""
    return isinstance(exc, DAMAGE) or type(exc).__module__.startswith(DAMAGE_MODULES)


MCAP_MAGIC = b"\x89MCAP0\r\n"
SQLITE_MAGIC = b"SQLite format 3\x00"


class _RosbagsConverter:
    """The reading shared by the three formats that rosbags opens."""

    name: str = ""
    suffixes: tuple[str, ...] = ()
    accepts: frozenset[str] = frozenset({"wrench_topic", "pose_topic", "pose_frame", "time_source",
                                         "split_gap", "split_topic", "hole_frame", "units",
                                         "reorder"})  # fmt: skip

    def _open(self, path: Path) -> Recording:
        from ftlog.converters.bags.backends.anyreader import RosbagsRecording  # noqa: PLC0415 - rosbags' AnyReader loads on use

        return RosbagsRecording(path)

    def _resolve(self, path: Path) -> tuple[Path, str | None]:
        """Return what to open for `path`, and a note when it is not `path` itself."""
        return path, None

    def read(self, path: Path, options: ReadOptions) -> Iterator[Trial]:
        """Yield the trials of a recording: F/T and pose streams found by their fields."""
        for trial in self.read_parts(path, options, parts=False):
            assert isinstance(trial, Trial)
            yield trial

    def read_parts(self, path: Path, options: ReadOptions, *, parts: bool = True) -> Iterator[Trial | Parts]:
        """Yield the trials of a recording as `read` does, a long one read whole as `Parts` (bounded)."""
        if options.time_source not in (None, *TIME_SOURCES):
            choices = ", ".join(TIME_SOURCES)
            raise OptionsError(f"--time-source {options.time_source!r}: choose one of {choices}")
        recording: Recording | None = None
        handed = False  # a trial in parts was handed out: the recording is its to close, once read
        path, redirected = self._resolve(path)
        try:
            recording = self._open(path)
            session = Session(path, recording, self.name)
            trials = session.trials(options, parts=parts)
            if options.hole_frame is not None:
                trials = session.relative_to_hole_frame(trials, options.hole_frame)
            for trial in trials:  # one trial at a time: each is written before the next is built
                if isinstance(trial, Parts):  # read as its sink takes them: damage said as here
                    trial.wrap(partial(self._guarded, path=path, recording=recording))
                    handed = True
                if redirected is not None:
                    note = partial(_noted, note=redirected)
                    yield trial.map(note) if isinstance(trial, Parts) else note(trial)
                else:
                    yield trial
                del trial  # not held while the next one is made
        except FtlogError:
            raise
        except Exception as exc:
            raise self._failed(exc, path, recording) from exc
        finally:
            if recording is not None and not handed:
                recording.close()

    def _guarded(self, parts: Iterator[Trial], path: Path, recording: Recording) -> Iterator[Trial]:
        """Yield the parts of a long trial, then close its recording (a caller may have read past it first).

        What goes wrong on the way is said as for a whole trial.
        """
        try:
            yield from parts
        except FtlogError:
            raise
        except Exception as exc:
            raise self._failed(exc, path, recording) from exc
        finally:
            recording.close()

    def _failed(self, exc: Exception, path: Path, recording: Recording | None) -> FtlogError:
        """Return the error to raise for an exception while reading: damage, or a bug of ftlog's."""
        read = recording.read if recording is not None else 0
        if is_damage(exc):
            return FormatError(
                f"{path}: damaged or unreadable {self.name} ({one_line(exc)}); "
                f"{read} messages were read before it, nothing was written"
            )
        return BugError(
            f"{path}: an ftlog bug while reading this {self.name} ({one_line(exc)}); nothing was "
            "written; run with --debug for the traceback and report it"
        )


def _noted(trial: Trial, note: str) -> Trial:
    """Return a trial with one more note."""
    trial.meta.source.notes.append(note)
    return trial


class Rosbag1Converter(_RosbagsConverter):
    """ROS 1 bag files (v2.0; uncompressed, bz2 or lz4 chunks)."""

    name: str = "rosbag1"
    suffixes: tuple[str, ...] = (".bag",)

    def _open(self, path: Path) -> Recording:
        try:
            return Ros1BulkRecording(path)
        except BulkUnavailable:  # unindexed or unusual: rosbags reads (or reindexes) it
            from ftlog.converters.bags.backends.anyreader import RosbagsRecording  # noqa: PLC0415

            return RosbagsRecording(path)

    def probe(self, path: Path) -> bool:
        """Return True for a file that starts with the ROS bag v2.0 magic."""
        return path.is_file() and _starts_with(path, ROSBAG1_MAGIC)


class Rosbag2Converter(_RosbagsConverter):
    """ROS 2 bag folders (metadata.yaml; sqlite3 or MCAP storage, split or compressed), bare .db3 files."""

    name: str = "rosbag2"
    suffixes: tuple[str, ...] = (".db3",)

    def _resolve(self, path: Path) -> tuple[Path, str | None]:
        """Return a .db3's bag folder when it lies in one (the whole bag is read, and said)."""
        bag = path.parent
        whole = path.is_file() and (bag / "metadata.yaml").is_file()
        if whole and path.name in map(str, _bag2_info(bag).get("relative_file_paths", [])):
            return bag, f"{path.name} is one file of the ROS 2 bag {bag}: read it whole"
        return path, None

    def _open(self, path: Path) -> Recording:
        if path.is_file():  # a bare .db3 with no bag folder around it: its own tables
            return Db3Recording(path)
        info = _bag2_info(path)
        files = [path / str(f) for f in info.get("relative_file_paths", [])]
        counts: dict[str, int] = {}  # what the metadata says each topic holds, to check against
        for entry in info.get("topics_with_message_count", []) or []:
            topic = str(entry["topic_metadata"]["name"])
            counts[topic] = counts.get(topic, 0) + int(entry.get("message_count", 0))
        plain = not info.get("compression_mode") and info.get("storage_identifier") == "mcap"
        if plain and files and all(f.suffix == ".mcap" and f.is_file() for f in files):
            try:
                return McapBulkRecording(files, counts)
            except BulkUnavailable:
                pass
        sqlite = not info.get("compression_mode") and info.get("storage_identifier") == "sqlite3"
        if sqlite and files and all(f.suffix == ".db3" and f.is_file() for f in files):
            return Db3Recording(files, counts)  # the files' own tables: no rosbags reader to open
        from ftlog.converters.bags.backends.anyreader import RosbagsRecording  # noqa: PLC0415

        return RosbagsRecording(path)

    def probe(self, path: Path) -> bool:
        """Return True for a folder with a rosbag2 metadata.yaml, or an SQLite file ending in .db3."""
        if path.is_file():
            return path.suffix.lower() == ".db3" and _starts_with(path, SQLITE_MAGIC)
        metadata = path / "metadata.yaml"
        if not path.is_dir() or not metadata.is_file():
            return False
        try:
            return "rosbag2_bagfile_information" in metadata.read_text(errors="replace")[:4096]
        except OSError:
            return False


class McapConverter(_RosbagsConverter):
    """Standalone MCAP files of ROS messages (ros1msg or ros2msg schemas)."""

    name: str = "mcap"
    suffixes: tuple[str, ...] = (".mcap",)

    def _open(self, path: Path) -> Recording:
        try:
            return McapBulkRecording([path])
        except BulkUnavailable:  # no summary, or other encodings: rosbags reads what it can
            from ftlog.converters.bags.backends.anyreader import RosbagsRecording  # noqa: PLC0415

            return RosbagsRecording(path)

    def probe(self, path: Path) -> bool:
        """Return True for a file that starts with the MCAP magic."""
        return path.is_file() and _starts_with(path, MCAP_MAGIC)


def _bag2_info(path: Path) -> dict[str, Any]:
    """Return the rosbag2_bagfile_information mapping of a ROS 2 bag's metadata.yaml."""
    metadata = path / "metadata.yaml"
    try:
        if metadata.stat().st_size > MAX_METADATA:
            raise FormatError(
                f"{metadata}: {metadata.stat().st_size:,} bytes, past the {MAX_METADATA:,} of any bag's"
            )
        text = metadata.read_text(errors="replace")
        if any(isinstance(event, yaml.AliasEvent) for event in yaml.parse(text)):
            raise FormatError(f"{metadata}: YAML aliases (*name) are refused: a bag's metadata has none")
        data = yaml.safe_load(text)
    except (OSError, yaml.YAMLError) as exc:
        raise FormatError(f"{path}: unreadable metadata.yaml ({one_line(exc)})") from exc
    info = data.get("rosbag2_bagfile_information") if isinstance(data, dict) else None
    if not isinstance(info, dict):
        raise FormatError(f"{path}: metadata.yaml has no rosbag2_bagfile_information")
    for name in info.get("relative_file_paths") or []:
        inside = (path / str(name)).resolve().is_relative_to(path.resolve())
        if not isinstance(name, str) or Path(name).is_absolute() or ".." in Path(name).parts or not inside:
            raise FormatError(f"{path}: metadata.yaml names the storage file {name!r} outside the bag folder")
    return info


def _starts_with(path: Path, magic: bytes) -> bool:
    try:
        with path.open("rb") as stream:
            return stream.read(len(magic)) == magic
    except OSError:
        return False


rosbag1_converter = Rosbag1Converter()
rosbag2_converter = Rosbag2Converter()
mcap_converter = McapConverter()

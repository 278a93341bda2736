"""Folders of recordings: walked into inputs, pose files paired, trial ids from stems, one topic each."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path

from ftlog.converters import registry
from ftlog.errors import OptionsError
from ftlog.store.dataset import INDEX, Dataset

# Files beside recordings that are no recordings: sidecars, docs, scripts; passed over quietly.
QUIET = {".json", ".yaml", ".yml", ".md", ".rst", ".py"}
# Endings shared with prose and other data: in folders, such files must pass a probe first.
WEAK_SUFFIXES = {".txt", ".dat", ".data"}
# Name endings of a wrench file and of the pose file recorded beside it.
WRENCH_WORDS = ("wrench", "wrenches", "ft", "forcetorque", "force_torque", "forces")
POSE_WORDS = ("pose", "poses", "orientation", "orientations", "position", "positions", "tf")


def walk(paths: Iterable[Path | str]) -> tuple[list[Path], list[str]]:
    """Expand folders into the files a converter claims; return (inputs, files passed over)."""
    inputs: list[Path] = []
    skipped: list[str] = []
    seen: set[tuple[int, int]] = set()
    for raw in paths:
        path = Path(raw)
        if not path.exists():
            raise OptionsError(f"{path}: no such file or folder")
        if path.is_file() or _is_folder_format(path):
            inputs.append(path)
            continue
        if not path.is_dir():
            raise OptionsError(f"{path}: not a file or folder ftlog reads (a FIFO or device?); give a file")
        _walk_folder(path, inputs, skipped, seen)
    return list(dict.fromkeys(inputs)), skipped


def _walk_folder(folder: Path, inputs: list[Path], skipped: list[str], seen: set[tuple[int, int]]) -> None:
    """Add the recordings below `folder`; a folder that is a recording (a ROS 2 bag) is one input."""
    try:
        info = folder.stat()
        children = sorted(folder.iterdir())
    except OSError as exc:
        skipped.append(f"{folder} (unreadable: {exc.strerror})")
        return
    if (info.st_dev, info.st_ino) in seen:
        return  # a link back to a folder already walked: once is enough (and no loop)
    seen.add((info.st_dev, info.st_ino))
    for child in children:
        if child.name.startswith("."):
            continue
        if child.is_dir():
            if _is_folder_format(child):
                inputs.append(child)
            else:
                _walk_folder(child, inputs, skipped, seen)
            continue
        if child.name == INDEX and Dataset.is_dataset(child.parent):
            continue
        if not child.is_file():
            skipped.append(f"{child} (not a regular file)")
            continue
        if child.stat().st_size == 0:
            skipped.append(f"{child} (empty)")
            continue
        if registry.claims(child) and (
            child.suffix.lower() not in WEAK_SUFFIXES or registry.recognized(child)
        ):
            inputs.append(child)
        elif child.suffix.lower() not in QUIET:
            skipped.append(str(child))


def _is_folder_format(path: Path) -> bool:
    """Return True for a folder that is one recording itself (e.g. a ROS 2 bag); an unreadable one is not."""
    try:
        return path.is_dir() and any(c.probe(path) for c in registry.converters().values())
    except OSError:
        return False  # the walk says why it passes the folder over


def _root(stem: str, words: Sequence[str]) -> str | None:
    for word in words:
        for sep in ("_", "-", "."):
            if stem.lower().endswith(sep + word):
                return stem[: -len(word) - 1]
    return None


def pair_pose_files(
    inputs: Sequence[Path], is_file: Callable[[Path], bool] = Path.is_file
) -> tuple[list[Path], dict[Path, Path]]:
    """Find pose files recorded beside wrench files ('x_wrench.csv' + 'x_orientations.csv').

    Return the inputs left to convert and, for each wrench file, its pose file.
    """
    pose_files: dict[tuple[Path, str], Path] = {}
    for path in inputs:
        root = _root(path.stem, POSE_WORDS)
        if root is not None and is_file(path):
            pose_files[(path.parent, root.lower())] = path
    pairs: dict[Path, Path] = {}
    for path in inputs:
        root = _root(path.stem, WRENCH_WORDS)
        if root is None:
            continue
        pose = pose_files.get((path.parent, root.lower()))
        text = registry.get("csv").suffixes
        if pose is not None and path.suffix.lower() in text and pose.suffix.lower() in text:
            pairs[path] = pose
    used = set(pairs.values())
    return [p for p in inputs if p not in used], pairs


def trial_ids(inputs: Sequence[Path], is_file: Callable[[Path], bool] = Path.is_file) -> list[str]:
    """Return the id base of each input: its stem (a folder's name), qualified where stems clash.

    Stems alike in different folders take their folders' names; in one folder (a bag and the lab's
    CSV export of it) the recording keeps the stem and the text file adds its ending ('push0-csv').
    """
    stems = [p.stem if is_file(p) else p.name for p in inputs]
    where: dict[str, set[Path]] = {}
    for path, stem in zip(inputs, stems, strict=True):
        where.setdefault(stem, set()).add(path.resolve().parent)
    ids = list(stems)
    for i, stem in enumerate(stems):
        if len(where[stem]) > 1:
            parts = inputs[i].resolve().parts
            ids[i] = "-".join([*parts[-3:-1], stem])
    text = registry.get("csv").suffixes
    same: dict[str, list[int]] = {}
    for i, name in enumerate(ids):
        same.setdefault(name, []).append(i)
    for name, indices in same.items():
        ranked = sorted(indices, key=lambda i: (inputs[i].suffix.lower() in text, i))
        for i in ranked[1:]:
            ids[i] = f"{name}-{inputs[i].suffix.lstrip('.').lower() or 'folder'}"
    return ids


def folder_topics(chosen: Mapping[str, str]) -> dict[str, str]:
    """Return the inputs whose F/T topic is not the one most bags of their folder chose, with that topic.

    A relay's copy may outnumber the driver's topic in one file of a folder: the folder's files
    are read with one topic wherever it exists. A tie changes nothing.
    """
    folders: dict[Path, Counter[str]] = {}
    for path, topic in chosen.items():
        folders.setdefault(Path(path).parent, Counter())[topic] += 1
    switch = {}
    for path, mine in chosen.items():
        votes = folders[Path(path).parent]
        if sum(votes.values()) < 2:
            continue
        (top, count), *rest = votes.most_common(2)
        if top != mine and not (rest and rest[0][1] == count):
            switch[path] = top
    return switch


__all__ = ["POSE_WORDS", "QUIET", "WEAK_SUFFIXES", "WRENCH_WORDS", "folder_topics", "pair_pose_files"]
__all__ += ["trial_ids", "walk"]

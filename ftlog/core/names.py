"""Trial ids turned into file names that stay inside the output folder: one rule for every writer."""

from __future__ import annotations

import hashlib
import re

_SAFE = re.compile(r"[A-Za-z0-9._+-]+")
_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]+")
MAX_STEM = 120  # characters of a name before its suffix; longer ids are cut and given a hash
RESERVED = frozenset({"index"})  # the dataset's own index.parquet


def safe_name(trial_id: str) -> str:
    """Return a file-name stem for `trial_id`: the id itself when it is safe, else a slug and a hash.

    A safe stem has no separator, no control byte, does not start with a dot (so it is never
    `.`, `..` or hidden), is not reserved and is at most MAX_STEM characters. Different ids give
    different stems (the hash is of the whole id).
    """
    if (
        _SAFE.fullmatch(trial_id)
        and not trial_id.startswith(".")
        and trial_id.lower() not in RESERVED
        and len(trial_id) <= MAX_STEM
    ):
        return trial_id
    slug = _UNSAFE.sub("_", trial_id).strip("._")[: MAX_STEM - 9] or "trial"
    digest = hashlib.sha1(trial_id.encode("utf-8", "surrogateescape"), usedforsecurity=False).hexdigest()[:8]
    return f"{slug}-{digest}"


def printable(text: str) -> str:
    r"""Return `text` as valid Unicode: the bytes of a file name that is no UTF-8 written as \xNN.

    Python keeps such bytes as surrogate escapes, which no Parquet string, JSON consumer or
    terminal takes; an id or a source path made from them is stored in this form instead.
    """
    if is_utf8(text):
        return text
    return text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


def is_utf8(text: str) -> bool:
    """Return True when `text` encodes as UTF-8 (a file name of other bytes holds surrogate escapes)."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


_USERINFO = re.compile(r"(?i)\b([a-z][a-z0-9+.-]*://)[^/\s@]*@")


def without_userinfo(text: str) -> str:
    """Return `text` with the user and password of every URL in it left out (http://u:pw@host -> http://host).

    A URL's password is for fetching it: what ftlog stores or prints names the URL without it.
    """
    return _USERINFO.sub(r"\1", text)


class NameBook:
    """The names given out in one run: each id gets its safe stem, made unique against the others."""

    def __init__(self) -> None:
        self._given: dict[str, str] = {}  # stem (lower case) -> id
        self._of: dict[str, str] = {}  # id -> stem

    def name(self, trial_id: str) -> str:
        """Return the stem for `trial_id`, the same one each time it is asked in this run."""
        if trial_id in self._of:
            return self._of[trial_id]
        stem = base = safe_name(trial_id)
        k = 1
        while stem.lower() in self._given:
            k += 1
            stem = f"{base}-{k}"
        self._given[stem.lower()] = trial_id
        self._of[trial_id] = stem
        return stem


__all__ = ["MAX_STEM", "NameBook", "is_utf8", "printable", "safe_name", "without_userinfo"]

"""Chunks decompressed within bounds: a chunk never unpacks to more than it declares, or than its file allows.

A bag's chunk says how large it is once decompressed; a hostile one claims 1 GiB in 17 KB. The
bound is the smallest of the declared size, MAX_RATIO times the compressed bytes and MAX_CHUNK,
and the decompressors stop there (they are never asked for more), so a bomb costs a bounded
amount of memory and time and is reported as damage.
"""

from __future__ import annotations

import bz2
import mmap
from collections.abc import Iterator
from typing import Any

import lz4.frame  # type: ignore[import-untyped]
import zstandard

MAX_RATIO = 256  # no real chunk compresses F/T data better than this (measured: ~3-20)
MAX_CHUNK = 256 << 20  # bytes one chunk may unpack to at the most (rosbag writes 768 KB, MCAP 4 MB)
PIECE = 16 << 20  # bytes decompressed at a time, straight into the chunk's buffer
RELEASE_FROM = 1 << 16  # bytes of a record copied out of a file mapping past which its pages are dropped


def bound(declared: int, compressed: int) -> int:
    """Return the most bytes a chunk of `compressed` bytes declaring `declared` may unpack to."""
    return max(0, min(declared, MAX_RATIO * max(compressed, 1) + 4096, MAX_CHUNK))


def inflate(compression: str, data: bytes, declared: int, where: str) -> bytes | bytearray:
    """Decompress `data` ('none', '', 'bz2', 'lz4' or 'zstd') to at most its bound; ValueError past it."""
    if compression in ("", "none"):
        return data
    cap = bound(declared, len(data))
    if compression == "bz2":
        pieces = _pieces(bz2.BZ2Decompressor(), data)
    elif compression == "lz4":
        pieces = _pieces(lz4.frame.LZ4FrameDecompressor(), data)
    elif compression == "zstd":
        reader = zstandard.ZstdDecompressor().stream_reader(data)
        pieces = iter(lambda: reader.read(PIECE), b"")
    else:
        msg = f"{where} has unknown compression {compression!r}"
        raise ValueError(msg)
    out = bytearray(min(declared, cap))  # one allocation of what it declares (pages filled as written)
    size = 0
    for piece in pieces:
        if size + len(piece) > cap:
            msg = (
                f"{where} unpacks to more than {cap:,} bytes (it declares {declared:,}, from {len(data):,} "
                "compressed): refused as damaged or hostile"
            )
            raise ValueError(msg)
        out[size : size + len(piece)] = piece
        size += len(piece)
    del out[size:]
    return out


def _pieces(decompressor: Any, data: bytes) -> Iterator[bytes]:  # noqa: ANN401 - bz2's or lz4's
    """Yield what `data` decompresses to, PIECE bytes at a time (never the whole output at once)."""
    piece = decompressor.decompress(data, max_length=PIECE)
    while piece:
        yield piece
        if decompressor.eof or (decompressor.needs_input and not piece):
            return
        piece = decompressor.decompress(b"", max_length=PIECE)


def release_all(mapped: mmap.mmap) -> None:
    """Drop every page of a read-only file mapping from this process (a few µs: unmapped ones are skipped).

    What was read from it was copied out; pages mapped around what was read (the kernel's
    read-around, index records) would otherwise stay counted in the process's memory.
    """
    release(mapped, 0, len(mapped))


def release(mapped: mmap.mmap, start: int, length: int) -> None:
    """Drop the pages of a read-only file mapping that were just copied out: RSS stays one chunk's."""
    if length < RELEASE_FROM or not hasattr(mmap, "MADV_DONTNEED"):
        return
    first = start - start % mmap.PAGESIZE
    try:
        mapped.madvise(mmap.MADV_DONTNEED, first, min(len(mapped), start + length) - first)
    except (OSError, ValueError):  # an odd mapping: the pages stay, nothing is wrong with the data
        return


__all__ = ["MAX_CHUNK", "MAX_RATIO", "bound", "inflate", "release", "release_all"]

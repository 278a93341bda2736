"""Chunks decompressed within bounds: a chunk never unpacks to more than it declares, or than its file allows.

A bag's chunk says how large it is once decompressed; a hostile one claims 1 GiB in 17 KB. The
bound is the smallest of the declared size, MAX_RATIO times the compressed bytes and MAX_CHUNK,
and the decompressors stop there (they are never asked for more), so a bomb costs a bounded
amount of memory and time and is reported as damage.
"""

from __future__ import annotations

import bz2
import mmap

import lz4.frame  # type: ignore[import-untyped]
import zstandard

MAX_RATIO = 256  # no real chunk compresses F/T data better than this (measured: ~3-20)
MAX_CHUNK = 1 << 30  # bytes one chunk may unpack to at the most, whatever it declares
RELEASE_FROM = 1 << 16  # bytes of a record copied out of a file mapping past which its pages are dropped


def bound(declared: int, compressed: int) -> int:
    """Return the most bytes a chunk of `compressed` bytes declaring `declared` may unpack to."""
    return max(0, min(declared, MAX_RATIO * max(compressed, 1) + 4096, MAX_CHUNK))


def inflate(compression: str, data: bytes, declared: int, where: str) -> bytes:
    """Decompress `data` ('none', '', 'bz2', 'lz4' or 'zstd') to at most its bound; ValueError past it."""
    if compression in ("", "none"):
        return data
    cap = bound(declared, len(data))
    if compression == "bz2":
        out = bz2.BZ2Decompressor().decompress(data, max_length=cap + 1)
    elif compression == "lz4":
        out = lz4.frame.LZ4FrameDecompressor().decompress(data, max_length=cap + 1)
    elif compression == "zstd":
        reader = zstandard.ZstdDecompressor().stream_reader(data)
        out = reader.read(cap + 1)
    else:
        msg = f"{where} has unknown compression {compression!r}"
        raise ValueError(msg)
    if len(out) > cap:
        msg = (
            f"{where} unpacks to more than {cap:,} bytes (it declares {declared:,}, from {len(data):,} "
            "compressed): refused as damaged or hostile"
        )
        raise ValueError(msg)
    return bytes(out)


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

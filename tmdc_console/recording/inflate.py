"""Bounded decompression of a log's chunks: never more bytes than the chunk declares.

Every bag the console reads goes through it -- its own recordings (:mod:`.reader`, :mod:`.mcapscan`)
and other teams' logs (:mod:`tmdc_console.logio.rosbag`) -- so it sits here, below both.

A log file's chunks (MCAP: zstd or lz4; ROS 1 bags: bz2 or lz4) say how large they are
uncompressed. A hostile file can say little and inflate to gigabytes (zeros compress a
thousand-fold and more), or say gigabytes. :func:`inflate` refuses a declared size above
:data:`MAX_CHUNK_BYTES` before it inflates anything, then decompresses in a stream that stops
one byte past the declared size: memory is the declared size, whatever the data holds.
"""

from __future__ import annotations

import bz2
from collections.abc import Callable
from typing import Protocol

import lz4.frame
import zstandard

#: bytes: the largest uncompressed chunk accepted. ROS 1 bags default to 768 KiB chunks, MCAP
#: writers to 1-4 MiB, the recorder to 256 KiB; a chunk holds at least one message, so a few
#: large images or point clouds fit with room to spare.
MAX_CHUNK_BYTES = 256 * 1024 * 1024
COMPRESSIONS = ("zstd", "lz4", "bz2")


class InflateError(ValueError):
    """A compressed chunk was refused: too large, larger than it says, or not what it says."""


class _Stream(Protocol):
    """The incremental decompressors of bz2 and lz4.frame (one stream or frame each)."""

    eof: bool
    needs_input: bool
    unused_data: bytes

    def decompress(self, data: bytes, max_length: int = -1) -> bytes: ...


_STREAMS: dict[str, Callable[[], _Stream]] = {"bz2": bz2.BZ2Decompressor, "lz4": lz4.frame.LZ4FrameDecompressor}


def inflate(data: bytes, compression: str, declared: int, limit: int = MAX_CHUNK_BYTES) -> bytes:
    """The ``declared`` bytes (uncompressed size) that ``data`` (compressed with
    ``compression``: "zstd", "lz4", "bz2" or "" for none) holds; concatenated frames or streams
    are read as one. Raises :class:`InflateError` if ``declared`` exceeds ``limit`` bytes, if the
    data inflates past ``declared`` (decompression stops there), or falls short of it."""
    if declared < 0 or declared > limit:
        raise InflateError(
            f"a {compression or 'plain'} chunk declares {declared:,} bytes uncompressed, over the {limit:,} byte limit"
        )
    if compression == "":
        out = bytes(data)
    elif compression == "zstd":
        out = _zstd(data, declared)
    elif compression in _STREAMS:
        out = _streams(data, _STREAMS[compression], declared)
    else:
        raise InflateError(f"unsupported chunk compression {compression!r}")
    if len(out) > declared:
        raise InflateError(
            f"a {compression} chunk inflates past the {declared:,} bytes it declares"
            " (a decompression bomb?); decompression was stopped there"
        )
    if len(out) < declared:
        raise InflateError(f"a {compression} chunk inflates to {len(out):,} bytes, not the {declared:,} it declares (damaged)")
    return out


def _zstd(data: bytes, declared: int) -> bytes:
    try:
        with zstandard.ZstdDecompressor().stream_reader(data, read_across_frames=True) as reader:
            out = bytearray()
            while len(out) <= declared:
                piece = reader.read(declared + 1 - len(out))
                if not piece:
                    break
                out += piece
    except zstandard.ZstdError as exc:
        raise InflateError(f"a zstd chunk does not decompress ({exc})") from None
    return bytes(out)


def _streams(data: bytes, make: Callable[[], _Stream], declared: int) -> bytes:
    out = bytearray()
    pending = data
    try:
        while pending and len(out) <= declared:
            stream = make()
            piece = stream.decompress(pending, max_length=declared + 1 - len(out))
            while piece:
                out += piece
                if stream.eof or stream.needs_input or len(out) > declared:
                    break
                piece = stream.decompress(b"", max_length=declared + 1 - len(out))
            if not stream.eof:
                break  # cut short (the size check says so), or stopped at the cap
            pending = stream.unused_data
    except (OSError, EOFError, RuntimeError, ValueError) as exc:  # bz2: OSError; lz4: RuntimeError
        raise InflateError(f"a chunk does not decompress ({type(exc).__name__}: {exc})") from None
    return bytes(out)

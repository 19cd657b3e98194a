"""Bounded decompression in front of rosbags' chunk readers (see :mod:`.inflate`).

rosbags inflates a chunk whole before it checks its size (MCAP), or never checks it (ROS 1),
so a small file can cost gigabytes of memory. Here:

- MCAP: rosbags' table of chunk decompressors (which it calls with the chunk's declared
  uncompressed size) gets :func:`.inflate.inflate` for zstd and lz4 (:func:`guard_mcap`);
- ROS 1: each chunk of an opened bag gets a decompressor bound to the uncompressed size its
  record header declares, read here (:func:`guard_ros1`), before any chunk is inflated;
- ROS 2 bags with compressed storage (whole files or single messages, zstd) are refused: rosbags
  inflates those without a bound and declares no size to check (:func:`compressed_storage`).
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

from .inflate import MAX_CHUNK_BYTES, InflateError, inflate


@functools.cache
def guard_mcap() -> None:
    """Make rosbags' MCAP reader inflate chunks with :func:`.inflate.inflate` (once per process)."""
    from rosbags.rosbag2 import storage_mcap  # noqa: PLC0415 - rosbags loads only when this runs

    for name in ("zstd", "lz4"):
        storage_mcap.DECOMPRESSORS[name] = functools.partial(_mcap_inflate, name)


def _mcap_inflate(compression: str, data: bytes, declared: int) -> bytes:
    return inflate(data, compression, declared, MAX_CHUNK_BYTES)


def guard_ros1(reader: Any) -> None:
    """Bind every chunk of the ROS 1 bags an opened ``AnyReader`` holds to the uncompressed size
    (bytes) its record header declares; a declared size over the limit is refused here, before
    any chunk is inflated. Other readers (ROS 2) are left alone."""
    from rosbags.rosbag1 import Reader as Reader1  # noqa: PLC0415 - rosbags loads only when this runs
    from rosbags.rosbag1.reader import Header, RecordType  # noqa: PLC0415 - rosbags loads only when this runs

    for bag in reader.readers:
        if not isinstance(bag, Reader1):
            continue
        with Path(bag.path).open("rb") as fh:
            for pos, chunk in list(bag.chunks.items()):
                fh.seek(pos)
                header = Header.read(fh, RecordType.CHUNK)
                compression = header.get_string("compression")
                declared = header.get_uint32("size")
                if declared > MAX_CHUNK_BYTES:
                    raise InflateError(
                        f"the {compression} chunk at byte {pos} declares {declared:,} bytes uncompressed,"
                        f" over the {MAX_CHUNK_BYTES:,} byte limit"
                    )
                bound = functools.partial(_ros1_inflate, "" if compression == "none" else compression, declared)
                bag.chunks[pos] = chunk._replace(decompressor=bound)


def _ros1_inflate(compression: str, declared: int, data: bytes) -> bytes:
    return inflate(data, compression, declared, MAX_CHUNK_BYTES)


def compressed_storage(folder: Path) -> str | None:
    """'file' or 'message' if the ROS 2 bag folder's metadata.yaml says its storage is
    compressed, else None (also for a metadata.yaml that cannot be read: rosbags says why)."""
    import yaml  # noqa: PLC0415 - PyYAML loads only when this runs

    from ..datafiles import parse_yaml  # noqa: PLC0415 - pulls in PyYAML: only when this runs

    try:
        doc = parse_yaml((folder / "metadata.yaml").read_text(encoding="utf-8"))
        info = doc["rosbag2_bagfile_information"]
        mode = str(info.get("compression_mode") or "").lower()
    except (OSError, ValueError, KeyError, TypeError, AttributeError, yaml.YAMLError):
        return None  # rosbags says what is wrong with it
    return mode if mode and mode != "none" else None

# cython: boundscheck=True, wraparound=True, annotation_typing=False
# (compiled as the Python it is: negative indices and annotations keep their Python meaning)
"""Crash-safe MCAP files: small chunks flushed as they close, and recovery of unfinished files.

A recording's MCAP is laid out so that a killed process leaves a file that loses at most the
chunk being filled (half a second of wall time, or ``chunk_bytes`` of messages):

- magic, header, then every schema and channel, flushed before the first message;
- chunks (zstd) each followed by its message indexes, written with one ``write`` and flushed
  as the chunk closes -- at ``chunk_bytes`` of messages or ``flush_s`` of wall time, whichever
  comes first, and on :meth:`ChunkedMcap.close_chunk` (the recorder's answer to a download of
  the live recording);
- on close, a metadata record, the data end, the summary (schemas, channels, statistics,
  chunk and metadata indexes), summary offsets, footer and magic;
- a write that fails (a full disk: OSError ENOSPC) ends the writing: nothing more is written,
  the chunk being filled is dropped, and :meth:`ChunkedMcap.close` cuts the torn write off
  (which frees the space it took) and closes the file after its last complete chunk -- or,
  when even the summary does not fit, leaves that clean prefix for :func:`~.mcapscan.recover_mcap`.

:func:`tail_for` builds the summary that makes a prefix a complete file; reading files back
(:func:`~.mcapscan.scan`, :func:`~.mcapscan.recover_mcap`) is :mod:`.mcapscan`'s. Records other than messages and message indexes are the
``mcap`` package's own (its records module); message records, the hot path, are built by the
caller as bytes (:data:`MESSAGE_HEADER`), checked against ``mcap`` in the tests.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import struct
import time
import zlib
from array import array
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

MAGIC = b"\x89MCAP0\r\n"
#: a message record before its data: opcode, record length, channel id, sequence, log time, publish time
MESSAGE_HEADER = struct.Struct("<BQHIQQ")
RECORD_HEAD = struct.Struct("<BQ")
CHUNK_FIXED = struct.Struct("<QQQI")  # start, end, uncompressed size, uncompressed crc
_MINDEX_HEAD = struct.Struct("<BQHI")  # opcode, length, channel id, records length
DEFAULT_CHUNK_BYTES = 256 * 1024  # ~1 s of a simulated flight's topics at 80 Hz
DEFAULT_FLUSH_S = 0.5  # wall time: a chunk never stays open longer than this (plus a few messages)
_CLOCK_EVERY = 8  # appends between looks at the clock
#: bytes of disk held in ``<file>.reserve`` beside a file being written, beyond what its summary
#: and the bag's metadata take: freed when a write fails, so a full disk still closes the file
RESERVE_MARGIN = 128 * 1024
_INDEX_BYTES_PER_CHANNEL = 24  # a chunk index's share per channel (offset entry) and its fixed part, rounded up


class McapScanError(ValueError):
    """The file is not an MCAP this module can read or recover."""


def _build(*records: Any) -> bytes:
    rb = RecordBuilder()
    for rec in records:
        rec.write(rb)
    return rb.end()


def message_index(channel_id: int, entries: np.ndarray | Sequence[tuple[int, int]]) -> bytes:
    """A message index record: (log time ns, offset in the chunk's records) per message."""
    body = np.asarray(entries, dtype="<u8").tobytes()
    return _MINDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 2 + 4 + len(body), channel_id, len(body)) + body


@dataclass
class McapContents:
    """What a scan of a (possibly unfinished) chunked MCAP found, up to ``valid_end`` bytes."""

    profile: str = ""
    library: str = ""
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    chunk_indexes: list[ChunkIndex] = field(default_factory=list)
    counts: dict[int, int] = field(default_factory=dict)  # channel id -> messages
    start_ns: int | None = None
    end_ns: int | None = None
    metadata: list[tuple[Metadata, MetadataIndex]] = field(default_factory=list)
    valid_end: int = 0  # bytes of the file that form complete records (data section)
    size: int = 0  # bytes the file had
    complete: bool = False  # the file already ends with a footer and magic
    tail_index: bytes = b""  # rebuilt message indexes of the last chunk (appended at valid_end)

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())


class RecordSet:
    """Where the messages of one kind of buffer sit: (channel id, offset in the buffer) per
    message record. The writer keeps the stamp (ns) and the offset in the chunk of each buffer
    of this kind added to the open chunk (``stamps``, ``offsets``: C arrays, one append each)
    and builds the message indexes from them with numpy when the chunk closes."""

    __slots__ = ("offsets", "records", "stamps")

    def __init__(self, records: Sequence[tuple[int, int]]) -> None:
        self.records = tuple(records)
        self.stamps = array("Q")
        self.offsets = array("Q")


class ChunkedMcap:
    """Write one MCAP file in small, flushed chunks (see the module doc). Not thread-safe."""

    def __init__(
        self,
        path: Path,
        profile: str,
        library: str,
        *,
        compression: bool = True,
        chunk_bytes: int = DEFAULT_CHUNK_BYTES,
        flush_s: float = DEFAULT_FLUSH_S,
    ) -> None:
        self.path = Path(path)
        # unbuffered: each write goes to the file whole or fails, no bytes left behind in a buffer
        self._fh: BinaryIO | None = self.path.open("xb", buffering=0)
        # held while writing: recovery leaves a locked (live) file alone; a killed process holds none
        fcntl.flock(self._fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        self._profile, self._library = profile, library
        self._compress = zstandard.ZstdCompressor(level=1).compress if compression else None
        self._compression = "zstd" if compression else ""
        self._limit, self._flush_s = chunk_bytes, flush_s
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._chunk_indexes: list[ChunkIndex] = []
        self._counts: dict[int, int] = {}
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        self._bufs: list[bytes | bytearray] = []
        self._active: list[RecordSet] = []  # record sets with marks in the open chunk
        self._t0: int | None = None  # first and last stamp in the open chunk
        self._t1 = 0
        self._size = 0
        self._deadline = time.monotonic() + flush_s
        self._countdown = _CLOCK_EVERY
        self._started = False
        self.chunks_written = 0
        self._good_end = 0  # bytes of the file written whole: the end of the last complete record
        #: the write that failed (nothing is written after it), or None
        self.write_error: OSError | None = None
        #: False when a failed file could not be closed with its summary (left for recover_mcap)
        self.summary_written = False
        self._reserve_path = self.path.with_name(self.path.name + ".reserve")
        self._reserved = 0

    # ---- set-up -------------------------------------------------------------------------
    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        sid = len(self._schemas) + 1
        self._schemas[sid] = Schema(id=sid, name=name, encoding=encoding, data=data)
        return sid

    def add_channel(self, topic: str, schema_id: int, message_encoding: str, metadata: dict[str, str]) -> int:
        cid = len(self._channels) + 1
        self._channels[cid] = Channel(
            id=cid, topic=topic, message_encoding=message_encoding, schema_id=schema_id, metadata=dict(metadata)
        )
        self._counts[cid] = 0
        return cid

    def start(self) -> None:
        """Magic, header, schemas and channels, on disk before any message."""
        head = _build(Header(profile=self._profile, library=self._library), *self._schemas.values(), *self._channels.values())
        self._write(MAGIC + head)
        self._started = True
        self._reserve(self._tail_bound())

    def _write(self, data: bytes) -> None:
        """Write ``data`` whole after the last good byte; an OSError ends the writing for good."""
        if self.write_error is not None:
            raise OSError(self.write_error.errno, f"not written after an earlier failure: {self.write_error.strerror}")
        try:
            self._write_all(data)
        except OSError as exc:
            self.write_error = exc
            raise
        self._good_end += len(data)

    def _write_all(self, data: bytes) -> None:
        assert self._fh is not None
        view = memoryview(data)
        while view:
            n = self._fh.write(view)
            view = view[n:]

    # ---- the hot path -------------------------------------------------------------------
    def append(self, ns: int, records: RecordSet, buf: bytes | bytearray) -> None:
        """Add message records (``buf``, built by the caller) stamped ``ns``; ``records`` says
        where in ``buf`` each message record starts and on which channel."""
        stamps = records.stamps
        if not stamps:
            self._active.append(records)
        stamps.append(ns)
        records.offsets.append(self._size)
        self._bufs.append(buf)
        self._size += len(buf)
        if self._t0 is None or ns < self._t0:
            self._t0 = ns
        if ns > self._t1:
            self._t1 = ns
        self._countdown -= 1
        if self._size >= self._limit:
            self.close_chunk()
        elif self._countdown <= 0:  # the clock, every few messages: it costs more than the rest
            self._countdown = _CLOCK_EVERY
            if time.monotonic() >= self._deadline:
                self.close_chunk()

    def close_chunk(self) -> None:
        """Compress the open chunk and write it with its message indexes, then flush."""
        self._deadline = time.monotonic() + self._flush_s
        if not self._bufs:
            return
        data = b"".join(self._bufs)
        t0, t1 = self._t0, self._t1
        assert t0 is not None
        counts = dict.fromkeys(self._counts, 0)
        index = _chunk_index(self._active, counts)
        self._bufs, self._active, self._size, self._t0, self._t1 = [], [], 0, None, 0
        blob, ci = _chunk_blob(self._good_end, data, index, t0, t1, self._compress, self._compression)
        self._write(blob)  # a chunk that fails to write is dropped whole: nothing of it is counted
        for cid, n in counts.items():
            self._counts[cid] += n
        self._start_ns = t0 if self._start_ns is None else min(self._start_ns, t0)
        self._end_ns = t1 if self._end_ns is None else max(self._end_ns, t1)
        self._chunk_indexes.append(ci)
        self.chunks_written += 1
        if self._tail_bound() > self._reserved - RESERVE_MARGIN // 2:
            self._reserve(self._tail_bound())

    def _tail_bound(self) -> int:
        """Bytes the summary, metadata and the bag's metadata.yaml take at most now (an upper bound)."""
        per_chunk = 100 + _INDEX_BYTES_PER_CHANNEL * len(self._channels)
        head = sum(len(s.data) + 64 for s in self._schemas.values()) + 256 * len(self._channels)
        return 2 * head + per_chunk * len(self._chunk_indexes) + 32 * 1024

    def _reserve(self, need: int) -> None:
        """Hold ``need`` + :data:`RESERVE_MARGIN` bytes of disk in the reserve file; a disk too full
        for that is a failed write (the file is closed while the reserve still covers it)."""
        want = need + RESERVE_MARGIN
        if want <= self._reserved:
            return
        try:
            with self._reserve_path.open("ab", buffering=0) as fh:
                fh.write(bytes(want - self._reserved))
                os.fsync(fh.fileno())
        except OSError as exc:
            self.write_error = exc
            raise
        self._reserved = want

    def _release_reserve(self) -> None:
        with contextlib.suppress(OSError):
            self._reserve_path.unlink()
        self._reserved = 0

    # ---- the end ------------------------------------------------------------------------
    @property
    def counts(self) -> dict[int, int]:
        """Messages per channel id so far (closed chunks and the open one)."""
        n = dict(self._counts)
        for rs in self._active:
            for cid, _ in rs.records:
                n[cid] += len(rs.stamps)
        return n

    @property
    def time_range(self) -> tuple[int | None, int | None]:
        """(first, last) message stamp in closed chunks (ns)."""
        return self._start_ns, self._end_ns

    @property
    def closed(self) -> bool:
        return self._fh is None

    def close(self, metadata: dict[str, dict[str, str]] | None = None) -> McapContents:
        """Last chunk, metadata records, summary, footer; the file is complete after this."""
        if self._fh is None:
            raise McapScanError(f"{self.path}: already closed")
        try:
            if not self._started:
                self.start()
            self.close_chunk()
        except OSError:
            if self.write_error is None:
                raise
        if self.write_error is not None:
            return self._close_after_failure(metadata or {})
        contents = self._contents()
        try:
            self._write(tail_for(contents, metadata or {}))
        except OSError:
            return self._close_after_failure(metadata or {})
        self.summary_written = True
        self._fh.close()
        self._fh = None
        self._release_reserve()
        return contents

    def _contents(self) -> McapContents:
        """What the file holds up to its last complete record."""
        return McapContents(
            profile=self._profile,
            library=self._library,
            schemas=self._schemas,
            channels=self._channels,
            chunk_indexes=self._chunk_indexes,
            counts=dict(self._counts),
            start_ns=self._start_ns,
            end_ns=self._end_ns,
            valid_end=self._good_end,
        )

    def _close_after_failure(self, metadata: dict[str, dict[str, str]]) -> McapContents:
        """After a failed write: cut the file at its last complete record (the torn write's space
        is free again), drop the open chunk, and write the summary there. If even that fails the
        file stays cut there -- a clean prefix :func:`recover_mcap` closes -- and
        :attr:`summary_written` stays False. The handle is closed (and its lock released) either way."""
        assert self._fh is not None
        if self._bufs:
            _chunk_index(self._active, dict.fromkeys(self._counts, 0))  # clears the record sets' marks
            self._bufs, self._active, self._size, self._t0, self._t1 = [], [], 0, None, 0
        contents = self._contents()
        fd = self._fh.fileno()
        self._release_reserve()  # the room for the summary
        try:
            os.ftruncate(fd, self._good_end)
            if self._started:
                self._fh.seek(self._good_end)
                self._write_all(tail_for(contents, metadata))
                os.fsync(fd)
                self.summary_written = True
        except OSError:
            with contextlib.suppress(OSError):
                os.ftruncate(fd, self._good_end)
        finally:
            self._fh.close()
            self._fh = None
        return contents

    def abandon(self) -> None:
        """Close the file handle without finishing (what a crash leaves)."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None
        self._release_reserve()


def _chunk_index(active: Sequence[RecordSet], counts: dict[int, int]) -> dict[int, np.ndarray]:
    """The open chunk's message index entries per channel id -- (stamp ns, offset) rows in file
    order -- from the marks of the record sets ``active`` in it, which it clears; adds each
    channel's messages to ``counts``. All in numpy: a chunk holds ~1,300 messages."""
    cids, stamps, offsets = [], [], []
    for rs in active:
        s, o = np.frombuffer(rs.stamps, np.uint64), np.frombuffer(rs.offsets, np.uint64)
        rec = np.array(rs.records, np.uint64).reshape(-1, 2)
        cids.append(np.repeat(rec[:, 0], len(s)))
        stamps.append(np.tile(s, len(rec)))
        offsets.append((rec[:, 1:] + o).ravel())  # record k of mark j at offsets[j] + rel[k]
        rs.stamps, rs.offsets = array("Q"), array("Q")
    cid, stamp, offset = np.concatenate(cids), np.concatenate(stamps), np.concatenate(offsets)
    # a channel fed by several kinds of buffer (Recorder.call's and its own) gets its entries in file order
    order = np.lexsort((offset, cid))
    cid, rows = cid[order], np.column_stack((stamp[order], offset[order]))
    ids, starts, n = np.unique(cid, return_index=True, return_counts=True)
    index = {}
    for c, a, k in zip(ids.tolist(), starts.tolist(), n.tolist(), strict=True):
        index[c] = rows[a : a + k]
        counts[c] += k
    return index


def _chunk_blob(
    offset: int, data: bytes, index: dict[int, np.ndarray], t0: int, t1: int, compress: Any, compression: str
) -> tuple[bytes, ChunkIndex]:
    """A chunk record (at file ``offset``) and its message indexes, and its chunk index."""
    packed = compress(data) if compress is not None else data
    chunk = _build(
        Chunk(
            message_start_time=t0,
            message_end_time=t1,
            uncompressed_size=len(data),
            uncompressed_crc=0,  # not computed (as rosbags writes): the record lengths catch a torn write
            compression=compression,
            data=packed,
        )
    )
    parts = [chunk]
    offsets: dict[int, int] = {}
    pos = offset + len(chunk)
    for cid in sorted(index):
        rec = message_index(cid, index[cid])
        offsets[cid] = pos
        pos += len(rec)
        parts.append(rec)
    ci = ChunkIndex(
        message_start_time=t0,
        message_end_time=t1,
        chunk_start_offset=offset,
        chunk_length=len(chunk),
        message_index_offsets=offsets,
        message_index_length=pos - offset - len(chunk),
        compression=compression,
        compressed_size=len(packed),
        uncompressed_size=len(data),
    )
    return b"".join(parts), ci


def tail_for(c: McapContents, metadata: dict[str, dict[str, str]]) -> bytes:
    """Everything after the data section's last complete record that makes ``c`` a complete
    MCAP: rebuilt message indexes of the last chunk (if any), metadata records, data end,
    summary, summary offsets, footer, magic. Offsets assume it is written at ``c.valid_end``."""
    out = bytearray(c.tail_index)
    md_indexes = [mi for _, mi in c.metadata]
    for name, entries in metadata.items():
        rec = _build(Metadata(name=name, metadata=dict(entries)))
        md_indexes.append(MetadataIndex(offset=c.valid_end + len(out), length=len(rec), name=name))
        out += rec
    out += _build(DataEnd(data_section_crc=0))
    summary_start = c.valid_end + len(out)
    summary = RecordBuilder()
    offsets: list[SummaryOffset] = []

    def group(opcode: Opcode, records: list[Any]) -> None:
        if not records:
            return
        start = summary.count
        for rec in records:
            rec.write(summary)
        offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + start, group_length=summary.count - start))

    group(Opcode.SCHEMA, list(c.schemas.values()))
    group(Opcode.CHANNEL, list(c.channels.values()))
    stats = Statistics(
        message_count=c.message_count,
        schema_count=len(c.schemas),
        channel_count=len(c.channels),
        attachment_count=0,
        metadata_count=len(md_indexes),
        chunk_count=len(c.chunk_indexes),
        message_start_time=c.start_ns or 0,
        message_end_time=c.end_ns or 0,
        channel_message_counts={cid: n for cid, n in sorted(c.counts.items())},
    )
    group(Opcode.STATISTICS, [stats])
    group(Opcode.CHUNK_INDEX, list(c.chunk_indexes))
    group(Opcode.METADATA_INDEX, md_indexes)
    offset_start = summary_start + summary.count
    for so in offsets:
        so.write(summary)
    data = summary.end()
    crc = zlib.crc32(data)
    crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, offset_start), crc)
    out += data
    out += _build(Footer(summary_start=summary_start, summary_offset_start=offset_start, summary_crc=crc))
    out += MAGIC
    return bytes(out)


# ---- reading a prefix ------------------------------------------------------------------------

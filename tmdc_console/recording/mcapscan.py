"""Reading back the console's MCAP files (:mod:`.mcapfile` writes them): :func:`scan` reads any
prefix of such a file (or of another chunked, indexed MCAP) without decompressing more than its
last chunk, and :func:`recover_mcap` cuts an unfinished file at its last complete chunk and
closes it in place. Not compiled: it runs once per file, not per message."""

from __future__ import annotations

import io
import os
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, ChunkIndex, Header, Metadata, MetadataIndex, Schema

from .inflate import InflateError, inflate
from .mcapfile import CHUNK_FIXED, MAGIC, MESSAGE_HEADER, RECORD_HEAD, McapContents, McapScanError, message_index, tail_for


@dataclass
class _ChunkHead:
    """A chunk record's fixed fields; its data stays in the file (at ``data_at``)."""

    message_start_time: int
    message_end_time: int
    uncompressed_size: int
    uncompressed_crc: int
    compression: str
    compressed_size: int
    data_at: int

    @classmethod
    def read(cls, fh: BinaryIO, pos: int) -> _ChunkHead:
        fh.seek(pos + 9)
        t0, t1, size, crc = CHUNK_FIXED.unpack(fh.read(CHUNK_FIXED.size))
        (n,) = struct.unpack("<I", fh.read(4))
        compression = fh.read(n).decode()
        (csize,) = struct.unpack("<Q", fh.read(8))
        return cls(t0, t1, size, crc, compression, csize, fh.tell())


def _index_chunk(fh: BinaryIO, chunk: _ChunkHead) -> dict[int, list[tuple[int, int]]]:
    """Message indexes of a chunk, from its records."""
    size = fh.seek(0, io.SEEK_END)
    if chunk.data_at + chunk.compressed_size > size:
        raise McapScanError("a chunk's compressed data runs past the end of the file")
    fh.seek(chunk.data_at)
    raw = fh.read(chunk.compressed_size)
    try:  # the declared size checked first, the decompression stopped past it
        data = inflate(raw, chunk.compression, chunk.uncompressed_size)
    except InflateError as exc:
        raise McapScanError(f"a chunk was refused: {exc}") from None
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise McapScanError("a chunk's data does not match its checksum")
    index: dict[int, list[tuple[int, int]]] = {}
    pos = 0
    while pos < len(data):
        op, length = RECORD_HEAD.unpack_from(data, pos)
        if op == Opcode.MESSAGE:
            _, _, cid, _, log_time, _ = MESSAGE_HEADER.unpack_from(data, pos)
            index.setdefault(cid, []).append((log_time, pos))
        pos += 9 + length
    if pos != len(data):
        raise McapScanError("a chunk's records overrun its data")
    return index


def scan(fh: BinaryIO, size: int | None = None) -> McapContents:
    """Read the records of an MCAP's first ``size`` bytes (default: all of it) up to the last
    complete chunk; see :class:`McapContents`. Only the last chunk is decompressed (to rebuild
    its message indexes, which an interrupted write may have cut)."""
    fh.seek(0, io.SEEK_END)
    end = fh.tell() if size is None else size
    c = McapContents(size=end)
    fh.seek(0)
    if fh.read(len(MAGIC)) != MAGIC:
        raise McapScanError("not an MCAP file (bad magic)")
    pos = len(MAGIC)
    last_chunk: tuple[int, _ChunkHead, int] | None = None  # (offset, chunk, end of the chunk record)
    pending: dict[int, int] = {}  # message index offsets following the last chunk
    pending_counts: dict[int, int] = {}
    c.valid_end = pos
    data_end = False

    def commit_chunk() -> None:
        nonlocal last_chunk, pending, pending_counts
        if last_chunk is None:
            return
        off, ch, chunk_end = last_chunk
        c.chunk_indexes.append(
            ChunkIndex(
                message_start_time=ch.message_start_time,
                message_end_time=ch.message_end_time,
                chunk_start_offset=off,
                chunk_length=chunk_end - off,
                message_index_offsets=dict(pending),
                message_index_length=c.valid_end - chunk_end,
                compression=ch.compression,
                compressed_size=ch.compressed_size,
                uncompressed_size=ch.uncompressed_size,
            )
        )
        for cid, n in pending_counts.items():
            c.counts[cid] = c.counts.get(cid, 0) + n
        if pending_counts:
            c.start_ns = ch.message_start_time if c.start_ns is None else min(c.start_ns, ch.message_start_time)
            c.end_ns = ch.message_end_time if c.end_ns is None else max(c.end_ns, ch.message_end_time)
        last_chunk, pending, pending_counts = None, {}, {}

    while pos + 9 <= end:
        fh.seek(pos)
        op, length = RECORD_HEAD.unpack(fh.read(9))
        rec_end = pos + 9 + length
        if rec_end > end:
            break  # cut mid-record: everything from here is lost
        if op == Opcode.MESSAGE_INDEX:
            if last_chunk is None:
                raise McapScanError(f"a message index at byte {pos} follows no chunk")
            cid, rec_len = struct.unpack("<HI", fh.read(6))
            pending[cid] = pos
            pending_counts[cid] = rec_len // 16
            c.valid_end = rec_end
            pos = rec_end
            continue
        commit_chunk()
        if op in (Opcode.DATA_END, Opcode.FOOTER):
            data_end = True
            break
        if op == Opcode.CHUNK:
            last_chunk = (pos, _ChunkHead.read(fh, pos), rec_end)
            c.valid_end = pos = rec_end
            continue
        body = ReadDataStream(io.BytesIO(fh.read(length)))
        if op == Opcode.HEADER:
            h = Header.read(body)
            c.profile, c.library = h.profile, h.library
        elif op == Opcode.SCHEMA:
            s = Schema.read(body)
            c.schemas[s.id] = s
        elif op == Opcode.CHANNEL:
            ch = Channel.read(body)
            c.channels[ch.id] = ch
            c.counts.setdefault(ch.id, 0)
        elif op == Opcode.METADATA:
            md = Metadata.read(body)
            c.metadata.append((md, MetadataIndex(offset=pos, length=9 + length, name=md.name)))
        elif op == Opcode.MESSAGE:
            raise McapScanError(f"a message outside chunks at byte {pos}: only chunked files are handled")
        # attachments and others: kept in the prefix as they are, not indexed
        c.valid_end = rec_end
        pos = rec_end
    if last_chunk is not None:
        # the last chunk: its indexes may be cut short, so rebuild them from its records
        off, ch, chunk_end = last_chunk
        try:
            index = _index_chunk(fh, ch)
        except (McapScanError, zstandard.ZstdError, struct.error):
            c.valid_end = off  # a chunk that does not check out is dropped whole
            last_chunk = None
        else:
            c.valid_end = chunk_end
            tail = []
            pending, pending_counts = {}, {}
            p = chunk_end
            for cid in sorted(index):
                rec = message_index(cid, index[cid])
                pending[cid] = p
                pending_counts[cid] = len(index[cid])
                p += len(rec)
                tail.append(rec)
            c.tail_index = b"".join(tail)
            valid = c.valid_end
            c.valid_end = p
            commit_chunk()
            c.valid_end = valid
    c.complete = data_end and _ends_complete(fh, end)
    if not c.profile:
        raise McapScanError("no MCAP header record")
    return c


def _ends_complete(fh: BinaryIO, end: int) -> bool:
    if end < 2 * len(MAGIC) + 9:
        return False
    fh.seek(end - len(MAGIC))
    return fh.read(len(MAGIC)) == MAGIC


def recover_mcap(path: Path, metadata: dict[str, dict[str, str]] | None = None) -> McapContents:
    """Close an unfinished MCAP in place: cut it after its last complete chunk and append the
    summary. Returns what it holds; raises :class:`McapScanError` if it cannot be read."""
    with path.open("r+b") as fh:
        c = scan(fh)
        if c.complete:
            return c
        tail = tail_for(c, metadata or {})
        fh.truncate(c.valid_end)
        fh.seek(c.valid_end)
        fh.write(tail)
        fh.flush()
        os.fsync(fh.fileno())
    return c

"""Decompression bombs as real log files: an MCAP (ros2 profile, indexed) or a ROS 1 bag whose
one chunk declares a small uncompressed size (or a huge one) and inflates to gigabytes of
zeros. Built from a few repeated compressed frames, so a few MB on disk and no gigabyte in
the test's own memory."""

from __future__ import annotations

import bz2
import struct
from pathlib import Path

import lz4.frame
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.records import Channel, Chunk, ChunkIndex, Header, MessageIndex, Schema
from rosbags.rosbag1 import Reader as Reader1
from rosbags.rosbag1 import Writer as Writer1
from rosbags.typesys import Stores, get_typestore

from tmdc_console.recording.mcapfile import MAGIC, McapContents, tail_for

GIB = 1 << 30
MIB = 1 << 20
POSE_TOPIC = "/mavros/local_position/pose"
POSE_TYPE = "geometry_msgs/msg/PoseStamped"
_BZ2_BLOCK = 900_000  # bytes of zeros per bz2 stream (one block)


def zeros(compression: str, size: int) -> bytes:
    """``size`` bytes of zeros (rounded up to a block), compressed: frames or streams repeated."""
    if compression == "zstd":
        frame = zstandard.ZstdCompressor(level=3).compress(bytes(16 * MIB))
        return frame * -(-size // (16 * MIB))
    if compression == "lz4":
        c = lz4.frame.LZ4FrameCompressor(block_size=lz4.frame.BLOCKSIZE_MAX4MB, block_linked=False, content_checksum=False)
        head = c.begin()
        block = c.compress(bytes(16 * MIB))  # independent blocks: the same bytes every time
        return head + block * -(-size // (16 * MIB)) + c.flush()
    if compression == "bz2":
        return bz2.compress(bytes(_BZ2_BLOCK)) * -(-size // _BZ2_BLOCK)
    raise ValueError(compression)


def inflated_size(data: bytes, compression: str) -> int:
    """Bytes ``data`` inflates to, counted in a stream (16 MiB at a time, nothing kept)."""
    n = 0
    if compression == "zstd":
        with zstandard.ZstdDecompressor().stream_reader(data, read_across_frames=True) as r:
            while piece := r.read(16 * MIB):
                n += len(piece)
        return n
    pending = data
    while pending:
        d = bz2.BZ2Decompressor() if compression == "bz2" else lz4.frame.LZ4FrameDecompressor()
        piece = d.decompress(pending, max_length=16 * MIB)
        while piece:
            n += len(piece)
            piece = b"" if d.eof else d.decompress(b"", max_length=16 * MIB)
        pending = d.unused_data
    return n


def _build(*records: object) -> bytes:
    rb = RecordBuilder()
    for rec in records:
        rec.write(rb)  # type: ignore[attr-defined]
    return rb.end()


def mcap_with_chunks(path: Path, compression: str, payloads: list[tuple[bytes, int]]) -> Path:
    """A bare ros2 MCAP with a pose channel and one chunk per (compressed data, declared
    uncompressed size in bytes), each indexed as holding one pose message."""
    msgdef, _ = get_typestore(Stores.ROS2_HUMBLE).generate_msgdef(POSE_TYPE, ros_version=2)
    schema = Schema(id=1, name=POSE_TYPE, encoding="ros2msg", data=msgdef.encode())
    channel = Channel(id=1, topic=POSE_TOPIC, message_encoding="cdr", schema_id=1, metadata={})
    out = bytearray(MAGIC + _build(Header(profile="ros2", library="bomb"), schema, channel))
    indexes = []
    for k, (data, declared) in enumerate(payloads):
        t = 1_000_000_000 + k * 10_000_000
        offset = len(out)
        chunk = _build(
            Chunk(
                message_start_time=t,
                message_end_time=t,
                uncompressed_size=declared,
                uncompressed_crc=0,
                compression=compression,
                data=data,
            )
        )
        out += chunk
        mindex = _build(MessageIndex(channel_id=1, records=[(t, 0)]))
        indexes.append(
            ChunkIndex(
                message_start_time=t,
                message_end_time=t,
                chunk_start_offset=offset,
                chunk_length=len(chunk),
                message_index_offsets={1: len(out)},
                message_index_length=len(mindex),
                compression=compression,
                compressed_size=len(data),
                uncompressed_size=declared,
            )
        )
        out += mindex
    contents = McapContents(
        profile="ros2",
        library="bomb",
        schemas={1: schema},
        channels={1: channel},
        chunk_indexes=indexes,
        counts={1: len(payloads)},
        start_ns=1_000_000_000,
        end_ns=1_000_000_000 + (len(payloads) - 1) * 10_000_000,
        valid_end=len(out),
    )
    path.write_bytes(bytes(out) + tail_for(contents, {}))
    return path


def ros1_bomb(path: Path, compression: str, data: bytes, declared: int | None = None) -> Path:
    """A ROS 1 bag of a few pose messages in one ``compression`` chunk (bz2 or lz4), whose data
    is then replaced by ``data``; ``declared``: the uncompressed size its header then says
    (bytes; default: that of the messages written)."""
    ts = get_typestore(Stores.ROS1_NOETIC)
    cls = ts.types[POSE_TYPE]
    h = ts.types["std_msgs/msg/Header"]
    p, q = ts.types["geometry_msgs/msg/Point"], ts.types["geometry_msgs/msg/Quaternion"]
    pose = ts.types["geometry_msgs/msg/Pose"]
    tmp = path.with_suffix(".tmp.bag")
    w = Writer1(tmp)
    w.set_compression(Writer1.CompressionFormat.BZ2 if compression == "bz2" else Writer1.CompressionFormat.LZ4)
    w.open()
    conn = w.add_connection(POSE_TOPIC, POSE_TYPE, typestore=ts)
    for k in range(5):
        t = 1_000_000_000 + k * 20_000_000
        stamp = ts.types["builtin_interfaces/msg/Time"](sec=1, nanosec=k * 20_000_000)
        msg = cls(
            header=h(seq=k, stamp=stamp, frame_id="map"),
            pose=pose(position=p(x=0.0, y=0.0, z=0.0), orientation=q(x=0.0, y=0.0, z=0.0, w=1.0)),
        )
        w.write(conn, t, ts.serialize_ros1(msg, POSE_TYPE))
    w.close()
    with Reader1(tmp) as r:
        assert len(r.chunks) == 1, "one chunk"
        ((pos, chunk),) = r.chunks.items()
    raw = tmp.read_bytes()
    tmp.unlink()
    head = bytearray(raw[: chunk.datapos - 4])
    if declared is not None:
        at = head.index(b"size=", pos) + 5
        head[at : at + 4] = struct.pack("<I", declared)
    at = raw.index(b"index_pos=") + 10
    (index_pos,) = struct.unpack_from("<Q", raw, at)
    head[at : at + 8] = struct.pack("<Q", index_pos + len(data) - chunk.datasize)
    path.write_bytes(bytes(head) + struct.pack("<I", len(data)) + data + raw[chunk.datapos + chunk.datasize :])
    return path

"""Cut real ULogs for the truncation tests: keep every definition, parameter and subscription,
and only the data messages in a time window (s from the first ``vehicle_local_position``
sample), of chosen topics, or just one of a topic. The result is a valid ULog (what a logger
stopped or started at that time would have written), read back by pyulog like any other.

ULog layout (the format's documentation): a 16-byte header, then messages of uint16 size, uint8
type and the payload; 'A' subscribes ``msg_id`` to a topic name (uint8 multi_id, uint16 msg_id,
name), 'D' is data (uint16 msg_id, then the fields, timestamp first in every PX4 topic).
"""

from __future__ import annotations

import struct
from pathlib import Path

HEADER = 16
POSE = "vehicle_local_position"


def _messages(data: bytes):  # iterator of (offset, end, type, payload)
    pos = HEADER
    while pos + 3 <= len(data):
        size, kind = struct.unpack_from("<HB", data, pos)
        end = pos + 3 + size
        if end > len(data):
            return
        yield pos, end, chr(kind), data[pos + 3 : end]
        pos = end


def pose_start_us(data: bytes) -> int:
    """The first position sample's timestamp (us): t = 0 of the tests' times."""
    names: dict[int, str] = {}
    for _, _, kind, payload in _messages(data):
        if kind == "A":
            names[struct.unpack_from("<H", payload, 1)[0]] = payload[3:].decode()
        elif kind == "D" and names.get(struct.unpack_from("<H", payload, 0)[0]) == POSE:
            return struct.unpack_from("<Q", payload, 2)[0]
    raise ValueError("no vehicle_local_position sample")


def cut_ulog(
    src: Path,
    dst: Path,
    start: float | None = None,
    end: float | None = None,
    drop: tuple[str, ...] = (),
    single: tuple[str, ...] = (),
    shift: dict[str, float] | None = None,
) -> Path:
    """Write ``dst``: ``src`` with the data messages outside [start, end] (s from the first
    position sample), of the topics in ``drop``, and all but the first of each topic in
    ``single`` left out; ``shift``: topic -> s added to its timestamps ("*": every topic, a
    clock offset). Everything else is copied byte for byte."""
    shift = shift or {}
    data = src.read_bytes()
    t0 = pose_start_us(data)
    lo = None if start is None else t0 + start * 1e6
    hi = None if end is None else t0 + end * 1e6
    names: dict[int, str] = {}
    seen: set[str] = set()
    out = bytearray(data[:HEADER])
    if shift.get("*"):  # the header's start time moves with the clock
        out[8:16] = struct.pack("<Q", struct.unpack_from("<Q", data, 8)[0] + int(shift["*"] * 1e6))
    for pos, stop, kind, payload in _messages(data):
        if kind == "A":
            names[struct.unpack_from("<H", payload, 1)[0]] = payload[3:].decode()
        elif kind == "D":
            name = names.get(struct.unpack_from("<H", payload, 0)[0], "")
            ts = struct.unpack_from("<Q", payload, 2)[0]
            if name in drop or (name in single and name in seen):
                continue
            if (lo is not None and ts < lo) or (hi is not None and ts > hi):
                continue
            seen.add(name)
            dt = shift.get(name, 0.0) + shift.get("*", 0.0)
            if dt:
                new = payload[:2] + struct.pack("<Q", max(int(ts + dt * 1e6), 1)) + payload[10:]
                out += data[pos : pos + 3] + new
                continue
        out += data[pos:stop]
    dst.write_bytes(bytes(out))
    return dst

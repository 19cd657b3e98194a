"""Telemetry logs (.tlog): writing the frames of a link as they pass, reading them back.

Each record is an 8-byte big-endian microsecond UNIX time (the wall clock: a tlog is read by
other tools against real dates), then the frame exactly as on the wire.
"""

from __future__ import annotations

import struct
import threading
import time
from pathlib import Path
from typing import Any

from .dialect import load_dialect


class TlogWriter:
    """A .tlog file: each record is an 8-byte big-endian microsecond UNIX time, then the frame
    exactly as on the wire (the QGroundControl / MAVProxy format pymavlink replays). Thread-safe."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "xb")  # noqa: SIM115 - closed in close(); never overwrite a log
        self._lock = threading.Lock()
        self.records = 0

    def write(self, frame: bytes, t_unix: float | None = None) -> None:
        us = int((time.time() if t_unix is None else t_unix) * 1e6)
        with self._lock:
            if self._f.closed:
                return
            self._f.write(struct.pack(">Q", us) + bytes(frame))
            self.records += 1

    def flush(self) -> None:
        with self._lock:
            if not self._f.closed:
                self._f.flush()

    def close(self) -> None:
        with self._lock:
            if not self._f.closed:
                self._f.close()


def read_tlog(path: str | Path, dialect: str = "common") -> list[tuple[float, Any]]:
    """All frames of a .tlog as (UNIX time s, decoded message); undecodable frames are skipped.
    Signed frames are decoded without checking signatures (the log is trusted)."""
    mod = load_dialect(dialect)
    data = Path(path).read_bytes()
    mav = mod.MAVLink(None)
    mav.robust_parsing = True
    out, i = [], 0
    while i + 8 < len(data):
        (us,) = struct.unpack_from(">Q", data, i)
        i += 8
        if data[i] not in (0xFD, 0xFE):
            break
        if data[i] == 0xFD:
            n = 10 + data[i + 1] + 2 + (13 if data[i + 2] & 1 else 0)
        else:
            n = 6 + data[i + 1] + 2
        frame = data[i : i + n]
        i += n
        mav.buf, mav.buf_index, mav.expected_length = bytearray(), 0, mod.HEADER_LEN_V1 + 2
        for m in mav.parse_buffer(frame) or []:
            if m.get_type() != "BAD_DATA":
                out.append((us * 1e-6, m))
    return out

"""A small PX4 ULog writer (pyulog only reads), from the ULog file format documentation:

- header: magic ``ULog\\x01\\x12\\x35``, version byte 1, uint64 start timestamp (us);
- messages: uint16 size, uint8 type, payload. Definitions: 'B' flag bits (first), 'I' info
  (uint8 key length, "type name" key, value), 'F' format ("name:type field;type field;...",
  the first field uint64_t timestamp); data: 'A' add subscription (uint8 multi_id, uint16
  msg_id, name), 'D' data (uint16 msg_id, the fields packed without padding).
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

_TYPES = {
    "uint64_t": "Q",
    "int64_t": "q",
    "uint32_t": "I",
    "int32_t": "i",
    "uint16_t": "H",
    "int16_t": "h",
    "uint8_t": "B",
    "int8_t": "b",
    "float": "f",
    "double": "d",
    "bool": "?",
}


class ULogWriter:
    """Collect formats and samples, then :meth:`write` a file. Fields: list of (type, name, count)."""

    def __init__(self, start_us: int = 0) -> None:
        self.start_us = start_us
        self.formats: dict[str, list[tuple[str, str, int]]] = {}
        self.samples: list[tuple[int, str, tuple]] = []
        self.params: dict[str, float | int] = {}
        self.changes: list[tuple[int, str, float | int]] = []

    def add_format(self, name: str, fields: list[tuple[str, str, int]]) -> None:
        self.formats[name] = [("uint64_t", "timestamp", 1), *fields]

    def add(self, name: str, timestamp_us: int, *values: float | list[float]) -> None:
        flat: list = [int(timestamp_us)]
        for v in values:
            flat.extend(np.atleast_1d(v).tolist())
        self.samples.append((int(timestamp_us), name, tuple(flat)))

    def add_param(self, name: str, value: float | int, changed_at_us: int | None = None) -> None:
        """An initial parameter, or (with ``changed_at_us``) a change logged among the data."""
        if changed_at_us is None:
            self.params[name] = value
        else:
            self.changes.append((int(changed_at_us), name, value))

    @classmethod
    def _param(cls, name: str, value: float | int) -> bytes:
        key = (("int32_t " if isinstance(value, int) else "float ") + name).encode()
        val = struct.pack("<i", value) if isinstance(value, int) else struct.pack("<f", value)
        return cls._msg("P", bytes([len(key)]) + key + val)

    @staticmethod
    def _msg(kind: str, payload: bytes) -> bytes:
        return struct.pack("<HB", len(payload), ord(kind)) + payload

    def write(self, path: Path, cut: int | None = None) -> Path:
        """Write the file (``cut``: drop that many bytes at the end, as a half-written log)."""
        out = bytearray(b"ULog\x01\x12\x35" + bytes([1]) + struct.pack("<Q", self.start_us))
        out += self._msg("B", bytes(8) + bytes(8) + bytes(24))  # compat, incompat flags, appended offsets
        key = b"char[3] sys_name"
        out += self._msg("I", bytes([len(key)]) + key + b"PX4")
        ids: dict[str, int] = {}
        packers: dict[str, struct.Struct] = {}
        for name, fields in self.formats.items():
            text = name + ":" + "".join(f"{t}[{n}] {f};" if n > 1 else f"{t} {f};" for t, f, n in fields)
            out += self._msg("F", text.encode())
            packers[name] = struct.Struct("<" + "".join(_TYPES[t] * n for t, _, n in fields))
        for name, value in self.params.items():
            out += self._param(name, value)
        for i, name in enumerate(self.formats):
            ids[name] = i
            out += self._msg("A", struct.pack("<BH", 0, i) + name.encode())
        changes = sorted(self.changes)
        for ts, name, flat in sorted(self.samples, key=lambda s: s[0]):
            while changes and changes[0][0] <= ts:  # after the last sample before it
                out += self._param(changes[0][1], changes[0][2])
                changes.pop(0)
            out += self._msg("D", struct.pack("<H", ids[name]) + packers[name].pack(*flat))
        data = bytes(out[: len(out) - cut] if cut else out)
        path.write_bytes(data)
        return path

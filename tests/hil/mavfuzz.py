"""Random MAVLink traffic for the garbage-tolerance tests: well-formed messages of a given type
with random field values (NaN, inf, extremes, plausible numbers), the same frames cut short
(torn datagrams) and MAVLink 2 frames whose payload is cut short with a valid CRC (the receiver
zero-fills them, so every later field reads 0)."""

from __future__ import annotations

import struct
from typing import Any

import numpy as np

from tmdc_console.hil.link import load_dialect

INT_RANGES = {
    "int8_t": (-(2**7), 2**7 - 1),
    "uint8_t": (0, 2**8 - 1),
    "int16_t": (-(2**15), 2**15 - 1),
    "uint16_t": (0, 2**16 - 1),
    "int32_t": (-(2**31), 2**31 - 1),
    "uint32_t": (0, 2**32 - 1),
    "int64_t": (-(2**63), 2**63 - 1),
    "uint64_t": (0, 2**64 - 1),
}
SPECIAL_FLOATS = (float("nan"), float("inf"), float("-inf"), 0.0, 1.0, -1.0, 0.5, 21196.0, 3.0e38, -3.0e38, 1e-38)
PARAM_NAMES = (b"MIS_TAKEOFF_ALT", b"COM_OF_LOSS_T", b"MPC_THR_HOVER", b"COM_OBL_RC_ACT", b"RTL_RETURN_ALT", b"NOPE")


class Fuzzer:
    """Makes random frames. ``commands``: the command ids to favour in COMMAND_LONG/INT."""

    def __init__(self, seed: int, commands: tuple[int, ...] = (), src: tuple[int, int] = (255, 190)) -> None:
        self.rng = np.random.default_rng(seed)
        self.mod = load_dialect("common")
        self.commands = commands
        self.mav = self.mod.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
        self.made = 0

    def value(self, ftype: str, length: int, name: str) -> Any:
        r = self.rng
        if ftype == "char":
            if name == "param_id" and r.random() < 0.7:
                return bytes(PARAM_NAMES[int(r.integers(len(PARAM_NAMES)))])
            return bytes(r.integers(0, 256, int(r.integers(0, length + 1)), dtype=np.uint8))
        if length:
            return [self.value(ftype, 0, name) for _ in range(length)]
        if ftype in ("float", "double"):
            if r.random() < 0.5:
                return float(SPECIAL_FLOATS[int(r.integers(len(SPECIAL_FLOATS)))])
            return float(r.normal() * 10.0 ** int(r.integers(-3, 8)))
        lo, hi = INT_RANGES[ftype]
        if name in ("target_system", "target_component") and r.random() < 0.8:
            return int(r.choice([0, 1]))
        if name == "command" and self.commands and r.random() < 0.8:
            return int(r.choice(self.commands))
        p = r.random()
        if p < 0.15:
            return lo
        if p < 0.3:
            return hi
        if p < 0.6:
            return int(r.integers(0, min(hi, 1000) + 1))
        return int(r.integers(lo, hi, endpoint=True, dtype=np.uint64 if lo == 0 and hi == 2**64 - 1 else np.int64))

    def message(self, name: str) -> Any:
        cls = getattr(self.mod, f"MAVLink_{name.lower()}_message")
        lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
        vals = [self.value(t, lengths[f], f) for f, t in zip(cls.fieldnames, cls.fieldtypes, strict=True)]
        return cls(*vals)

    def frame(self, name: str) -> bytes:
        """One packed frame of ``name`` with random fields (values struct cannot pack are redrawn)."""
        for _ in range(20):
            try:
                buf = self.message(name).pack(self.mav)
            except (struct.error, OverflowError, ValueError, TypeError):
                continue
            self.mav.seq = (self.mav.seq + 1) % 256
            self.made += 1
            return bytes(buf)
        raise RuntimeError(f"could not make a {name} frame")

    def torn(self, frame: bytes) -> bytes:
        """The frame cut at a random length (a torn datagram: fails the CRC or the length)."""
        return frame[: int(self.rng.integers(1, max(2, len(frame))))]

    def short_payload(self, frame: bytes, name: str) -> bytes:
        """A MAVLink 2 frame with its payload cut short but a valid CRC (legal: zero-extended)."""
        if frame[0] != 0xFD or len(frame) < 13:
            return frame
        n = frame[1]
        k = int(self.rng.integers(0, n + 1))
        hdr = bytearray(frame[:10])
        hdr[1] = k
        payload = frame[10 : 10 + k]
        cls = getattr(self.mod, f"MAVLink_{name.lower()}_message")
        crc = self.mod.x25crc(bytes(hdr[1:]) + payload)
        crc.accumulate(bytes([cls.crc_extra]))
        return bytes(hdr) + payload + struct.pack("<H", crc.crc)

    def any_other(self) -> str:
        """A random message type of the dialect (something a receiver has to ignore)."""
        names = sorted(c.msgname for c in self.mod.mavlink_map.values())
        return names[int(self.rng.integers(len(names)))]

    def datagrams(self, parsed: tuple[str, ...], n: int) -> list[bytes]:
        """``n`` datagrams: mostly random messages of ``parsed``, some of other types, torn
        frames, short payloads and a few several-frames-in-one datagrams."""
        out = []
        r = self.rng
        for _ in range(n):
            name = parsed[int(r.integers(len(parsed)))] if r.random() < 0.8 else self.any_other()
            f = self.frame(name)
            p = r.random()
            if p < 0.15:
                f = self.torn(f)
            elif p < 0.35:
                f = self.short_payload(f, name)
            elif p < 0.4:
                f = f + self.frame(parsed[int(r.integers(len(parsed)))]) + self.torn(f)
            out.append(f)
        return out

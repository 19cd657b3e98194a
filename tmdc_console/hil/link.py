"""A MAVLink 2 link: transport (UDP, TCP, serial), pymavlink codec, signing, tlog, counters.

We use pymavlink's generated codec (``pymavlink.dialects.v20.<dialect>``) but our own
transports instead of ``mavutil`` connections, because on UDP mavutil feeds every datagram into
one continuous byte parser: a garbage datagram that looks like a frame start swallows the good
frames after it (measured: one 2-byte ``FD FF`` datagram lost 14 of the next 30 HEARTBEATs).
Here each datagram is parsed on its own; stream transports (TCP, serial) keep one parser.

Peers (:mod:`.peer`): a link hears and answers one peer, by address and system/component id:
``udpin`` locks to the sender of the first HEARTBEAT its rule allows (or a configured address),
``udpout`` to its destination; every other sender's frames are dropped and counted, and it is
never sent anything (garbage or wrongly signed frames never lock anything).

URLs (:mod:`.urls`), transports (:mod:`.transports`), the codec (:mod:`.dialect`) and tlogs
(:mod:`.tlog`) have their own modules; their public names are importable from here too.
"""

from __future__ import annotations

import select
import threading
import time
from collections import Counter
from dataclasses import dataclass
from typing import Any

from .clock import SYSTEM_CLOCK, Clock
from .dialect import common as _common
from .dialect import load_dialect
from .peer import Peer, PeerLock, PeerRule
from .tlog import TlogWriter, read_tlog
from .transports import RCVBUF_BYTES, open_transport
from .urls import NOT_SERIAL, SERIAL_NAMES, LinkError, LinkUrl, parse_url, serial_device, valid_host

__all__ = [
    "NOT_SERIAL",
    "RCVBUF_BYTES",
    "SERIAL_NAMES",
    "SIGNING_EPOCH",
    "LinkError",
    "LinkUrl",
    "MavLink",
    "Received",
    "TlogWriter",
    "load_dialect",
    "open_transport",
    "parse_url",
    "read_tlog",
    "serial_device",
    "valid_host",
]

#: seconds between 1970-01-01 and 2015-01-01, the MAVLink signing epoch
SIGNING_EPOCH = 1420070400


@dataclass
class Received:
    """One accepted message, its arrival time (the link's clock: time.monotonic, s) and the peer address."""

    msg: Any
    t: float
    addr: Any = None


class MavLink:
    """A MAVLink 2 endpoint: ``poll`` receives, ``send`` transmits; both log to the tlog.

    Thread safety: one thread polls; any thread may send (a lock keeps sequence numbers and
    signing timestamps consistent).

    ``peer``: whom the link locks to (:class:`~.peer.PeerRule`; default: the address of the
    first HEARTBEAT, any ids). ``local_port``: a udpout link's source port (0: any free one).
    ``clock``: what :meth:`poll` stamps arrivals with and sleeps on (:mod:`.clock`; the real one
    by default).
    """

    def __init__(
        self,
        url: str,
        *,
        baud: int = 921600,
        source_system: int = 1,
        source_component: int = 191,
        dialect: str = "common",
        signing_key: bytes | None = None,
        signing_link_id: int = 1,
        allow_unsigned: tuple[str, ...] = (),
        tlog: TlogWriter | None = None,
        peer: PeerRule | None = None,
        local_port: int = 0,
        clock: Clock = SYSTEM_CLOCK,
    ) -> None:
        self.clock = clock
        self.url = parse_url(url)
        self.mod = load_dialect(dialect)
        self.transport = open_transport(self.url, baud, local_port, clock)
        self.lock = PeerLock(peer or PeerRule(), getattr(self.transport, "dest", None), self.transport.datagram)
        if self.lock.peer is not None:
            self.transport.set_peer(self.lock.peer.addr)
        self.mav = self.mod.MAVLink(self, srcSystem=source_system, srcComponent=source_component)
        self.mav.robust_parsing = True  # bad bytes become BAD_DATA messages, never exceptions
        self.signing = signing_key is not None
        if signing_key is not None:
            self._setup_signing(self.mav, signing_key, signing_link_id, allow_unsigned)
        self.tlog = tlog
        self._send_lock = threading.Lock()
        self._pending_write: bytes = b""
        self.rx_types: Counter[str] = Counter()
        self.tx_types: Counter[str] = Counter()
        self.rx_bad: Counter[str] = Counter()  # reason -> count (bad prefix, CRC, signature, ...)
        self.rx_unknown = 0
        self.rx_bytes = 0
        self.seq_gaps = 0
        self._last_seq: dict[tuple[int, int], int] = {}
        self.closed = False

    @staticmethod
    def _setup_signing(mav: Any, key: bytes, link_id: int, allow_unsigned: tuple[str, ...]) -> None:
        if len(key) != 32:
            raise LinkError(f"a MAVLink signing key is 32 bytes, got {len(key)}")
        s = mav.signing
        s.secret_key = key
        s.sign_outgoing = True
        s.link_id = link_id
        s.timestamp = int((max(time.time(), SIGNING_EPOCH) - SIGNING_EPOCH) * 1e5)
        if allow_unsigned:
            ids = {getattr(_common, f"MAVLINK_MSG_ID_{name}", None) for name in allow_unsigned}
            allowed = frozenset(i for i in ids if i is not None)
            s.allow_unsigned_callback = lambda _mav, msgid: msgid in allowed
        else:
            s.allow_unsigned_callback = None  # unsigned frames are refused ("Invalid signature")

    # file-like sink for the codec's send()
    def write(self, buf: bytes) -> None:
        self._pending_write = bytes(buf)

    def fileno(self) -> int:
        return self.transport.fileno()

    def send(self, msg: Any) -> bytes:
        """Pack (sign) and transmit ``msg``; returns the frame."""
        with self._send_lock:
            if self.closed:
                return b""
            s = self.mav.signing
            if s.sign_outgoing:  # keep the signing clock at least at wall time (spec: 10 us units since 2015)
                s.timestamp = max(s.timestamp, int((time.time() - SIGNING_EPOCH) * 1e5))
            self.mav.send(msg)
            frame = self._pending_write
            try:
                self.transport.write(frame)
            except OSError:
                pass
            self.tx_types[msg.get_type()] += 1
        if self.tlog is not None:
            self.tlog.write(frame)
        return frame

    def send_raw(self, data: bytes) -> None:
        """Bytes as they are (tests: garbage on the link). Not logged."""
        with self._send_lock:
            if not self.closed:
                self.transport.write(data)

    def poll(self, timeout: float = 0.0) -> list[Received]:
        """Wait up to ``timeout`` s for data, then return every message that can be parsed now."""
        if self.closed:
            self.clock.sleep(timeout)
            return []
        fd = self.transport.fileno()
        if fd < 0:  # a TCP client between connection attempts
            self.clock.sleep(max(0.0, timeout))
            self.transport.read()
            return []
        try:
            r, _, _ = select.select([fd], [], [], max(0.0, timeout))
        except (OSError, ValueError):
            return []
        if not r:
            return []
        out: list[Received] = []
        chunks = self.transport.read()
        now = self.clock.monotonic()
        mav = self.mav
        for data, addr in chunks:
            self.rx_bytes += len(data)
            if self.transport.datagram:
                # one datagram, one parse: a bogus frame start cannot eat the next datagram
                mav.buf, mav.buf_index, mav.expected_length = bytearray(), 0, self.mod.HEADER_LEN_V1 + 2
            lock = self.lock
            if not lock.admit_datagram(addr, now):
                continue  # a stranger's: not even parsed
            was = lock.peer
            msgs = mav.parse_buffer(data) or []
            for m in msgs:
                kind = m.get_type()
                if kind == "BAD_DATA":
                    reason = str(getattr(m, "reason", "bad data"))
                    key = "signature" if "signature" in reason.lower() else reason.split(" in msgID")[0][:40]
                    self.rx_bad[key] += 1
                    continue
                if kind.startswith("UNKNOWN_"):
                    self.rx_unknown += 1  # no CRC check is possible for ids outside the dialect
                    continue
                if not lock.admit(m, addr, now):
                    continue
                self._track_seq(m)
                self.rx_types[kind] += 1
                if self.tlog is not None:
                    self.tlog.write(m.get_msgbuf())
                out.append(Received(m, now, addr))
            if lock.peer is not was:
                self.transport.set_peer(lock.peer.addr if lock.peer is not None else None)
        return out

    def _track_seq(self, m: Any) -> None:
        key = (m.get_srcSystem(), m.get_srcComponent())
        seq = m.get_seq()
        last = self._last_seq.get(key)
        if last is not None:
            gap = (seq - last - 1) % 256
            if gap and gap < 128:  # a big jump backwards is a restart or a duplicate, not loss
                self.seq_gaps += gap
        self._last_seq[key] = seq

    @property
    def peer(self) -> Peer | None:
        """The peer the link is locked to (None: nobody yet)."""
        return self.lock.peer

    @property
    def strangers(self) -> int:
        """Frames dropped as not the peer's (a datagram from another address counts once)."""
        return self.lock.strangers

    @property
    def local_port(self) -> int:
        """The UDP port this end sends from (0 on other transports)."""
        sock = getattr(self.transport, "sock", None)
        if not self.transport.datagram or sock is None:
            return 0
        try:
            return int(sock.getsockname()[1])
        except OSError:
            return 0

    def close(self) -> None:
        with self._send_lock:
            if not self.closed:
                self.closed = True
                self.transport.close()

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

URLs: ``udpin:HOST:PORT`` (bind), ``udpout:HOST:PORT`` (send to), ``udp:`` = udpin,
``tcp:HOST:PORT`` (client), ``tcpin:HOST:PORT`` (server, one client), serial: a device path
(``/dev/ttyX``, a ``/dev/serial/by-id/`` or pty link), ``/dev/ttyX,BAUD`` or
``serial:/dev/ttyX[:BAUD]``. A serial path must resolve (``os.path.realpath``) to a serial
port's character device under ``/dev`` (a tty, a pty, RFCOMM): nothing else is ever opened
(:func:`serial_device`).
"""

from __future__ import annotations

import contextlib
import errno
import importlib
import ipaddress
import os
import re
import select
import socket
import stat
import struct
import threading
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

os.environ.setdefault("MAVLINK20", "1")  # before anything imports pymavlink.mavutil (notes: it is read at import)

from pymavlink.dialects.v20 import common as _common  # noqa: E402

from .clock import SYSTEM_CLOCK, Clock  # noqa: E402
from .peer import Peer, PeerLock, PeerRule  # noqa: E402

#: seconds between 1970-01-01 and 2015-01-01, the MAVLink signing epoch
SIGNING_EPOCH = 1420070400
RCVBUF_BYTES = 4 << 20  # a receiver stall of a few hundred ms overflows Linux's 208 KiB default
#: the one answer for a serial path that is not a character device under /dev: it names no
#: path and does not say whether anything exists there
NOT_SERIAL = (
    "a serial link must name a character device under /dev (a tty such as /dev/ttyACM0, a /dev/serial/by-id/ link, or a pty)"
)
_HOST_LABEL = re.compile(r"(?!-)[A-Za-z0-9-]{1,63}(?<!-)")


class LinkError(ValueError):
    """A link URL is malformed or the link cannot be opened."""


@dataclass(frozen=True)
class LinkUrl:
    """A parsed link URL. kind: udpin, udpout, tcp, tcpin or serial."""

    kind: str
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int | None = None

    def __str__(self) -> str:
        if self.kind == "serial":
            return f"{self.device},{self.baud}" if self.baud else self.device
        return f"{self.kind}:{self.host}:{self.port}"


def parse_url(url: str) -> LinkUrl:
    """Parse a link URL (see the module docstring); raises :class:`LinkError`."""
    text = str(url).strip()
    if text.startswith("serial:"):
        dev, _, baud = text[len("serial:") :].partition(",")
        if not baud and dev.count(":") == 1 and not dev.upper().startswith("COM"):
            dev, _, baud = dev.partition(":")  # serial:/dev/ttyACM0:921600
        return _serial(dev, baud, url)
    if text.startswith("/") or text.upper().startswith("COM"):  # /dev/ttyACM0, a pty link, COM3
        dev, _, baud = text.partition(",")
        return _serial(dev, baud, url)
    kind, sep, rest = text.partition(":")
    kind = kind.lower()
    if not sep or kind not in ("udpin", "udpout", "udp", "tcp", "tcpin"):
        raise LinkError(
            f"link URL {_short(url)}: expected udpin:/udpout:/tcp:/tcpin:HOST:PORT or a serial device path (/dev/...)"
        )
    host, sep, port = rest.rpartition(":")
    if not sep or not host:
        raise LinkError(f"link URL {_short(url)}: expected {kind}:HOST:PORT")
    if not valid_host(host):
        raise LinkError(f"link URL {_short(url)}: {_short(host)} is not an IPv4 address or a host name")
    if not (port.isascii() and port.isdigit() and len(port) <= 5 and int(port) <= 65535):
        raise LinkError(f"link URL {_short(url)}: port {_short(port)} is not a number 0..65535")
    return LinkUrl("udpin" if kind == "udp" else kind, host, int(port))


def _short(text: str, n: int = 40) -> str:
    """``text`` quoted, cut to ``n`` characters (an error message never repeats 256 of them)."""
    t = str(text)
    return repr(t if len(t) <= n else t[:n] + "...")


def valid_host(host: str) -> bool:
    """An IPv4 address or a host name (RFC 1123: labels of letters, digits and '-', <= 253 chars)."""
    try:
        ipaddress.IPv4Address(host)
        return True
    except ValueError:
        pass
    if not host.isascii() or len(host) > 253 or host.replace(".", "").isdigit():
        return False
    return all(_HOST_LABEL.fullmatch(label) for label in host.removesuffix(".").split("."))


#: what a serial port is called once its links are resolved: a tty (ttyS, ttyUSB, ttyACM, ttyAMA,
#: ttyTHS, ...), a pseudo-terminal (socat, a simulator's pty) or a Bluetooth RFCOMM port. Other
#: character devices are not ports, and opening some does something (a watchdog arms a reset).
SERIAL_NAMES = re.compile(r"/dev/(tty[A-Za-z0-9_.-]*|pts/[0-9]+|rfcomm[0-9]+)")


def serial_device(dev: str) -> str:
    """The device a serial link ``dev`` may open: its ``os.path.realpath``, which must be a
    serial port's character device under /dev (:data:`SERIAL_NAMES`). Raises
    :class:`LinkError` (:data:`NOT_SERIAL`) otherwise."""
    if os.name == "nt":  # COM3: no /dev to check against
        return dev
    try:
        real = os.path.realpath(dev)
        ok = SERIAL_NAMES.fullmatch(real) is not None and stat.S_ISCHR(os.stat(real).st_mode)
    except (OSError, ValueError):  # a name too long, a NUL byte, a loop of links, nothing there
        ok = False
    if not ok:
        raise LinkError(NOT_SERIAL)
    return real


def _serial(dev: str, baud: str, url: str) -> LinkUrl:
    if not dev:
        raise LinkError(f"link URL {_short(url)}: no serial device")
    if baud:
        if not (baud.isascii() and baud.isdigit() and len(baud) <= 8 and int(baud) > 0):
            raise LinkError(f"link URL {_short(url)}: baud {_short(baud)} is not a number")
        return LinkUrl("serial", device=dev, baud=int(baud))
    return LinkUrl("serial", device=dev)


def load_dialect(name: str = "common") -> ModuleType:
    """The pymavlink MAVLink 2 dialect module (per link, not process-global like mavutil's)."""
    if name == "common":
        return _common
    try:
        return importlib.import_module(f"pymavlink.dialects.v20.{name}")
    except ImportError:
        raise LinkError(f"unknown MAVLink dialect {name!r}") from None


# ---- transports --------------------------------------------------------------------------------
class _Transport:
    """Bytes in and out. ``read`` returns chunks; a datagram transport's chunks are whole datagrams."""

    datagram = False

    def fileno(self) -> int:
        raise NotImplementedError

    def read(self) -> list[tuple[bytes, Any]]:
        raise NotImplementedError

    def write(self, buf: bytes) -> None:
        raise NotImplementedError

    def set_peer(self, addr: Any) -> None:
        """The link locked to ``addr`` (None: released): a UDP server sends there only."""

    def close(self) -> None:
        raise NotImplementedError


class _Udp(_Transport):
    """UDP: ``udpin`` binds and sends to its locked peer only; ``udpout`` sends to its
    destination from ``local_port`` (0: any free one, kept for the socket's life)."""

    datagram = True

    def __init__(self, u: LinkUrl, local_port: int = 0) -> None:
        self.server = u.kind == "udpin"
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        with contextlib.suppress(OSError):
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF_BYTES)
        try:
            if self.server:
                s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                s.bind((u.host, u.port))
                self.dest = None
            else:
                self.dest = (socket.gethostbyname(u.host), u.port)
                s.bind(("", local_port))  # the port is known (and kept) from the start
        except (OSError, UnicodeError) as exc:  # UnicodeError: a host name IDNA cannot encode
            s.close()
            raise LinkError(f"{u}: cannot open ({getattr(exc, 'strerror', None) or exc})") from None
        s.setblocking(False)
        self.sock = s
        self.peer: Any = None  # udpin: the locked peer's address

    def fileno(self) -> int:
        return self.sock.fileno()

    def read(self) -> list[tuple[bytes, Any]]:
        out = []
        for _ in range(256):  # bounded, so a flood cannot starve the caller's timers
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as exc:  # ECONNREFUSED after sending to a closed port: nobody there yet
                if exc.errno in (errno.ECONNREFUSED, errno.EAGAIN):
                    continue
                raise
            out.append((data, addr))
        return out

    def set_peer(self, addr: Any) -> None:
        if self.server:
            self.peer = addr

    def write(self, buf: bytes) -> None:
        addr = self.dest if self.dest is not None else self.peer
        if addr is not None:
            with contextlib.suppress(OSError):  # no peer listening yet: UDP drops, so do we
                self.sock.sendto(buf, addr)

    def close(self) -> None:
        self.sock.close()


class _Tcp(_Transport):
    """TCP client (reconnects every 0.5 s while the server is away: a SITL or an autopilot that
    reboots) or server (one client at a time; the next one is accepted when it leaves)."""

    RETRY = 0.5  # s between connection attempts

    def __init__(self, u: LinkUrl) -> None:
        self.u = u
        self.listener: socket.socket | None = None
        self.sock: socket.socket | None = None
        self._next_try = 0.0
        self.reconnects = 0
        try:
            if u.kind == "tcpin":
                ls = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
                ls.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                ls.bind((u.host, u.port))
                ls.listen(1)
                ls.setblocking(False)
                self.listener = ls
            else:
                self.addr = (socket.gethostbyname(u.host), u.port)
                self._try_connect()
        except (OSError, UnicodeError) as exc:
            raise LinkError(f"{u}: cannot open ({getattr(exc, 'strerror', None) or exc})") from None

    def _try_connect(self) -> None:
        self._next_try = time.monotonic() + self.RETRY
        try:
            s = socket.create_connection(self.addr, timeout=0.2)
        except OSError:
            return  # nobody listening yet: the link-health timeouts report it, we retry
        self._setup(s)

    def _setup(self, s: socket.socket) -> None:
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)  # 100 Hz small frames: no Nagle delay
        s.setblocking(False)
        self.sock = s

    def fileno(self) -> int:
        s = self.sock or self.listener
        return s.fileno() if s is not None else -1

    def read(self) -> list[tuple[bytes, Any]]:
        if self.sock is None:
            if self.listener is None:
                if time.monotonic() >= self._next_try:
                    self._try_connect()
                return []
            try:
                s, _ = self.listener.accept()
            except BlockingIOError:
                return []
            self._setup(s)
            return []
        try:
            data = self.sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return []
        except OSError:
            data = b""
        if not data:  # peer closed: a server waits for the next client, a client reconnects
            self.sock.close()
            self.sock = None
            self.reconnects += 1
            return []
        return [(data, None)]

    def write(self, buf: bytes) -> None:
        if self.sock is None:
            return
        with contextlib.suppress(BlockingIOError, OSError):
            self.sock.sendall(buf)

    def close(self) -> None:
        for s in (self.sock, self.listener):
            if s is not None:
                s.close()
        self.sock = self.listener = None


class _Serial(_Transport):
    """A serial port: the character device under /dev that the link's path resolves to."""

    def __init__(self, u: LinkUrl, baud: int) -> None:
        import serial  # noqa: PLC0415 - pyserial only when a serial link is used

        device = serial_device(u.device)  # what is checked is what is opened
        try:
            self.port = serial.Serial(
                device, u.baud or baud, timeout=0, write_timeout=0.05, dsrdtr=False, rtscts=False, xonxoff=False
            )
        except (serial.SerialException, OSError, ValueError) as exc:
            # the reason only: pyserial's text names the resolved path
            code = getattr(exc, "errno", None)
            reason = os.strerror(code) if isinstance(code, int) and code > 0 else "not a serial port"
            raise LinkError(f"{_short(u.device)}: cannot open serial port ({reason})") from None
        self._serial = serial

    def fileno(self) -> int:
        return self.port.fileno()

    def read(self) -> list[tuple[bytes, Any]]:
        try:
            n = self.port.in_waiting
            data = self.port.read(n or 1)
        except (self._serial.SerialException, OSError):
            return []
        return [(data, None)] if data else []

    def write(self, buf: bytes) -> None:
        with contextlib.suppress(self._serial.SerialException, self._serial.SerialTimeoutException, OSError):
            self.port.write(buf)

    def close(self) -> None:
        self.port.close()


def open_transport(url: str | LinkUrl, baud: int = 921600, local_port: int = 0) -> _Transport:
    """The transport of a link URL (``local_port``: a udpout link's source port, 0 any)."""
    u = parse_url(url) if isinstance(url, str) else url
    if u.kind in ("udpin", "udpout"):
        return _Udp(u, local_port)
    if u.kind in ("tcp", "tcpin"):
        return _Tcp(u)
    return _Serial(u, baud)


# ---- tlog --------------------------------------------------------------------------------------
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


# ---- the link ----------------------------------------------------------------------------------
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
        self.transport = open_transport(self.url, baud, local_port)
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

"""Link transports: bytes in and out over UDP, TCP or a serial port (no MAVLink here).

:func:`open_transport` picks one for a :class:`~.urls.LinkUrl`. A datagram transport's chunks
are whole datagrams (the link parses each on its own); TCP and serial give a byte stream.
Times (the TCP client's reconnect pacing) are the ``clock``'s monotonic s (:mod:`.clock`).
"""

from __future__ import annotations

import contextlib
import errno
import os
import socket
from typing import Any

from .clock import SYSTEM_CLOCK, Clock
from .urls import LinkError, LinkUrl, parse_url, serial_device, short

RCVBUF_BYTES = 4 << 20  # a receiver stall of a few hundred ms overflows Linux's 208 KiB default


class Transport:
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


class UdpTransport(Transport):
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


class TcpTransport(Transport):
    """TCP client (reconnects every 0.5 s while the server is away: a SITL or an autopilot that
    reboots) or server (one client at a time; the next one is accepted when it leaves).
    ``clock``: what the reconnect pacing reads."""

    RETRY = 0.5  # s between connection attempts

    def __init__(self, u: LinkUrl, clock: Clock = SYSTEM_CLOCK) -> None:
        self.u = u
        self.clock = clock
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
        self._next_try = self.clock.monotonic() + self.RETRY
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
                if self.clock.monotonic() >= self._next_try:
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


class SerialTransport(Transport):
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
            raise LinkError(f"{short(u.device)}: cannot open serial port ({reason})") from None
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


def open_transport(url: str | LinkUrl, baud: int = 921600, local_port: int = 0, clock: Clock = SYSTEM_CLOCK) -> Transport:
    """The transport of a link URL (``local_port``: a udpout link's source port, 0 any;
    ``clock``: the TCP client's reconnect pacing)."""
    u = parse_url(url) if isinstance(url, str) else url
    if u.kind in ("udpin", "udpout"):
        return UdpTransport(u, local_port)
    if u.kind in ("tcp", "tcpin"):
        return TcpTransport(u, clock)
    return SerialTransport(u, baud)

"""Websocket clients at the socket level, for tests of what a server does with clients that
misbehave: :class:`StalledClient` completes the handshake and then never reads again, so its
receive window fills and the server's sends to it back up.

Also the server process's memory (:func:`rss_bytes`), read from /proc/self/status.
"""

from __future__ import annotations

import base64
import os
import socket
import time
from dataclasses import dataclass

#: the receive buffer a stalled client asks for (bytes; the kernel doubles it): small, so its
#: window closes after a few kilobytes and the server holds the rest
STALLED_RCVBUF = 4096
#: the segment size a stalled client announces (bytes): an Ethernet path's, not loopback's 64 KiB,
#: which would have the server's kernel size its send buffer at megabytes (as it never does for
#: a client on a network) before the server itself sees the client stall
ETHERNET_MSS = 1460


def rss_bytes() -> int:
    """This process's resident set size (bytes), from /proc/self/status (VmRSS, in kB)."""
    with open("/proc/self/status", encoding="ascii") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    raise RuntimeError("no VmRSS in /proc/self/status")


@dataclass
class Handshake:
    """A websocket upgrade's answer: the HTTP status and the raw head (status line, headers)."""

    status: int
    head: bytes


class StalledClient:
    """A websocket client on 127.0.0.1:``port`` that reads the server's 101 answer and nothing
    after it: the server's frames pile up in its socket buffers, then in the server."""

    def __init__(self, port: int, path: str, subprotocol: str | None = None, timeout_s: float = 10.0) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, STALLED_RCVBUF)  # before connect: the window
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_MAXSEG, ETHERNET_MSS)
        self.sock.settimeout(timeout_s)
        self.sock.connect(("127.0.0.1", port))
        key = base64.b64encode(os.urandom(16)).decode()
        lines = [
            f"GET {path} HTTP/1.1",
            f"Host: 127.0.0.1:{port}",
            "Upgrade: websocket",
            "Connection: Upgrade",
            f"Sec-WebSocket-Key: {key}",
            "Sec-WebSocket-Version: 13",
        ]
        if subprotocol:
            lines.append(f"Sec-WebSocket-Protocol: {subprotocol}")
        self.sock.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
        self.handshake = self._read_head()

    def _read_head(self) -> Handshake:
        """The HTTP answer's head, read a byte at a time so not one byte of the first frame is taken."""
        head = b""
        while not head.endswith(b"\r\n\r\n"):
            b = self.sock.recv(1)
            if not b:
                break
            head += b
        status = int(head.split(b" ", 2)[1]) if head.startswith(b"HTTP/") else 0
        return Handshake(status, head)

    def closed_by_server(self, timeout_s: float = 0.5) -> bool:
        """Whether the server has ended the connection (read to EOF or reset), reading whatever it
        still sent: a look after the test, when being slow no longer matters."""
        self.sock.settimeout(timeout_s)
        try:
            while True:
                if not self.sock.recv(1 << 16):
                    return True
        except ConnectionResetError:
            return True
        except (TimeoutError, OSError):
            return False

    def close(self) -> None:
        self.sock.close()


@dataclass
class Ending:
    """How the server ended a stalled connection: its close frame's code and reason (None if
    none came) and whether the connection then ended (EOF or reset) within the deadline."""

    code: int | None
    reason: str
    ended: bool
    data_frames: int


def read_to_end(client: StalledClient, deadline_s: float = 10.0) -> Ending:
    """Read what the server sent ``client`` -- data frames, then maybe a close frame -- until the
    connection ends or ``deadline_s`` s pass (a server that never drops it keeps sending)."""
    sock, buf = client.sock, b""
    code, reason, frames, ended = None, "", 0, False
    end = time.monotonic() + deadline_s
    while time.monotonic() < end:
        sock.settimeout(max(end - time.monotonic(), 0.01))
        try:
            chunk = sock.recv(1 << 16)
        except ConnectionResetError:
            ended = True
            break
        except (TimeoutError, OSError):
            break
        if not chunk:
            ended = True
            break
        buf += chunk
        while len(buf) >= 2:  # server frames: unmasked
            opcode, n, at = buf[0] & 0x0F, buf[1] & 0x7F, 2
            if n == 126:
                n, at = int.from_bytes(buf[2:4], "big"), 4
            elif n == 127:
                n, at = int.from_bytes(buf[2:10], "big"), 10
            if len(buf) < at + n:
                break
            payload, buf = buf[at : at + n], buf[at + n :]
            if opcode == 0x8:
                code = int.from_bytes(payload[:2], "big") if len(payload) >= 2 else None
                reason = payload[2:].decode(errors="replace")
            else:
                frames += 1
    return Ending(code, reason, ended, frames)

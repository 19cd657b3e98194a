"""Slow-header clients (slowloris) for the tests and the benchmark: loopback connections that
send the start of a request and then stall, and a watch on when the server closes them."""

from __future__ import annotations

import resource
import selectors
import socket
import time

#: the start of a request whose headers never end
PARTIAL = b"GET /api/session HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: "


def raise_own_fd_limit() -> int:
    """This process's soft RLIMIT_NOFILE raised to its hard one; returns the hard limit."""
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft < hard:
        resource.setrlimit(resource.RLIMIT_NOFILE, (hard, hard))
    return hard


def open_stalled(port: int, n: int) -> tuple[list[socket.socket], int]:
    """``n`` connections to 127.0.0.1:``port``, each with a partial header sent; returns the
    sockets and how many could not even connect."""
    socks, failed = [], 0
    for _ in range(n):
        s = socket.socket()
        s.settimeout(5.0)
        try:
            s.connect(("127.0.0.1", port))
            s.sendall(PARTIAL)
        except OSError:
            s.close()
            failed += 1
            continue
        s.setblocking(False)
        socks.append(s)
    return socks, failed


def wait_closed(socks: list[socket.socket], timeout: float) -> list[float | None]:
    """Seconds from now until the server closed each socket (EOF or reset), None if still open
    after ``timeout`` s. Closes them all."""
    t0 = time.monotonic()
    closed: list[float | None] = [None] * len(socks)
    sel = selectors.DefaultSelector()
    for i, s in enumerate(socks):
        sel.register(s, selectors.EVENT_READ, i)
    left = len(socks)
    while left and (wait := t0 + timeout - time.monotonic()) > 0:
        for key, _ in sel.select(min(wait, 0.5)):
            i = key.data
            try:
                data = socks[i].recv(4096)
            except BlockingIOError:
                continue
            except OSError:
                data = b""
            if data:  # an answer (a 4xx) before the close: the close follows
                continue
            closed[i] = time.monotonic() - t0
            sel.unregister(socks[i])
            left -= 1
    sel.close()
    for s in socks:
        s.close()
    return closed

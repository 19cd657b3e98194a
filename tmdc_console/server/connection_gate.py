"""Slow clients never hold the console's sockets: a header deadline and a connection cap, enforced
in uvicorn's HTTP protocol itself -- before the request guard, which only runs once a request's
headers are complete.

- **Header deadline.** A connection must complete its request headers within
  ``header_deadline_s`` of connecting, and again of each response it had (an idle keep-alive
  connection is waiting for headers too); otherwise it is closed.
- **Connection cap.** Past ``soft_cap`` open connections, each new one closes the oldest
  connection still waiting for its headers; past ``hard_cap`` with none waiting, the new one is
  closed at accept. A request whose headers are complete (KILL's among them) is never closed
  for the cap, and a new connection always finds room as long as any connection is merely
  waiting -- which is all a flood of slow clients can do.

uvicorn's own ``limit_concurrency`` is no substitute: it answers 503 once the headers are in, to
KILL as well. Websockets are upgraded from the same protocol; once upgraded they count against
the cap until they close and no deadline applies to them.
"""

from __future__ import annotations

import asyncio
import logging
import resource
import time
from typing import Any

log = logging.getLogger(__name__)

#: seconds a connection has to send its complete request headers
HEADER_DEADLINE_S = 5.0
#: open connections (HTTP and websockets) a console keeps at most before it makes room: a
#: browser tab uses about ten. Low enough that the console's descriptors stay below 1,024 with
#: a raised limit too: select(), which pyserial and the MAVLink link's poll use, fails above.
MAX_CONNECTIONS = 500
#: seconds between two log lines about closed connections
LOG_EVERY_S = 5.0


class ConnectionGate:
    """Book-keeping for one server's connections; event-loop thread only (no locks)."""

    def __init__(self, soft_cap: int, hard_cap: int, header_deadline_s: float = HEADER_DEADLINE_S) -> None:
        if not 0 < soft_cap <= hard_cap:
            raise ValueError(f"caps must satisfy 0 < soft ({soft_cap}) <= hard ({hard_cap})")
        self.soft_cap, self.hard_cap, self.header_deadline_s = soft_cap, hard_cap, header_deadline_s
        self._open: set[Any] = set()  # HTTP connections (protocols)
        self._waiting: dict[Any, None] = {}  # those waiting for headers, oldest first
        self._upgraded: set[asyncio.BaseTransport] = set()  # websockets, until their transport closes
        self.evicted = self.refused = self.timed_out = 0
        self._logged_at = 0.0

    @classmethod
    def for_fd_limit(cls, nofile: int | None = None, header_deadline_s: float = HEADER_DEADLINE_S) -> ConnectionGate:
        """Caps that fit ``nofile`` file descriptors (default: this process's soft limit): half
        of them at most, for the console's own files and for a burst of connections accepted
        before their protocol runs."""
        if nofile is None:
            nofile = resource.getrlimit(resource.RLIMIT_NOFILE)[0]
        soft = max(8, min(MAX_CONNECTIONS, nofile // 2))
        return cls(soft, soft + max(4, soft // 16), header_deadline_s)

    @property
    def open_count(self) -> int:
        return len(self._open) + len(self._upgraded)

    def admit(self, conn: Any) -> bool:
        """A new connection: True if it may stay (after closing the oldest waiting one if over
        the soft cap), False if it must be closed now."""
        if self.open_count >= self.soft_cap:
            self._upgraded = {t for t in self._upgraded if not t.is_closing()}
        if self.open_count >= self.soft_cap:
            victim = next(iter(self._waiting), None)
            if victim is not None:
                self.forget(victim)
                victim.drop()
                self.evicted += 1
            elif self.open_count >= self.hard_cap:
                self.refused += 1
                self._report()
                return False
            self._report()
        self._open.add(conn)
        return True

    def waiting(self, conn: Any) -> None:
        """``conn`` waits for request headers now (it becomes the newest waiting)."""
        if conn in self._open:
            self._waiting.pop(conn, None)
            self._waiting[conn] = None

    def busy(self, conn: Any) -> None:
        """``conn`` has its headers: never closed for the cap until its response is complete."""
        self._waiting.pop(conn, None)

    def upgraded(self, conn: Any, transport: asyncio.BaseTransport) -> None:
        """``conn`` became a websocket: counted by its transport from now on."""
        self.forget(conn)
        self._upgraded.add(transport)

    def forget(self, conn: Any) -> None:
        self._open.discard(conn)
        self._waiting.pop(conn, None)

    def timed_out_once(self) -> None:
        self.timed_out += 1
        self._report()

    def _report(self) -> None:
        now = time.monotonic()
        if now - self._logged_at >= LOG_EVERY_S:
            self._logged_at = now
            log.warning(
                "slow or excess connections closed: %d past the header deadline, %d to make room, %d refused (%d open, cap %d)",
                self.timed_out,
                self.evicted,
                self.refused,
                self.open_count,
                self.soft_cap,
            )


class GatedProtocol:
    """Mixin for a uvicorn HTTP protocol: the gate's admission, deadline and bookkeeping.
    ``gate`` is set on the class :func:`gated_http_protocol` makes."""

    gate: ConnectionGate
    transport: asyncio.Transport
    loop: asyncio.AbstractEventLoop
    cycle: Any
    _deadline_timer: asyncio.TimerHandle | None = None

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)  # type: ignore[misc]
        if not self.gate.admit(self):
            transport.abort()  # at once: no fd is spent on a connection past the cap
            return
        self._await_headers()

    def connection_lost(self, exc: Exception | None) -> None:
        self._cancel_deadline()
        self.gate.forget(self)
        super().connection_lost(exc)  # type: ignore[misc]

    def on_response_complete(self) -> None:
        super().on_response_complete()  # type: ignore[misc]
        # a pipelined request already read has its headers; otherwise the next one is awaited
        if not self.transport.is_closing() and (self.cycle is None or self.cycle.response_complete):
            self._await_headers()

    def handle_websocket_upgrade(self, *args: Any) -> None:
        self._cancel_deadline()
        self.gate.upgraded(self, self.transport)
        super().handle_websocket_upgrade(*args)  # type: ignore[misc]

    def drop(self) -> None:
        """Close now, for the cap."""
        self._cancel_deadline()
        self.transport.abort()

    def _await_headers(self) -> None:
        self._cancel_deadline()
        self._deadline_timer = self.loop.call_later(self.gate.header_deadline_s, self._header_deadline)
        self.gate.waiting(self)

    def _headers_done(self) -> None:
        self._cancel_deadline()
        self.gate.busy(self)

    def _cancel_deadline(self) -> None:
        if self._deadline_timer is not None:
            self._deadline_timer.cancel()
            self._deadline_timer = None

    def _header_deadline(self) -> None:
        self._deadline_timer = None
        self.gate.forget(self)
        self.gate.timed_out_once()
        # abort, not close: a client that does not read would keep a closing socket open
        self.transport.abort()


def gated_http_protocol(gate: ConnectionGate, impl: str = "auto") -> type[asyncio.Protocol]:
    """uvicorn's HTTP protocol under ``gate``, for ``uvicorn.Config(http=...)``. ``impl``
    "httptools", "h11" or "auto" (httptools if installed, else h11: what uvicorn's own "auto"
    picks without the optional zttp)."""
    if impl == "auto":
        try:
            import httptools  # noqa: F401, PLC0415
        except ImportError:
            impl = "h11"
        else:
            impl = "httptools"
    if impl == "httptools":
        from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol  # noqa: PLC0415 - uvicorn loads only when this runs

        class GatedHttpTools(GatedProtocol, HttpToolsProtocol):
            def on_headers_complete(self) -> None:
                self._headers_done()
                super().on_headers_complete()

        GatedHttpTools.gate = gate
        return GatedHttpTools
    if impl == "h11":
        from uvicorn.protocols.http.h11_impl import H11Protocol  # noqa: PLC0415 - uvicorn loads only when this runs

        class GatedH11(GatedProtocol, H11Protocol):
            def handle_events(self) -> None:
                before = self.cycle
                super().handle_events()
                # h11 hands over a request only with its headers complete
                if self.cycle is not before and self.cycle is not None and not self.cycle.response_complete:
                    self._headers_done()

        GatedH11.gate = gate
        return GatedH11
    raise ValueError(f"unknown HTTP implementation {impl!r} (httptools, h11 or auto)")

"""Limits on the console's websocket streams: how many clients a stream takes, and how long one
send to a client may wait before the client is dropped.

What a slow client costs the server is bounded here and in the server below: a stream hands
the server one message at a time, and uvicorn's websocket protocol holds at most its
transport's high-water mark (asyncio's 64 KiB) of unsent bytes per connection -- a send above
it waits for the client to read. A client that does not read for :data:`SEND_TIMEOUT_S` is
dropped (close code :data:`TOO_SLOW`, a warning in the log), and a stream refuses clients past
its limit (close code :data:`TOO_MANY`, with the reason), so a crowd of tabs or a client that
never reads cannot pin the server's memory or its event loop.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from dataclasses import dataclass
from typing import Any

from fastapi import FastAPI, WebSocket

log = logging.getLogger(__name__)

#: telemetry websocket clients at once (browser tabs and scripts); the next one is refused
MAX_TELEMETRY_CLIENTS = 16
#: s one send may wait for a client to read before the client is dropped
SEND_TIMEOUT_S = 5.0
#: s the close frame to a dropped client may wait (a client that never reads never gets it)
CLOSE_WAIT_S = 1.0
#: close code for a client refused past a stream's limit (RFC 6455 "try again later")
TOO_MANY = 1013
#: close code for a client dropped for not reading (RFC 6455 "policy violation")
TOO_SLOW = 1008


@dataclass
class ClientSlots:
    """The clients one stream of one app may serve at once: ``taken`` of ``limit``."""

    name: str
    limit: int
    taken: int = 0

    def take(self) -> bool:
        """Take a slot; False when all ``limit`` are taken (the caller refuses the client)."""
        if self.taken >= self.limit:
            return False
        self.taken += 1
        return True

    def give_back(self) -> None:
        self.taken = max(self.taken - 1, 0)

    @property
    def refusal(self) -> str:
        """The close reason a client past the limit is told (RFC 6455: at most 123 bytes)."""
        return f"too many {self.name} clients: {self.limit} connected, the limit; close one and retry"


def slots_of(app: FastAPI, name: str, limit: int) -> ClientSlots:
    """The app's :class:`ClientSlots` for stream ``name`` (made on first use, kept on app.state)."""
    key = f"stream_slots_{name}"
    slots = getattr(app.state, key, None)
    if slots is None:
        slots = ClientSlots(name, limit)
        setattr(app.state, key, slots)
    return slots


def peer(ws: WebSocket) -> str:
    """host:port of the client, for log lines."""
    client = ws.client
    return f"{client.host}:{client.port}" if client else "unknown client"


async def refuse(ws: WebSocket, slots: ClientSlots) -> None:
    """Accept and close at once with :data:`TOO_MANY` and the reason (a refused upgrade would
    tell the client only "403"), and log it."""
    log.warning("%s stream: refused %s (%s)", slots.name, peer(ws), slots.refusal)
    await ws.accept()
    await ws.close(code=TOO_MANY, reason=slots.refusal)


async def send_within(ws: WebSocket, data: Any, timeout_s: float = SEND_TIMEOUT_S) -> bool:
    """Send ``data`` as JSON; False (nothing sent) when the client has not read enough of what
    it was sent before to take it within ``timeout_s`` s."""
    try:
        await asyncio.wait_for(ws.send_json(data), timeout_s)
    except TimeoutError:
        return False
    return True


async def drop_slow(ws: WebSocket, stream: str, timeout_s: float = SEND_TIMEOUT_S) -> None:
    """Drop a client that did not read for ``timeout_s`` s: a warning in the log, then the close
    frame (:data:`TOO_SLOW`) if it fits within :data:`CLOSE_WAIT_S`; the caller then returns, and
    the server closes the connection (what it still holds for the client is at most its buffer)."""
    reason = f"too slow: read nothing for {timeout_s:g} s"
    log.warning("%s stream: dropped %s, %s (close %d)", stream, peer(ws), reason, TOO_SLOW)
    with contextlib.suppress(Exception):
        await asyncio.wait_for(ws.close(code=TOO_SLOW, reason=reason), CLOSE_WAIT_S)

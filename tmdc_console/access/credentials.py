"""Credentials a browser can carry without handing them to every port of the host.

Cookies are sent to every port of a host, and SameSite counts another port as the same site: a
cookie holding the access token is the token, given to any server on 127.0.0.1:OTHER that a
page points the browser at. So the console sets no cookie. A browser proves itself three ways,
each of which it sends to this origin only:

- the token itself, kept by the console's own page in ``localStorage`` (per origin: scheme,
  host and port) after the printed ``/#token=...`` link (a fragment never leaves the browser),
  and sent as ``Authorization: Bearer`` by the page's own scripts;
- a **ticket** in a path, for viser's page and its websocket (viser's stock client cannot add a
  header, but builds its websocket URL from the page's path: ``/viser/t/<ticket>/`` ->
  ``/viser/t/<ticket>``). A ticket is drawn for a Bearer request and lapses
  :data:`TICKET_IDLE_S` after its last use (so viser's reconnects work while a tab is open);
- a **signed link** for a download (``?exp=...&sig=...``): an HMAC of the path and its expiry
  under a key drawn at each start, for that path and GET only, good for one to two
  :data:`LINK_TTL_S` (the expiry is rounded up to a whole period, so the links the Logs tab
  shows stay the same between refreshes).

All live in memory: a restart forgets every ticket and link, and the console's page draws new
ones from the token it keeps.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
import threading
import time
from collections.abc import Callable
from urllib.parse import parse_qs

TICKET_IDLE_S = 600.0
LINK_TTL_S = 3600.0
MAX_TICKETS = 256  # each tab draws one per load; the oldest go first


class Credentials:
    """Tickets and signed links of one console process. ``clock``: seconds, monotonic for
    tickets; links use wall time (their expiry is written in the link). ``ticket_idle_s``: how
    long a ticket lives unused (s; a process that prints one ticket for its whole run, such as
    ``hil fly --foxglove``, gives ``math.inf``)."""

    def __init__(
        self,
        clock: Callable[[], float] = time.monotonic,
        wall: Callable[[], float] = time.time,
        ticket_idle_s: float = TICKET_IDLE_S,
    ) -> None:
        self._key = secrets.token_bytes(32)
        self._idle_s = ticket_idle_s
        self._tickets: dict[str, float] = {}  # ticket -> last use (clock)
        self._lock = threading.Lock()
        self._clock, self._wall = clock, wall

    # ---- tickets ----------------------------------------------------------------------------------
    def new_ticket(self) -> str:
        t = secrets.token_urlsafe(24)
        with self._lock:
            self._expire()
            if len(self._tickets) >= MAX_TICKETS:
                del self._tickets[min(self._tickets, key=self._tickets.__getitem__)]
            self._tickets[t] = self._clock()
        return t

    def use_ticket(self, ticket: str) -> bool:
        """True (and the ticket's idle time restarts) if ``ticket`` is live."""
        with self._lock:
            self._expire()
            if ticket not in self._tickets:
                return False
            self._tickets[ticket] = self._clock()
            return True

    def _expire(self) -> None:
        now = self._clock()
        for t in [t for t, used in self._tickets.items() if now - used > self._idle_s]:
            del self._tickets[t]

    # ---- signed links -----------------------------------------------------------------------------
    def _sig(self, path: str, exp: int) -> str:
        return hmac.new(self._key, f"{exp}:{path}".encode(), hashlib.sha256).hexdigest()[:32]

    def sign(self, path: str) -> str:
        """``path`` (already percent-encoded, no query) with an expiry and its signature."""
        exp = int((self._wall() // LINK_TTL_S + 2) * LINK_TTL_S)
        return f"{path}?exp={exp}&sig={self._sig(path, exp)}"

    def signed(self, raw_path: str, query: str) -> bool:
        """Whether the request for ``raw_path`` (as sent, percent-encoded) with ``query`` carries
        a live signature for that path."""
        qs = parse_qs(query)
        try:
            exp, sig = int(qs["exp"][0]), qs["sig"][0]
        except (KeyError, ValueError, IndexError):
            return False
        return exp >= self._wall() and hmac.compare_digest(sig, self._sig(raw_path, exp))

"""The console's Host, Origin and token rules on the Foxglove stream's websocket handshake.

The stream is served by ``foxglove-websocket`` on ``websockets``' server, whose protocol class
answers each upgrade request in ``process_request`` before the handshake completes. There the
request is put in the shape of an ASGI websocket scope and checked by the console's own
:class:`~tmdc_console.access.rules.AccessRules`, which the web server's request guard applies
too: the same Host check (DNS rebinding), the same local-user check without a token, the same
token or ticket with one, the same Origin check (``--allowed-origin``). A refused request gets
the rules' status and reason as a plain HTTP response, and no websocket.
"""

from __future__ import annotations

import json
import warnings
from http import HTTPStatus
from typing import Any
from urllib.parse import urlsplit

from ..access.credentials import Credentials
from ..access.rules import AccessRules, GuardPolicy, Refused

with warnings.catch_warnings():  # the legacy server is the one foxglove-websocket runs on
    warnings.simplefilter("ignore", DeprecationWarning)
    from websockets.datastructures import Headers
    from websockets.legacy.server import WebSocketServerProtocol

HTTPResponse = tuple[HTTPStatus, list[tuple[str, str]], bytes]


def _address(value: Any) -> tuple[str, int] | None:
    return (str(value[0]), int(value[1])) if isinstance(value, tuple) and len(value) >= 2 else None


class HandshakeGuard:
    """Checks one upgrade request with the console's rules (see the module doc)."""

    def __init__(self, policy: GuardPolicy, credentials: Credentials) -> None:
        self._rules = AccessRules(policy, credentials)

    def refusal(
        self, path: str, headers: Headers, client: tuple[str, int] | None, server: tuple[str, int] | None
    ) -> HTTPResponse | None:
        """None if the request may open the stream, else the HTTP response that refuses it."""
        parts = urlsplit(path)
        scope = {
            "type": "websocket",
            "scheme": "ws",
            "path": parts.path or "/",
            "query_string": parts.query.encode("latin-1"),
            "headers": [(k.lower().encode("latin-1"), v.encode("latin-1")) for k, v in headers.raw_items()],
            "client": client,
            "server": server,
        }
        try:
            self._rules.admit(scope)
        except Refused as r:
            body = json.dumps({"detail": r.detail}).encode()
            return HTTPStatus(r.status), [("Content-Type", "application/json")], body
        return None


def guarded_protocol(guard: HandshakeGuard) -> type[WebSocketServerProtocol]:
    """A ``websockets`` server protocol that asks ``guard`` before every handshake (pass it to
    ``serve`` as ``create_protocol``)."""

    class GuardedProtocol(WebSocketServerProtocol):
        async def process_request(self, path: str, request_headers: Headers) -> HTTPResponse | None:
            transport = self.transport
            client = _address(transport.get_extra_info("peername"))
            server = _address(transport.get_extra_info("sockname"))
            return guard.refusal(path, request_headers, client, server)

    return GuardedProtocol

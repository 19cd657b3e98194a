"""Who may talk to the console: one ASGI middleware in front of every route, HTTP and both
websockets alike, so that no web page in the user's browser, no other user on the machine and
no stranger on the network can drive it.

Before any route runs, the console's access rules (:mod:`tmdc_console.access.rules`: Host,
local user, credential, Origin -- the same rules the Foxglove stream's handshake applies) decide
on the request; then, for HTTP:

- **Old-style links**: ``?token=`` on a page is moved into the address's fragment (``/#token=``),
  where the console's page keeps it in origin-scoped storage. No cookie is ever set: a browser
  sends cookies to every port of the host, so a cookie would be the token handed to any server
  there. No CORS is ever granted: a preflight from a foreign origin gets the rules' 403.
- **Body size**: request bodies over ``max_body`` bytes (1 MiB; the API takes small JSON) get a
  413 before the app reads them, whether announced by Content-Length or streamed. The one
  exception, :data:`STREAMED_PATHS` (a flight-log upload), is handed on unread: its route
  streams the body to a file, counting bytes against its own cap, and never holds it.

Every HTTP response, refusals included, carries the security headers of :mod:`.headers`: a
Content-Security-Policy (pages run only the console's own script files and connect only to the
console; API responses and downloads are sandboxed), no framing by another site (clickjacking
onto KILL or ARM) and no Referer.
"""

from __future__ import annotations

import json
from urllib.parse import parse_qs, quote

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from ..access.credentials import Credentials
from ..access.rules import PUBLIC_PATHS, AccessRules, GuardPolicy, Refused, request_headers
from .headers import security_headers

#: POST routes that stream their body to disk under their own cap (the access rules still apply)
STREAMED_PATHS = frozenset({"/api/logs/upload"})


class RequestGuard:
    """The ASGI middleware; see the module docstring for what it checks and in which order."""

    def __init__(self, app: ASGIApp, policy: GuardPolicy, credentials: Credentials | None = None) -> None:
        self.app, self.policy = app, policy
        self.rules = AccessRules(policy, credentials)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        try:
            headers = request_headers(scope)
            self.rules.check(scope, headers)
        except Refused as r:
            await _refuse(scope, send, r.status, r.detail)
            return
        if scope["type"] == "websocket":
            await self.app(scope, receive, send)
            return
        token_in_query = parse_qs(scope.get("query_string", b"").decode("latin-1")).get("token")
        if token_in_query and scope.get("method") == "GET" and scope["path"] in PUBLIC_PATHS:
            # an old-style link (?token=): the token moves into the fragment, which the browser keeps
            # to itself, and the console's page stores it per origin; the query is never a credential
            location = "/#token=" + quote(token_in_query[0], safe="")
            await send(
                {
                    "type": "http.response.start",
                    "status": 303,
                    "headers": [(b"location", location.encode()), *security_headers("/")],
                }
            )
            await send({"type": "http.response.body", "body": b""})
            return
        if not (scope.get("method") == "POST" and scope["path"] in STREAMED_PATHS):
            try:
                receive = await self._bounded_body(headers, receive)
            except Refused as r:
                await _refuse(scope, send, r.status, r.detail)
                return

        extra = security_headers(scope["path"])

        async def send_with_security_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                message = {**message, "headers": [*message.get("headers", []), *extra]}
            await send(message)

        await self.app(scope, receive, send_with_security_headers)

    async def _bounded_body(self, headers: dict[str, str], receive: Receive) -> Receive:
        """Read the whole body (at most ``max_body`` bytes) and hand the app a replay of it."""
        limit = self.policy.max_body
        too_big = Refused(413, f"request body over {limit} bytes")
        try:
            if int(headers.get("content-length", "0")) > limit:
                raise too_big
        except ValueError:
            raise Refused(400, "malformed Content-Length") from None
        chunks, size = [], 0
        while True:
            msg = await receive()
            if msg["type"] != "http.request":  # the client went away: let the app see it
                first = msg
                break
            chunks.append(msg.get("body", b""))
            size += len(chunks[-1])
            if size > limit:
                raise too_big
            if not msg.get("more_body", False):
                first = {"type": "http.request", "body": b"".join(chunks), "more_body": False}
                break
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return first
            return await receive()

        return replay


async def _refuse(scope: Scope, send: Send, status: int, detail: str) -> None:
    body = json.dumps({"detail": detail}).encode()
    headers = [
        (b"content-type", b"application/json"),
        (b"content-length", str(len(body)).encode()),
        *security_headers(scope.get("path", "")),
    ]
    if scope["type"] == "websocket":
        if "websocket.http.response" in scope.get("extensions", {}):  # ASGI's denial response: status and reason
            await send({"type": "websocket.http.response.start", "status": status, "headers": headers})
            await send({"type": "websocket.http.response.body", "body": body})
        else:  # closing before accepting is an HTTP 403 on the upgrade
            await send({"type": "websocket.close", "code": 1008})
        return
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})

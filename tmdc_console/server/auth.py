"""The access token: required on every request and websocket when the server listens beyond
loopback. Accepted as ``Authorization: Bearer <token>``, ``?token=<token>`` or the
``tmdc_token`` cookie, which a page request with ``?token=`` sets (browsers then need nothing
more, the viser websocket included)."""

from __future__ import annotations

import ipaddress
import secrets
from http.cookies import SimpleCookie
from urllib.parse import parse_qs, urlencode

from starlette.types import ASGIApp, Receive, Scope, Send
from starlette.websockets import WebSocket

COOKIE = "tmdc_token"


def is_loopback(host: str) -> bool:
    if host in ("localhost", ""):
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def new_token() -> str:
    return secrets.token_urlsafe(24)


def _presented(scope: Scope) -> tuple[str | None, bool]:
    """(token presented, came in the query string)."""
    headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}
    auth = headers.get("authorization", "")
    if auth.lower().startswith("bearer "):
        return auth[7:].strip(), False
    qs = parse_qs(scope.get("query_string", b"").decode("latin-1"))
    if "token" in qs:
        return qs["token"][0], True
    if "cookie" in headers:
        jar = SimpleCookie()
        jar.load(headers["cookie"])
        if COOKIE in jar:
            return jar[COOKIE].value, False
    return None, False


def _ok(presented: str | None, token: str) -> bool:
    return presented is not None and secrets.compare_digest(presented.encode(), token.encode())


def websocket_allowed(ws: WebSocket) -> bool:
    token = getattr(ws.app.state, "token", None)
    return token is None or _ok(_presented(ws.scope)[0], token)


class TokenGuard:
    """ASGI middleware: one check for HTTP and websockets alike."""

    def __init__(self, app: ASGIApp, token: str | None) -> None:
        self.app, self.token = app, token

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if self.token is None or scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        presented, in_query = _presented(scope)
        if not _ok(presented, self.token):
            if scope["type"] == "websocket":
                await send({"type": "websocket.close", "code": 1008})
                return
            body = b'{"detail":"an access token is required: ?token=... or Authorization: Bearer ..."}'
            await send({"type": "http.response.start", "status": 401, "headers": [(b"content-type", b"application/json")]})
            await send({"type": "http.response.body", "body": body})
            return
        if scope["type"] == "http" and in_query and scope.get("method") == "GET":
            # swap the query token for a cookie and drop it from the address bar
            qs = {k: v for k, v in parse_qs(scope.get("query_string", b"").decode("latin-1")).items() if k != "token"}
            location = scope["path"] + (("?" + urlencode(qs, doseq=True)) if qs else "")
            cookie = f"{COOKIE}={presented}; HttpOnly; SameSite=Strict; Path=/"
            await send(
                {
                    "type": "http.response.start",
                    "status": 303,
                    "headers": [(b"location", location.encode()), (b"set-cookie", cookie.encode())],
                }
            )
            await send({"type": "http.response.body", "body": b""})
            return
        await self.app(scope, receive, send)

"""Who may talk to the console: one ASGI middleware in front of every route, HTTP and both
websockets alike, so that no web page in the user's browser can drive it.

In order, before any route runs:

1. **Host** (DNS rebinding): without an access token only loopback names and addresses
   (``localhost``, ``127.0.0.1``, ``[::1]``, any loopback IP literal), the bind address and
   ``--allowed-host`` names are answered. A page on ``evil.example`` whose name was rebound to
   127.0.0.1 sends ``Host: evil.example``: 403. With a token the token guards, any Host is fine.
2. **Token** (beyond loopback): ``Authorization: Bearer``, ``?token=`` (swapped for an HttpOnly,
   SameSite=Strict cookie on page loads) or that cookie.
3. **Origin** (cross-site requests and websocket hijacking): a request that carries an Origin
   must carry the console's own (scheme, host and port of the request itself) or one given with
   ``--allowed-origin``; ``Origin: null`` is foreign. Browsers always send Origin on cross-site
   POSTs and on websocket upgrades; curl, Python and the project's CLI send none and work as
   before. A state-changing request that a browser marks ``Sec-Fetch-Site: cross-site`` or
   ``same-site`` without an Origin is refused too. No CORS is ever granted: a preflight from a
   foreign origin gets the same 403.
4. **Body size**: request bodies over ``max_body`` bytes (1 MiB; the API takes small JSON) get a
   413 before the app reads them, whether announced by Content-Length or streamed.

Every HTTP response, refusals included, carries the security headers of :mod:`.headers`: a
Content-Security-Policy (pages run only the console's own script files and connect only to the
console; API responses and downloads are sandboxed), no framing by another site (clickjacking
onto KILL or ARM) and no Referer.
"""

from __future__ import annotations

import ipaddress
import json
import secrets
from collections.abc import Iterable
from dataclasses import dataclass, field
from http.cookies import CookieError, SimpleCookie
from urllib.parse import parse_qs, quote, urlencode, urlsplit

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from .headers import security_headers

COOKIE = "tmdc_token"
MAX_BODY = 1 << 20  # bytes
LOOPBACK_NAMES = frozenset({"localhost"})
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
DEFAULT_PORTS = {"http": 80, "https": 443, "ws": 80, "wss": 443}


def is_loopback(host: str) -> bool:
    """A loopback name or address (an empty host is a local socket)."""
    host = host.strip("[]").lower()
    if host in LOOPBACK_NAMES or host == "":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def new_token() -> str:
    return secrets.token_urlsafe(24)


def split_host(value: str) -> tuple[str, int | None]:
    """``"[::1]:8000"`` -> ("::1", 8000); ``"Localhost."`` -> ("localhost", None). ValueError if
    the port is not a number."""
    value = value.strip().lower()
    if value.startswith("["):
        host, _, rest = value[1:].partition("]")
        port = rest[1:] if rest.startswith(":") else ""
    elif value.count(":") == 1:
        host, port = value.split(":")
    else:  # a bare name, IPv4, or an unbracketed IPv6 address
        host, port = value, ""
    return host.rstrip("."), (int(port) if port else None)


def normalise_origin(origin: str) -> str | None:
    """``scheme://host:port`` with the default port filled in; None for ``null`` or junk."""
    try:
        parts = urlsplit(origin.strip())
        port = parts.port
    except ValueError:
        return None
    scheme = parts.scheme.lower()
    if scheme not in DEFAULT_PORTS or not parts.hostname:
        return None
    scheme = {"ws": "http", "wss": "https"}.get(scheme, scheme)
    return f"{scheme}://{parts.hostname.rstrip('.')}:{port or DEFAULT_PORTS[scheme]}"


def same_origin_path(path: str) -> str:
    """``path`` as a redirect target that stays on this origin: one leading slash (``//host``
    would be another site) and percent-encoded (no CR/LF can split the header)."""
    return quote("/" + path.lstrip("/\\"), safe="/:@!$&'()*+,;=-._~")


@dataclass(frozen=True)
class GuardPolicy:
    """What the guard lets through. ``token`` None: loopback only, no token."""

    token: str | None = None
    bind_host: str = "127.0.0.1"
    allowed_hosts: frozenset[str] = field(default_factory=frozenset)
    allowed_origins: frozenset[str] = field(default_factory=frozenset)
    max_body: int = MAX_BODY

    @classmethod
    def build(
        cls,
        token: str | None = None,
        bind_host: str = "127.0.0.1",
        allowed_hosts: Iterable[str] = (),
        allowed_origins: Iterable[str] = (),
        max_body: int = MAX_BODY,
    ) -> GuardPolicy:
        """Validate and normalise the user's lists (ValueError naming a bad entry)."""
        hosts = set()
        for h in allowed_hosts:
            name, port = split_host(h)
            if not name or port is not None or "/" in name:
                raise ValueError(f"--allowed-host takes a host name or address without port or scheme, got {h!r}")
            hosts.add(name)
        origins = set()
        for o in allowed_origins:
            norm = normalise_origin(o)
            if norm is None or urlsplit(o).path not in ("", "/"):
                raise ValueError(f"--allowed-origin takes scheme://host[:port], got {o!r}")
            origins.add(norm)
        return cls(token, split_host(bind_host)[0], frozenset(hosts), frozenset(origins), max_body)

    def host_allowed(self, host: str) -> bool:
        return self.token is not None or is_loopback(host) or host == self.bind_host or host in self.allowed_hosts


def _headers(scope: Scope) -> dict[str, str]:
    """Request headers, lower-case names; of a repeated header the first counts, except Host
    and Origin, where a second one is refused (which one would a proxy in front believe?)."""
    out: dict[str, str] = {}
    for k, v in scope.get("headers", []):
        name = k.decode("latin-1").lower()
        if name in out and name in ("host", "origin"):
            raise Refused(400, f"more than one {name.capitalize()} header")
        out.setdefault(name, v.decode("latin-1"))
    return out


def _presented(scope: Scope, headers: dict[str, str]) -> tuple[str | None, bool]:
    """(token presented, came in the query string)."""
    auth = headers.get("authorization", "")
    if auth.lower().startswith("bearer "):
        return auth[7:].strip(), False
    qs = parse_qs(scope.get("query_string", b"").decode("latin-1"))
    if "token" in qs:
        return qs["token"][0], True
    if "cookie" in headers:
        jar = SimpleCookie()
        try:
            jar.load(headers["cookie"])
        except CookieError:
            return None, False
        if COOKIE in jar:
            return jar[COOKIE].value, False
    return None, False


class Refused(Exception):
    def __init__(self, status: int, detail: str) -> None:
        super().__init__(detail)
        self.status, self.detail = status, detail


class RequestGuard:
    """The ASGI middleware; see the module docstring for what it checks and in which order."""

    def __init__(self, app: ASGIApp, policy: GuardPolicy) -> None:
        self.app, self.policy = app, policy

    def check(self, scope: Scope, headers: dict[str, str]) -> tuple[str | None, bool]:
        """Raise Refused, or return (token presented, in the query string)."""
        pol = self.policy
        try:
            host, port = split_host(headers.get("host", ""))
        except ValueError:
            raise Refused(400, "malformed Host header") from None
        if not pol.host_allowed(host):
            raise Refused(
                403,
                f"Host {host!r} is not this console's: open it as http://127.0.0.1:PORT/ or http://localhost:PORT/ "
                "(or start it with --allowed-host NAME)",
            )
        presented, in_query = _presented(scope, headers)
        if pol.token is not None and not (
            presented is not None and secrets.compare_digest(presented.encode(), pol.token.encode())
        ):
            raise Refused(401, "an access token is required: ?token=... or Authorization: Bearer ...")
        origin = headers.get("origin")
        if origin is not None:
            scheme = {"ws": "http", "wss": "https"}.get(scope.get("scheme", "http"), scope.get("scheme", "http"))
            own = f"{scheme}://{host}:{port or DEFAULT_PORTS.get(scheme, 80)}"
            norm = normalise_origin(origin)
            if norm is None or (norm != own and norm not in pol.allowed_origins):
                raise Refused(
                    403, f"cross-origin request refused (Origin {origin!r}); add it with --allowed-origin if you trust it"
                )
        elif scope["type"] == "http" and scope.get("method") not in SAFE_METHODS:
            if headers.get("sec-fetch-site", "").strip().lower() in ("cross-site", "same-site"):
                raise Refused(403, "cross-site request refused")
        return presented, in_query

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        try:
            headers = _headers(scope)
            presented, in_query = self.check(scope, headers)
        except Refused as r:
            await _refuse(scope, send, r.status, r.detail)
            return
        if scope["type"] == "websocket":
            await self.app(scope, receive, send)
            return
        if in_query and scope.get("method") == "GET":
            # swap the query token for a cookie and drop it from the address bar
            qs = {k: v for k, v in parse_qs(scope.get("query_string", b"").decode("latin-1")).items() if k != "token"}
            location = same_origin_path(scope["path"]) + (("?" + urlencode(qs, doseq=True)) if qs else "")
            cookie = f"{COOKIE}={presented}; HttpOnly; SameSite=Strict; Path=/"
            await send(
                {
                    "type": "http.response.start",
                    "status": 303,
                    "headers": [
                        (b"location", location.encode()),
                        (b"set-cookie", cookie.encode()),
                        *security_headers(scope["path"]),
                    ],
                }
            )
            await send({"type": "http.response.body", "body": b""})
            return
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

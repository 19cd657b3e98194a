"""The console's access rules, decided on one request before anything serves it.

A request is given in the shape of an ASGI scope (``type`` "http" or "websocket", ``path``,
``query_string``, ``headers``, ``client``, ``server``, ``scheme``, ``method``): the web
server's guard hands its own, the Foxglove stream builds one from its handshake. In order:

1. **Host** (DNS rebinding): without an access token only loopback names and addresses
   (``localhost``, ``127.0.0.1``, ``[::1]``, any loopback IP literal), the bind address and
   ``--allowed-host`` names are answered. A page on ``evil.example`` whose name was rebound to
   127.0.0.1 sends ``Host: evil.example``: 403. With a token the token guards, any Host is fine.
2. **Local user** (without a token): a connection from this machine is answered only if the
   kernel says it belongs to the console's own user or root (:mod:`.peer`); another user's
   process is a neighbour, not the console's user (403).
3. **Credential** (with a token, beyond loopback; see :mod:`.credentials`): ``Authorization:
   Bearer`` with the token, a live ticket in viser's path (``/viser/t/<ticket>/`` and its
   websocket, or ``?ticket=`` on a websocket), or a signed link (GET of that path only). Pages
   and their static files carry no data and need none.
4. **Origin** (cross-site requests and websocket hijacking): a request that carries an Origin
   must carry the console's own (scheme, host and port of the request itself) or one given with
   ``--allowed-origin``; ``Origin: null`` is foreign. Browsers always send Origin on cross-site
   POSTs and on websocket upgrades; curl, Python and the project's CLI send none and work as
   before. A state-changing request that a browser marks ``Sec-Fetch-Site: cross-site`` or
   ``same-site`` without an Origin is refused too.

A refusal is :class:`Refused` with the HTTP status and the reason the client is told.
"""

from __future__ import annotations

import ipaddress
import secrets
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import parse_qs, urlsplit

from . import peer
from .credentials import Credentials

MAX_BODY = 1 << 20  # bytes
LOOPBACK_NAMES = frozenset({"localhost"})
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
#: pages and static files: no data, no actions, so no credential (their CSP keeps them inert)
PUBLIC_PATHS = frozenset({"/", "/favicon.ico", "/viser", "/viser/", "/docs", "/redoc", "/openapi.json"})
PUBLIC_PREFIXES = ("/web/", "/viser/assets/", "/static-offline-docs/")
#: viser's page and websocket under a ticket: /viser/t/<ticket>/ and /viser/t/<ticket>
TICKET_PREFIX = "/viser/t/"
DEFAULT_PORTS = {"http": 80, "https": 443, "ws": 80, "wss": 443}

#: an ASGI scope (or one built in its shape): what the rules read of a request
Scope = Mapping[str, Any]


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


@dataclass(frozen=True)
class GuardPolicy:
    """What the rules let through. ``token`` None: loopback only, no token."""

    token: str | None = None
    bind_host: str = "127.0.0.1"
    allowed_hosts: frozenset[str] = field(default_factory=frozenset)
    allowed_origins: frozenset[str] = field(default_factory=frozenset)
    max_body: int = MAX_BODY  # bytes of a request body (the web server's guard enforces it)
    #: without a token, answer loopback connections of this user (and root) only
    local_user_only: bool = True

    @classmethod
    def build(
        cls,
        token: str | None = None,
        bind_host: str = "127.0.0.1",
        allowed_hosts: Iterable[str] = (),
        allowed_origins: Iterable[str] = (),
        max_body: int = MAX_BODY,
        local_user_only: bool = True,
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
        return cls(
            token, split_host(bind_host)[0], frozenset(hosts), frozenset(origins), max_body, local_user_only and peer.available()
        )

    def host_allowed(self, host: str) -> bool:
        return self.token is not None or is_loopback(host) or host == self.bind_host or host in self.allowed_hosts


class Refused(Exception):
    """A request the rules refuse: the HTTP ``status`` and the ``detail`` the client is told."""

    def __init__(self, status: int, detail: str) -> None:
        super().__init__(detail)
        self.status, self.detail = status, detail


def request_headers(scope: Scope) -> dict[str, str]:
    """Request headers, lower-case names; of a repeated header the first counts, except Host
    and Origin, where a second one is refused (which one would a proxy in front believe?)."""
    out: dict[str, str] = {}
    for k, v in scope.get("headers", []):
        name = k.decode("latin-1").lower()
        if name in out and name in ("host", "origin"):
            raise Refused(400, f"more than one {name.capitalize()} header")
        out.setdefault(name, v.decode("latin-1"))
    return out


def _bearer(headers: dict[str, str]) -> str | None:
    auth = headers.get("authorization", "")
    return auth[7:].strip() if auth.lower().startswith("bearer ") else None


def _ticket(scope: Scope) -> str | None:
    """The ticket a request carries: in viser's path, or ``?ticket=`` on a websocket."""
    path = scope["path"]
    if path.startswith(TICKET_PREFIX):
        return path[len(TICKET_PREFIX) :].split("/", 1)[0] or None
    if scope["type"] == "websocket":
        return (parse_qs(scope.get("query_string", b"").decode("latin-1")).get("ticket") or [None])[0]
    return None


class AccessRules:
    """The rules of one console (its ``policy`` and the ``credentials`` it hands out); see the
    module doc for what is checked and in which order."""

    def __init__(self, policy: GuardPolicy, credentials: Credentials | None = None) -> None:
        self.policy = policy
        self.credentials = credentials or Credentials()

    def admit(self, scope: Scope) -> None:
        """Raise Refused if the request ``scope`` may not be served."""
        self.check(scope, request_headers(scope))

    def check(self, scope: Scope, headers: dict[str, str]) -> None:
        """Raise Refused if the request may not be served (``headers``: :func:`request_headers`)."""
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
        if pol.token is None:
            self._check_local_user(scope)
        else:
            self._check_credential(scope, headers)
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

    def _check_local_user(self, scope: Scope) -> None:
        client, server = scope.get("client"), scope.get("server")
        if not self.policy.local_user_only or not client or not server or not is_loopback(str(client[0])):
            return  # not TCP on loopback (a test transport, a Unix socket): nothing to ask the kernel
        if not peer.own_or_root(peer.peer_uid((str(client[0]), int(client[1])), (str(server[0]), int(server[1])))):
            raise Refused(403, "this console answers its own user's processes only (another local user, or an unknown one)")

    def _check_credential(self, scope: Scope, headers: dict[str, str]) -> None:
        bearer = _bearer(headers)
        token = self.policy.token or ""
        if bearer is not None and secrets.compare_digest(bearer.encode(), token.encode()):
            return
        path, method = scope["path"], scope.get("method", "GET")
        ticket = _ticket(scope)
        if ticket is not None and self.credentials.use_ticket(ticket):
            return
        if scope["type"] == "http" and method in ("GET", "HEAD"):
            if path in PUBLIC_PATHS or path.startswith(PUBLIC_PREFIXES):
                return
            raw = scope.get("raw_path") or path.encode()
            if self.credentials.signed(raw.decode("latin-1"), scope.get("query_string", b"").decode("latin-1")):
                return
        raise Refused(401, "an access token is required: Authorization: Bearer TOKEN (the console printed it at start)")

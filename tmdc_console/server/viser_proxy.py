"""One origin: the viser client page and its websocket, served through the FastAPI app.

viser runs its own HTTP + websocket server in a thread and cannot be mounted as ASGI, so the
page is served by the app -- unpacked into files by :mod:`.viser_page`, so that no inline script
runs on it -- and the websocket is relayed both ways, forwarding viser's ``viser-v<version>``
subprotocol. The client derives its websocket URL from the page URL: page /viser/ -> ws /viser.

The stock client also takes its websocket server from the page's own query
(``?websocket=ws://elsewhere/``) and plays recordings from ``?playbackPath=``: a link to
``/viser/?websocket=...`` would make the console's own origin run whatever GUI another server
sends. The page is therefore only ever served without a query but for a few display options
(:data:`DISPLAY_QUERY`); any other query is stripped by a redirect before the page loads, and the
page's Content-Security-Policy (``connect-src 'self'``) refuses a connection elsewhere anyway.

The internal viser server listens on a random 127.0.0.1 port that any local process (or a page
scanning ports) could reach, past the Host, Origin and token checks in front of the relay. So
it answers only the relay: :func:`start_internal_server` draws a secret per start, the relay
sends it in a header, and a hook placed first among viser's connection callbacks
(``viser.infra.WebsockServer.on_client_connect`` runs them before any message flows either way)
closes every other connection with 1008 before it sees or sends a single GUI message.
"""

from __future__ import annotations

import asyncio
import contextlib
import io
import logging
import secrets
from urllib.parse import parse_qsl, urlencode

import viser
import websockets
from fastapi import APIRouter, HTTPException, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import RedirectResponse, Response

from .stream_limits import SEND_TIMEOUT_S
from .viser_page import viser_page

#: query keys the stock client reads that only change how the page looks (never where it connects)
DISPLAY_QUERY = frozenset({"darkMode", "showStats", "fixedDpr", "hideViserLogo", "logCamera"})
#: the header that carries the per-start secret from the relay to the internal viser server
SECRET_HEADER = "X-TMDC-Relay"

log = logging.getLogger(__name__)


def start_internal_server() -> tuple[viser.ViserServer, str]:
    """A viser server on a random loopback port that refuses every connection but the relay's.

    Returns the server and the secret the relay must present in :data:`SECRET_HEADER`."""
    secret = secrets.token_urlsafe(32)
    with contextlib.redirect_stdout(io.StringIO()):  # viser prints its own (internal) URL
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    infra = server._websock_server  # noqa: SLF001 - viser 1.x keeps its websocket server here

    async def relay_only(conn) -> None:  # noqa: ANN001 - a viser.infra.WebsockClientConnection
        raw = infra._live_connections.get(conn.client_id)  # noqa: SLF001 - the handshake's request
        presented = raw.request.headers.get(SECRET_HEADER, "") if raw is not None and raw.request else ""
        if raw is not None and not secrets.compare_digest(presented.encode(), secret.encode()):
            log.warning("refused a direct connection to the internal viser port (no relay secret)")
            await raw.close(1008, "connect through the console's /viser relay")

    # first in line, before viser's own callbacks; connections accepted in the instant between
    # the server's start and this line are dropped (they reconnect and meet the check)
    infra._client_connect_cb.insert(0, relay_only)  # noqa: SLF001
    infra.disconnect_all_clients()
    return server, secret


router = APIRouter(include_in_schema=False)


@router.get("/viser")
def viser_no_slash() -> RedirectResponse:
    return RedirectResponse("/viser/")  # the page must end in / so its websocket is /viser


@router.get("/viser/t/{ticket}")
def ticket_no_slash(ticket: str) -> RedirectResponse:
    return RedirectResponse(f"/viser/t/{ticket}/")  # the page ends in / so its websocket is /viser/t/<ticket>


@router.get("/viser/", response_model=None)
@router.get("/viser/t/{ticket}/", response_model=None)
def page(request: Request) -> Response:
    """viser's page, at /viser/ or under a ticket (token mode: the guard checked the ticket)."""
    raw = request.url.query
    if raw:
        # decoded as the browser's URLSearchParams does (percent-escapes, '+'), so that
        # "?%77ebsocket=" is seen as the "websocket" it is
        pairs = parse_qsl(raw, keep_blank_values=True)
        kept = [(k, v) for k, v in pairs if k in DISPLAY_QUERY]
        if len(kept) != len(pairs) or urlencode(kept) != raw:
            return RedirectResponse(request.url.path + (f"?{urlencode(kept)}" if kept else ""), status_code=303)
    return Response(viser_page().html, media_type="text/html; charset=utf-8", headers={"Cache-Control": "no-cache"})


@router.get("/viser/assets/{name}")
def asset(name: str) -> Response:
    """The unpacked client's files; content-addressed names, so they are cached for good."""
    found = viser_page().assets.get(name)
    if found is None:
        raise HTTPException(status_code=404, detail="no such viser asset")
    return Response(found.body, media_type=found.media_type, headers={"Cache-Control": "public, max-age=31536000, immutable"})


@router.websocket("/viser")
@router.websocket("/viser/t/{ticket}")
async def viser_ws(ws: WebSocket) -> None:
    requested = ws.scope.get("subprotocols", [])
    try:
        upstream = await websockets.connect(
            f"ws://127.0.0.1:{ws.app.state.viser_port}/",
            subprotocols=requested or None,
            additional_headers={SECRET_HEADER: ws.app.state.viser_secret},
            max_size=None,  # scene messages can exceed the 1 MiB default
            compression=None,
            open_timeout=5,
        )
    except (TimeoutError, OSError, websockets.InvalidHandshake):
        await ws.close(code=1011)
        return
    await ws.accept(subprotocol=upstream.subprotocol)

    async def browser_to_viser() -> None:
        try:
            while True:
                msg = await ws.receive()
                if msg["type"] == "websocket.disconnect":
                    break
                if msg.get("bytes") is not None:
                    await upstream.send(msg["bytes"])
                elif msg.get("text") is not None:
                    await upstream.send(msg["text"])
        except (websockets.ConnectionClosed, WebSocketDisconnect, RuntimeError):
            pass
        finally:
            await upstream.close()

    async def viser_to_browser() -> None:
        try:
            async for data in upstream:
                send = ws.send_bytes(data) if isinstance(data, bytes) else ws.send_text(data)
                # a tab that reads nothing must not hold its relay (and viser's client) forever
                await asyncio.wait_for(send, SEND_TIMEOUT_S)
        except TimeoutError:
            log.warning("dropped a viser page that read nothing for %.0f s", SEND_TIMEOUT_S)
            await upstream.close()
        except (websockets.ConnectionClosed, WebSocketDisconnect, RuntimeError):
            pass  # either side went away (a closed tab is normal): just end the relay
        with contextlib.suppress(Exception):
            await ws.close(code=upstream.close_code or 1000, reason=upstream.close_reason or "")

    tasks = [asyncio.create_task(browser_to_viser()), asyncio.create_task(viser_to_browser())]
    _, pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    for t in pending:
        t.cancel()
    await asyncio.gather(*pending, return_exceptions=True)
    with contextlib.suppress(Exception):
        await upstream.close()

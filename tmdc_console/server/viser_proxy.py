"""One origin: the viser client page and its websocket, served through the FastAPI app.

viser runs its own HTTP + websocket server in a thread and cannot be mounted as ASGI, so the
page (one self-contained index.html in the viser package) is served from disk and the
websocket is relayed both ways, forwarding viser's ``viser-v<version>`` subprotocol. The
client derives its websocket URL from the page URL: page /viser/ -> ws /viser.
"""

from __future__ import annotations

import asyncio
import contextlib
from pathlib import Path

import viser
import websockets
from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse, RedirectResponse

VISER_PAGE = Path(viser.__file__).parent / "client" / "build" / "index.html"

router = APIRouter(include_in_schema=False)


@router.get("/viser")
def viser_no_slash() -> RedirectResponse:
    return RedirectResponse("/viser/")  # the page must end in / so its websocket is /viser


@router.get("/viser/")
def viser_page() -> FileResponse:
    return FileResponse(VISER_PAGE, headers={"Cache-Control": "no-cache"})


@router.websocket("/viser")
async def viser_ws(ws: WebSocket) -> None:
    requested = ws.scope.get("subprotocols", [])
    try:
        upstream = await websockets.connect(
            f"ws://127.0.0.1:{ws.app.state.viser_port}/",
            subprotocols=requested or None,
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
                await (ws.send_bytes(data) if isinstance(data, bytes) else ws.send_text(data))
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

"""Telemetry: recent rows over REST, a live stream over a websocket, recordings to download."""

from __future__ import annotations

import asyncio
import contextlib
import math
from pathlib import Path
from typing import Any
from urllib.parse import quote

from fastapi import APIRouter, HTTPException, Query, Response, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse, StreamingResponse

from ...live.session import Session
from ...live.telemetry import FIELDS
from ...recording.catalogue import list_recordings, recording_file, snapshot
from ..deps import SessionDep
from ..schemas import Recording, TelemetryRows, returns
from ..stream_limits import MAX_TELEMETRY_CLIENTS, drop_slow, refuse, send_within, slots_of

router = APIRouter(prefix="/api", tags=["telemetry"])

STREAM_HZ = 50.0


def _rows(rows) -> list[list[float | None]]:  # noqa: ANN001
    return [[None if not math.isfinite(v) else round(float(v), 6) for v in r] for r in rows]


@router.get("/telemetry", **returns(TelemetryRows), summary="Rows newer than `since` (sequence numbers), oldest first")
def telemetry(session: SessionDep, since: int = Query(0, ge=0), limit: int = Query(800, ge=1, le=20000)) -> dict[str, Any]:
    seq, rows = session.telemetry.since(since, limit=limit)
    return {"seq": seq, "fields": FIELDS, "rows": _rows(rows)}


@router.websocket("/telemetry/ws")
async def telemetry_ws(ws: WebSocket) -> None:
    """Pushes new rows about 50 times a second. A slow client gets the newest rows, never a
    backlog; a client that reads nothing for ``SEND_TIMEOUT_S`` is dropped (close 1008), one
    past ``MAX_TELEMETRY_CLIENTS`` is refused (close 1013, with the reason); a closed one just
    ends its task -- the loop never waits for anybody (see :mod:`..stream_limits`). (Host,
    Origin and token were checked before the upgrade, by the request guard.)"""
    slots = slots_of(ws.app, "telemetry", MAX_TELEMETRY_CLIENTS)
    if not slots.take():
        with contextlib.suppress(WebSocketDisconnect, RuntimeError):
            await refuse(ws, slots)
        return
    try:
        await ws.accept()
        await _stream(ws, ws.app.state.session)
    except (WebSocketDisconnect, RuntimeError):
        return
    finally:
        slots.give_back()


async def _stream(ws: WebSocket, session: Session) -> None:
    """The field names, then the rows new since the last send, every 1/STREAM_HZ s, until the
    client goes or is dropped for not reading."""
    seq = max(session.telemetry.seq - 1, 0)
    if not await send_within(ws, {"fields": FIELDS}):
        await drop_slow(ws, "telemetry")
        return
    while True:
        new_seq, rows = session.telemetry.since(seq, limit=400)
        if rows.shape[0]:
            if not await send_within(ws, {"seq": new_seq, "rows": _rows(rows)}):
                await drop_slow(ws, "telemetry")
                return
            seq = new_seq
        await asyncio.sleep(1.0 / STREAM_HZ)


@router.get("/recordings", **returns(list[Recording]), summary="Recorded flights in logs/, newest first")
def recordings(session: SessionDep) -> list[dict[str, Any]]:
    return list_recordings(session.logs_dir)


def _live_recorder(session: Session, path: Path) -> Any | None:
    """The recorder writing ``path`` right now, if it is this session's."""
    rec = session.run.live_recorder()
    return rec if rec is not None and rec.mcap_path == path else None


def download_path(name: str) -> str:
    """The download route of a recording, percent-encoded as a browser sends it."""
    return f"/api/recordings/{quote(name, safe='')}/download"


@router.get("/recordings/{name}/download", summary="A flight's MCAP file (opens in Foxglove, PlotJuggler, rosbags)")
def download(name: str, session: SessionDep) -> Response:
    """A finished recording as it is; the live one (or one a crash left unfinished) as a valid,
    closed MCAP of everything recorded up to this request."""
    try:
        path = recording_file(session.logs_dir, name)
    except ValueError as exc:
        raise HTTPException(status_code=400, detail=str(exc)) from None
    except FileNotFoundError as exc:
        raise HTTPException(status_code=404, detail=str(exc)) from None
    if (path.parent / "metadata.yaml").exists():
        return FileResponse(path, media_type="application/octet-stream", filename=f"{name}.mcap")
    try:
        snap = snapshot(path, _live_recorder(session, path))
    except (OSError, ValueError) as exc:
        raise HTTPException(status_code=409, detail=f"{name}: the recording cannot be read: {exc}") from None
    headers = {"Content-Length": str(snap.size), "Content-Disposition": f'attachment; filename="{name}.mcap"'}
    return StreamingResponse(snap.chunks(), media_type="application/octet-stream", headers=headers)

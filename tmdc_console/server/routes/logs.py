"""/api/logs: load a flight log (or a recording) as the plots' A/B reference, shift it in time."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fastapi import APIRouter, HTTPException
from pydantic import BaseModel, Field

from ...logio import LogError
from ..deps import SessionDep, run_on_loop, unprocessable

router = APIRouter(prefix="/api/logs", tags=["logs"])


class OverlayRequest(BaseModel):
    path: str = Field(description="a .bag, ROS 2 bag folder, .db3, .mcap or .ulg on the server, or a recording name in logs/")
    offset: float = Field(0.0, allow_inf_nan=False, ge=-3600, le=3600, description="s added to the log's time")


class OffsetRequest(BaseModel):
    offset: float = Field(allow_inf_nan=False, ge=-3600, le=3600)


def resolve(session, path: str) -> Path:  # noqa: ANN001
    p = Path(path)
    if not p.exists() and (session.logs_dir / path / "recording").is_dir():
        p = session.logs_dir / path / "recording"
    return p


@router.post("/overlay", summary="Import a flight log and overlay it on the live plots")
def load_overlay(req: OverlayRequest, session: SessionDep) -> dict[str, Any]:
    path = resolve(session, req.path)
    try:
        # importing can take a while: do it here, off the loop; only the swap happens between ticks
        summary = session.load_overlay(path, req.offset)
    except LogError as exc:
        raise unprocessable(["body", "path"], str(exc)) from None
    return summary


@router.put("/overlay/offset", summary="Shift the loaded log in time")
def set_offset(req: OffsetRequest, session: SessionDep) -> dict[str, Any]:
    run_on_loop(session, lambda s: s.set_overlay_offset(req.offset))
    return session.overlay or {}


@router.get("/overlay", summary="The loaded log's summary, metrics and offset")
def get_overlay(session: SessionDep) -> dict[str, Any]:
    if session.overlay is None:
        raise HTTPException(status_code=404, detail="no log loaded")
    return session.overlay

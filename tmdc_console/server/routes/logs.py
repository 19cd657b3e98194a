"""/api/logs: load a flight log (or a recording) as the plots' A/B reference, shift it in time."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fastapi import APIRouter, HTTPException
from pydantic import Field

from ...logio import LogError
from ..deps import SessionDep, StrictBody, confined_path, run_on_loop, unprocessable
from ..schemas import Overlay, returns

router = APIRouter(prefix="/api/logs", tags=["logs"])


class OverlayRequest(StrictBody):
    path: str = Field(
        min_length=1,
        max_length=1024,
        description="a recording name in logs/, or a .bag, ROS 2 bag folder, .db3, .mcap or .ulg under logs/ (relative to it)",
    )
    offset: float = Field(0.0, allow_inf_nan=False, ge=-3600, le=3600, description="s added to the log's time")


class OffsetRequest(StrictBody):
    offset: float = Field(allow_inf_nan=False, ge=-3600, le=3600)


def resolve(logs_dir: Path, path: str) -> Path:
    """A log inside ``logs_dir`` (a console run's folder stands for its recording)."""
    p = confined_path(logs_dir, path, ["body", "path"])
    return p / "recording" if (p / "recording").is_dir() else p


@router.post("/overlay", **returns(Overlay), summary="Import a flight log and overlay it on the live plots")
def load_overlay(req: OverlayRequest, session: SessionDep) -> dict[str, Any]:
    path = resolve(session.logs_dir, req.path)
    try:
        # importing can take a while: do it here, off the loop; only the swap happens between ticks
        summary = session.compare.load_overlay(path, req.offset)
    except LogError as exc:
        raise unprocessable(["body", "path"], str(exc)) from None
    return summary


@router.put("/overlay/offset", **returns(Overlay), summary="Shift the loaded log in time")
def set_offset(req: OffsetRequest, session: SessionDep) -> dict[str, Any]:
    run_on_loop(session, lambda s: s.compare.set_overlay_offset(req.offset))
    return session.compare.overlay or {}


@router.get("/overlay", **returns(Overlay), summary="The loaded log's summary, metrics and offset")
def get_overlay(session: SessionDep) -> dict[str, Any]:
    if session.compare.overlay is None:
        raise HTTPException(status_code=404, detail="no log loaded")
    return session.compare.overlay

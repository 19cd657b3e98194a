"""/api/logs: upload a flight log into the logs folder, load one (or a recording) as the plots'
A/B reference and for review, shift it in time."""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
from pathlib import Path
from typing import Any

from fastapi import APIRouter, HTTPException, Query, Request
from pydantic import Field
from starlette.concurrency import run_in_threadpool
from starlette.requests import ClientDisconnect

from ...live.log_import import fly_beside
from ...logio import LogError
from ..deps import SessionDep, StrictBody, confined_path, run_on_loop, unprocessable
from ..schemas import Overlay, SimulatedBeside, UploadedLog, returns

UPLOAD_CAP = 512 << 20  # bytes: the largest log the console takes by upload (a bigger one: copy it into logs/)
UPLOAD_DIR = "uploads"  # under the logs folder
UPLOAD_SUFFIXES = (".ulg", ".bag", ".mcap", ".db3")
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,120}")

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


@router.post(
    "/overlay/simulate",
    **returns(SimulatedBeside),
    summary="Fly the log under review in the simulator, on the console's vehicle and preset, and compare",
)
def simulate_overlay(session: SessionDep) -> dict[str, Any]:
    ov = session.compare.overlay
    if ov is None:
        raise HTTPException(status_code=409, detail="no log under review: POST /api/logs/overlay first")
    try:  # in a child process under the import limits, as the Logs tab does it; the loop flies on
        res = fly_beside(Path(ov["path"]), session.vehicle, session.preset, session.compare.import_limits)
    except (OSError, ValueError) as exc:  # LogError is a ValueError
        raise unprocessable(["path"], str(exc)) from None
    return {k: v for k, v in vars(res).items() if k != "image"}


def _free_name(folder: Path, name: str) -> Path:
    """``folder / name``, or ``stem-2.suffix`` ... if that is taken."""
    p = folder / name
    k = 2
    while p.exists():
        p = folder / f"{Path(name).stem}-{k}{Path(name).suffix}"
        k += 1
    return p


@router.post(
    "/upload",
    **returns(UploadedLog),
    summary="Upload a flight log (.ulg, .bag, .mcap, .db3) into logs/uploads, streamed to disk",
    description=f"The request body is the file's bytes (any content type). It is written to a temporary file in "
    f"logs/{UPLOAD_DIR} as it arrives, never held in memory, and refused past {UPLOAD_CAP >> 20} MiB (413: the "
    "partial file is removed). A ROS 2 bag folder cannot be uploaded: upload its .mcap or .db3.",
    openapi_extra={
        "requestBody": {
            "required": True,
            "description": "the log file's bytes, streamed",
            "content": {"application/octet-stream": {"schema": {"type": "string", "format": "binary"}}},
        }
    },
)
async def upload_log(
    request: Request,
    session: SessionDep,
    name: str = Query(
        min_length=1, max_length=121, description="the file's name: letters, digits, . _ -, ending .ulg .bag .mcap or .db3"
    ),
) -> dict[str, Any]:
    if not _NAME.fullmatch(name) or not name.lower().endswith(UPLOAD_SUFFIXES):
        raise unprocessable(
            ["query", "name"], f"a file name of letters, digits, '.', '_', '-' ending {', '.join(UPLOAD_SUFFIXES)}, got {name!r}"
        )
    cap = UPLOAD_CAP
    announced = request.headers.get("content-length")
    if announced is not None and announced.isdigit() and int(announced) > cap:
        raise HTTPException(
            status_code=413, detail=f"the log is over the {cap} bytes the console takes by upload: copy it into logs/"
        )
    folder = session.logs_dir / UPLOAD_DIR
    folder.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=".upload-", suffix=".partial", dir=folder)
    tmp = Path(tmp_name)
    size = 0
    try:
        with os.fdopen(fd, "wb") as fh:
            async for chunk in request.stream():
                size += len(chunk)
                if size > cap:
                    raise HTTPException(
                        status_code=413, detail=f"the log is over the {cap} bytes the console takes by upload: copy it into logs/"
                    )
                await run_in_threadpool(fh.write, chunk)
        if size == 0:
            raise unprocessable(["body"], "the upload is empty (0 bytes)")
        dest = _free_name(folder, name)
        os.replace(tmp, dest)
    except ClientDisconnect:
        tmp.unlink(missing_ok=True)
        raise HTTPException(status_code=400, detail="the upload stopped before its end: nothing kept") from None
    except OSError as exc:  # a full disk
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise HTTPException(status_code=507, detail=f"the log could not be written: {exc.strerror or exc}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return {"name": dest.name, "path": f"{UPLOAD_DIR}/{dest.name}", "bytes": size}

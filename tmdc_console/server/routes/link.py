"""/api/link: fly a vehicle on a MAVLink link instead of the simulator, dry run, reconnect."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException
from pydantic import Field

from ...hil.profile import HIL_DIR, looks_like_url
from ..deps import SessionDep, StrictBody, run_on_loop, unprocessable

router = APIRouter(prefix="/api/link", tags=["link"])


class PlantRequest(StrictBody):
    link: str | None = Field(
        None,
        max_length=256,
        description="a link URL (udpin:..., udpout:..., tcp:..., /dev/ttyACM0,921600) or a profile name in hil/; null for the simulator",
    )


class DryRunRequest(StrictBody):
    on: bool


@router.get("", summary="Link status: connection, vehicle mode and arming, rates, latency, drops, last failsafe")
def status(session: SessionDep) -> dict[str, Any]:
    st = session.link_status()
    if st is None:
        raise HTTPException(status_code=404, detail="the console is flying the simulator (PUT /api/link to connect a vehicle)")
    return st


@router.get("/profiles", summary="Link profiles shipped in hil/")
def profiles() -> list[str]:
    return sorted(p.stem for p in HIL_DIR.glob("*.yaml"))


@router.put("", summary="Connect to a vehicle (always in dry run) or go back to the simulator")
def use_plant(req: PlantRequest, session: SessionDep) -> dict[str, Any]:
    if req.link is not None and not looks_like_url(req.link) and req.link not in profiles():
        # a profile file elsewhere on the server is the command line's business (serve --link FILE)
        raise unprocessable(
            ["body", "link"], f"not a link URL nor a profile in hil/: {req.link!r}; profiles: {', '.join(profiles())}"
        )
    run_on_loop(session, lambda s: s.use_plant(req.link))
    return {"plant": "mavlink" if session.is_link else "simulation", "link": session.link_status()}


@router.put("/dry_run", summary="Dry run on (nothing leaves) or off (set points may leave after arming)")
def dry_run(req: DryRunRequest, session: SessionDep) -> dict[str, Any]:
    run_on_loop(session, lambda s: s.set_dry_run(req.on))
    return session.link_status() or {}


@router.post("/reconnect", summary="Leave failsafe or kill: reopen the link (nothing streams until the next arm)")
def reconnect(session: SessionDep) -> dict[str, Any]:
    run_on_loop(session, lambda s: s.reconnect())
    return session.link_status() or {}

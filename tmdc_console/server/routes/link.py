"""/api/link: fly a vehicle on a MAVLink link instead of the simulator, dry run, reconnect."""

from __future__ import annotations

import socket
from typing import Annotated, Any

from fastapi import APIRouter, HTTPException
from pydantic import Field

from ...hil.link import LinkError, parse_url, serial_device
from ...hil.profile import HIL_DIR
from ...live.session import Session
from ..deps import SessionDep, StrictBody, run_on_loop, unprocessable
from ..schemas import LinkStatus, NoLink, PlantAnswer, returns

router = APIRouter(prefix="/api/link", tags=["link"])

#: the link's status, or {} when the console flies the simulator (the command did nothing)
LinkOrNothing = Annotated[LinkStatus | NoLink, Field(union_mode="left_to_right")]


class PlantRequest(StrictBody):
    link: str | None = Field(
        None,
        max_length=256,
        description="a link URL (udpin:..., udpout:..., tcp:..., /dev/ttyACM0,921600) or a profile name in hil/; null for the simulator",
    )


class DryRunRequest(StrictBody):
    on: bool


@router.get(
    "", **returns(LinkStatus), summary="Link status: connection, vehicle mode and arming, rates, latency, drops, last failsafe"
)
def status(session: SessionDep) -> dict[str, Any]:
    st = session.link_status()
    if st is None:
        raise HTTPException(status_code=404, detail="the console is flying the simulator (PUT /api/link to connect a vehicle)")
    return st.as_dict()


def link_dict(session: Session) -> dict[str, Any] | None:
    """The link's status as the API writes it; None in simulation."""
    st = session.link_status()
    return st.as_dict() if st is not None else None


@router.get("/profiles", summary="Link profiles shipped in hil/")
def profiles() -> list[str]:
    return sorted(p.stem for p in HIL_DIR.glob("*.yaml"))


def check_link(link: str) -> None:
    """A profile name in hil/ or a link URL that may be opened; else a 422 with the reason.

    A profile file elsewhere on the server is the command line's business (serve --link FILE).
    A serial path must resolve to a character device under /dev, and the refusal is the same
    whatever the path names or whether it exists: the API opens no other file and tells
    nothing about the disk."""
    names = profiles()
    if link in names:
        return
    try:
        u = parse_url(link)
        if u.kind == "serial":
            serial_device(u.device)
        else:
            _resolve(u.host)
    except LinkError as exc:
        hint = "" if str(exc).startswith("a serial link") else f"; or a profile in hil/: {', '.join(names)}"
        raise unprocessable(["body", "link"], f"{exc}{hint}") from None


def _resolve(host: str) -> None:
    try:
        socket.gethostbyname(host)
    except (OSError, UnicodeError):  # UnicodeError: a label IDNA cannot encode
        name = host if len(host) <= 40 else host[:40] + "..."
        raise LinkError(f"link URL: host {name!r} is not known here (an IPv4 address or a resolvable name)") from None


@router.put("", **returns(PlantAnswer), summary="Connect to a vehicle (always in dry run) or go back to the simulator")
def use_plant(req: PlantRequest, session: SessionDep) -> dict[str, Any]:
    if req.link is not None:
        check_link(req.link)
    run_on_loop(session, lambda s: s.use_plant(req.link))
    return {"plant": session.run.caps.kind, "link": link_dict(session)}


@router.put(
    "/dry_run", **returns(LinkOrNothing), summary="Dry run on (nothing leaves) or off (set points may leave after arming)"
)
def dry_run(req: DryRunRequest, session: SessionDep) -> dict[str, Any]:
    run_on_loop(session, lambda s: s.set_dry_run(req.on))
    return link_dict(session) or {}


@router.post(
    "/reconnect", **returns(LinkOrNothing), summary="Leave failsafe or kill: reopen the link (nothing streams until the next arm)"
)
def reconnect(session: SessionDep) -> dict[str, Any]:
    run_on_loop(session, lambda s: s.reconnect())
    return link_dict(session) or {}

"""/api/session/ticket: what a browser tab needs to open viser's page in token mode (see
:mod:`tmdc_console.access.credentials`): a ticket for the page's path and a signed link to the recordings."""

from __future__ import annotations

from fastapi import APIRouter, Request
from pydantic import BaseModel, Field

from ...access.credentials import TICKET_IDLE_S, Credentials

router = APIRouter(prefix="/api/session", tags=["session"])


class Ticket(BaseModel):
    ticket: str = Field(description="opens viser's page and its websocket; lapses after idle_s unused")
    viser: str = Field(description="the page to open: /viser/t/<ticket>/")
    idle_s: float = Field(description="seconds without use after which the ticket lapses (s)")
    recordings: str = Field(description="a signed link to GET /api/recordings (for a plain browser link)")


@router.post("/ticket", summary="A ticket for viser's page (the token stays in the tab; no cookie is set)")
def ticket(request: Request) -> Ticket:
    creds: Credentials = request.app.state.credentials
    t = creds.new_ticket()
    return Ticket(ticket=t, viser=f"/viser/t/{t}/", idle_s=TICKET_IDLE_S, recordings=creds.sign("/api/recordings"))

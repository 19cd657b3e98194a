"""The one KILL: what ``POST /api/flight/kill`` and ``tmdc-console kill`` both call."""

from __future__ import annotations

from typing import Any

from ..live.session import Session


def kill_now(session: Session, reason: str) -> dict[str, Any]:
    """Motors off at once, from any thread: never waits for the control loop (it may be busy,
    stuck or restarting; :meth:`Session.kill` takes only its own short lock). Returns the answer
    both callers give: the motor state, the kill record and the link's status (None without)."""
    killed = session.kill(reason)
    # the motors are off now; the pilot's own state follows on the loop's next pass
    link = session.link_status()
    return {"flight": "disarmed", "motors": "off", "killed": killed, "link": link.as_dict() if link is not None else None}

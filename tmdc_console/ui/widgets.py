"""What every tab of the console's GUI shares: numbers as text, work handed to the session's loop
with the browser that asked told how it went, and a per-browser confirmation dialog.

The tab modules (:mod:`.fly_tab`, :mod:`.link_tab`, ...) and :mod:`.panels` import these from
here; this module imports none of them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from ..live.session import Session
from .markup import md

#: ``submit(ev, fn, done=None)``: queue ``fn(session)`` on the loop; a refusal is reported to the
#: browser of ``ev`` (red), and ``done``, if given, once it is applied (green)
Submit = Callable[..., None]


def fmt(x: float | None, unit: str = "", digits: int = 2) -> str:
    """``x`` with ``digits`` decimals and its unit; a dash for None or a non-finite number."""
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}f}{unit}"


def submit(session: Session, ev: Any, fn: Callable[[Session], Any], done: str | None = None) -> None:
    """Queue ``fn(session)`` on the loop; report refusals to the browser that asked."""
    client = getattr(ev, "client", None)

    def report(fut) -> None:  # noqa: ANN001
        exc = fut.exception()
        if exc is not None and client is not None:
            client.add_notification("Not applied", str(exc), color="red", auto_close_seconds=6.0)
        elif done and client is not None:
            client.add_notification(done, "", color="green", auto_close_seconds=2.0)

    session.submit(fn, wait=False).add_done_callback(report)


def confirm(ev: Any, submit: Submit, title: str, body: str, yes: str, fn: Callable[[Session], Any]) -> None:
    """A per-browser confirmation dialog: nothing happens until its button is pressed, then
    ``fn(session)`` is submitted."""
    client = ev.client
    if client is None:
        return
    with client.gui.add_modal(title) as modal:
        client.gui.add_markdown(md(body))
        ok = client.gui.add_button(yes, color="red")
        cancel = client.gui.add_button("Cancel")

        def do(e: Any) -> None:
            modal.close()
            submit(e, fn, f"{yes}: requested")

        ok.on_click(do)
        cancel.on_click(lambda _e: modal.close())


def confirm_arm(ev: Any, submit: Submit) -> None:
    """Arming on a link asks first (the Fly tab's Arm and the Link tab's Arm... both come here)."""
    confirm(
        ev,
        submit,
        "Arm the vehicle?",
        "The console will stream set points, switch the vehicle to OFFBOARD and ARM it. Propellers will spin. KILL stays one click away.",
        "ARM",
        lambda s: s.arm(confirm=True),
    )

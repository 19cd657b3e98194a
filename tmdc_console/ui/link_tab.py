"""The Link tab of one browser tab: fly a vehicle on a MAVLink link instead of the simulator.

- A link profile (``hil/*.yaml``) or a link URL; Connect (always in dry run) or back to the simulator.
- Dry run on / off (off asks first), Arm (asks first), Disarm, Reconnect.
- A banner that says what is being sent -- nothing (dry run), set points (live), or nothing until
  Reconnect (failsafe, killed) -- mirrored on the plant line of the main controls, and the link's
  details (:func:`~.link_text.link_lines`).
"""

from __future__ import annotations

from typing import Any

import viser

from ..hil.profile import HIL_DIR
from ..live.session import Session
from .link_text import link_lines
from .markup import code, md, text
from .widgets import Submit, confirm, confirm_arm


class LinkTab:
    """Builds the tab into the current container of ``gui``; ``submit(ev, fn, done)`` runs
    ``fn(session)`` on the loop and reports back; ``plant_md`` is the main controls' plant line,
    which :meth:`refresh` keeps."""

    def __init__(self, gui: viser.GuiApi, session: Session, submit: Submit, plant_md: viser.GuiMarkdownHandle) -> None:
        self.gui, self.session, self._submit, self.plant_md = gui, session, submit, plant_md

        gui.add_markdown(
            "Fly a vehicle on a MAVLink link (PX4-style offboard attitude) instead of the simulator. "
            "A new link always starts in **dry run**: set points are computed, shown and logged as *would send*; nothing is sent or armed."
        )
        names = tuple(sorted(p.stem for p in HIL_DIR.glob("*.yaml"))) or ("udp_test_vehicle",)
        self.link_profile = gui.add_dropdown(
            "Link profile", options=names, initial_value="udp_test_vehicle" if "udp_test_vehicle" in names else names[0]
        )
        self.link_url = gui.add_text(
            "or a link URL", initial_value="", hint="udpin:0.0.0.0:14540, udpout:HOST:PORT, tcp:HOST:PORT, /dev/ttyACM0,921600"
        )
        plant = gui.add_button_group("Plant", options=("Connect (dry run)", "Back to simulation"))
        plant.on_click(self._on_plant)
        self.link_banner = gui.add_markdown("")
        ctl = gui.add_button_group("Link", options=("Dry run on", "Dry run off...", "Arm...", "Disarm", "Reconnect"))
        ctl.on_click(self._on_link_control)
        self.link_md = gui.add_markdown("")

    def _on_plant(self, ev: Any) -> None:
        if ev.target.value == "Back to simulation":
            self._submit(ev, lambda s: s.use_plant(None), "Simulator")
            return
        link = self.link_url.value.strip() or self.link_profile.value
        self._submit(ev, lambda s: s.use_plant(link), f"Connected to {link} (dry run)")

    def _on_link_control(self, ev: Any) -> None:
        what = ev.target.value
        if what == "Dry run on":
            self._submit(ev, lambda s: s.set_dry_run(True), "Dry run on")
        elif what == "Dry run off...":
            confirm(
                ev,
                self._submit,
                "Leave dry run?",
                "Set points will be SENT to the vehicle once it is armed. Arming still needs its own confirmation.",
                "Leave dry run",
                lambda s: s.set_dry_run(False),
            )
        elif what == "Arm...":
            confirm_arm(ev, self._submit)
        elif what == "Disarm":
            self._submit(ev, lambda s: s.disarm())
        elif what == "Reconnect":
            self._submit(ev, lambda s: s.reconnect(), "Reconnecting")

    def refresh(self) -> None:
        """The plant line, the banner (simulator, dry run, dry run off, live, failsafe) and the link's details."""
        st = self.session.link_status()
        if st is None:
            self.plant_md.content = "Plant: **simulated vehicle**"
            self.link_banner.content = "*Simulator: nothing to arm or send.*"
            self.link_md.content = ""
            return
        state = st.state.value
        live = not st.dry_run and state in ("arming", "armed")
        if state in ("failsafe", "killed"):
            why = st.last_failsafe.reason if st.last_failsafe is not None else ""
            banner = f"**{text(state.upper())}** — nothing streams until Reconnect. {text(why)}"
        elif live:
            banner = f"**LIVE — {text(state.upper())}**: commands are being SENT to the vehicle on {code(st.url)}"
        elif st.dry_run:
            banner = f"**DRY RUN** on {code(st.url)} — set points computed and logged as *would send* ({st.would_send}); nothing is sent or armed"
        else:
            banner = f"**Dry run OFF**, not armed ({text(state)}) on {code(st.url)}: arming will send set points"
        if not st.signing:
            banner += " · **unsigned link** (see below)"
        self.link_banner.content = md(banner)
        self.plant_md.content = md(banner)
        self.link_md.content = md("\n".join(link_lines(st)))

"""The Fly tab of one browser tab: fly the vehicle by hand.

- Controller preset (switched in flight, bumpless) and vehicle file.
- Arm / Take off / Hover / Land, with the take-off height; on a link, Arm asks first and Take off
  waits for an armed vehicle.
- Set points per axis (position or velocity) and yaw.
- Camera presets for the 3D view.
"""

from __future__ import annotations

import math
import shlex
from typing import Any

import viser

from ..core import PRESETS
from ..live.replay import write_replay
from ..live.session import Session
from ..vehicle import VEHICLE_DIR
from .markup import code, md
from .scene import SceneView
from .widgets import Submit, confirm_arm


class FlyTab:
    """Builds the tab into the current container of ``gui``; ``submit(ev, fn, done)`` runs
    ``fn(session)`` on the loop and reports back; ``scene`` is the tab's 3D view (camera presets)."""

    def __init__(self, gui: viser.GuiApi, session: Session, submit: Submit, scene: SceneView) -> None:
        self.gui, self.session, self._submit, self.scene = gui, session, submit, scene
        s = session
        self.preset = gui.add_dropdown(
            "Controller", options=tuple(PRESETS), initial_value=s.preset, hint="Switch in flight: bumpless."
        )
        self.preset.on_update(
            lambda ev: (
                ev.client
                and self._submit(ev, lambda ss, v=ev.target.value: ss.book.set_preset(v), f"Controller {ev.target.value}")
            )
        )
        vehicles = tuple(sorted(p.stem for p in VEHICLE_DIR.glob("*.yaml")))
        self.vehicle = gui.add_dropdown(
            "Vehicle file", options=vehicles, initial_value=s.vehicle.name if s.vehicle.name in vehicles else vehicles[0]
        )
        self.vehicle.on_update(
            lambda ev: (
                ev.client and self._submit(ev, lambda ss, v=ev.target.value: ss.set_vehicle(v), f"Flying {ev.target.value}")
            )
        )
        self.takeoff_z = gui.add_number("Take-off height (m)", initial_value=0.5, min=0.1, max=2.5, step=0.05)
        flight = gui.add_button_group("Flight", options=("Arm", "Take off", "Hover", "Land"))
        flight.on_click(self._on_flight)
        with gui.add_folder("Set points", expand_by_default=True):
            self.axis_mode: dict[str, Any] = {}
            self.axis_value: dict[str, Any] = {}
            for ax, default in (("x", 0.0), ("y", 0.0), ("z", 0.5)):
                self.axis_mode[ax] = gui.add_dropdown(f"{ax} mode", options=("position", "velocity"), initial_value="position")
                self.axis_value[ax] = gui.add_number(f"{ax}* (m or m/s)", initial_value=default, step=0.05, min=-3.5, max=3.5)
                btn = gui.add_button(f"Set {ax}")
                btn.on_click(
                    lambda ev, a=ax: self._submit(
                        ev, lambda ss: ss.pilot.set_axis(a, self.axis_mode[a].value, float(self.axis_value[a].value))
                    )
                )
            self.yaw_deg = gui.add_number("yaw* (deg)", initial_value=0.0, step=5.0, min=-180.0, max=180.0)
            gui.add_button("Set yaw").on_click(
                lambda ev: self._submit(ev, lambda ss: ss.pilot.set_yaw(math.radians(float(self.yaw_deg.value))))
            )
        gui.add_button(
            "Reproduce headless",
            hint="Write this flight as a replay file: `tmdc-console replay FILE` flies it again, tick for tick.",
        ).on_click(self._reproduce)
        cam = gui.add_button_group("Camera", options=("follow", "side", "top"))
        cam.on_click(lambda ev: ev.client and self.scene.camera_preset(ev.client, ev.target.value, self.session.scene))
        self.replay_md = gui.add_markdown("")
        gui.add_markdown("*The 3D view's detail (or none: plots only) is the **View** at the top of the plots.*")

    def _reproduce(self, ev: Any) -> None:
        """Write the replay file on the loop (one instant of the flight) and say the command."""
        s = self.session

        def done(fut: Any) -> None:
            if ev.client is None:
                return
            try:
                path = fut.result()
            except ValueError as exc:  # a vehicle on a link: nothing to replay
                ev.client.add_notification("Not reproducible", str(exc), color="yellow", auto_close_seconds=8.0)
                return
            cmd = f"tmdc-console replay {shlex.quote(str(path))}"
            ev.client.add_notification("Replay file written", f"Run: {cmd}", color="green", auto_close_seconds=20.0)
            self.replay_md.content = md(f"Reproduce headless: {code(cmd)}")

        s.submit(write_replay, wait=False).add_done_callback(done)

    def _on_flight(self, ev: Any) -> None:
        action = ev.target.value
        z = float(self.takeoff_z.value)
        if action == "Arm" and self.session.run.caps.confirm_arm:
            confirm_arm(ev, self._submit)
            return
        if action == "Take off" and self.session.run.caps.confirm_arm and not self.session.pilot.armed:
            if ev.client is not None:
                ev.client.add_notification(
                    "Arm first",
                    "On a link, arm (with its confirmation) before taking off.",
                    color="yellow",
                    auto_close_seconds=6.0,
                )
            return
        fns = {
            "Arm": lambda s: s.arm(),
            "Take off": lambda s: (s.arm(), s.pilot.takeoff(z)),
            "Hover": lambda s: s.pilot.hover(),
            "Land": lambda s: s.pilot.land(),
        }
        self._submit(ev, fns[action])

    def sync_preset(self) -> None:
        """The session's preset changed (loop thread): show it without re-sending it."""
        if self.preset.value != self.session.preset:
            self.preset.value = self.session.preset

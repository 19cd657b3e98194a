"""The Scenario tab of one browser tab: what happens to the vehicle, on demand.

- Grasps (centred, heavy, off-centre) and release; pushes of a set force, direction and duration.
- The fan and wind gusts; battery level, loop rates and jitter, SLAM latency and dropouts, rotor
  vibration.
- Scenario files: run one from a fresh flight, or go back to manual flight.
- The event list (flight time) under it, refreshed by the tab's pump (:meth:`ScenarioTab.refresh_events`).
"""

from __future__ import annotations

import time
from typing import Any

import viser

from ..live.session import Session
from ..scenarios.model import SCENARIO_DIR
from .markup import md, text
from .widgets import Submit

PUSH_DIRECTIONS = {"down": (0, 0, -1), "up": (0, 0, 1), "+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0)}


class ScenarioTab:
    """Builds the tab into the current container of ``gui``; ``submit(ev, fn, done)`` runs
    ``fn(session)`` on the loop (every injection goes through ``Session.inject``)."""

    def __init__(self, gui: viser.GuiApi, session: Session, submit: Submit) -> None:
        self.gui, self.session, self._submit = gui, session, submit
        grasp = gui.add_button_group("Grasp", options=("centre 0.7 kg", "heavy 1.2 kg", "release"))
        grasp.on_click(self._on_grasp)
        with gui.add_folder("Off-centre grasp", expand_by_default=False):
            self.oc_mass = gui.add_number("mass (kg)", initial_value=0.15, min=0.01, max=3.0, step=0.01)
            jaw = self.session.vehicle.gripper.jaw if self.session.vehicle.gripper else (0.5, 0.0, -0.15)
            self.oc_offset = gui.add_vector3("offset (m, body)", initial_value=tuple(jaw), step=0.01)
            gui.add_button("Grasp off-centre").on_click(
                lambda ev: self._inject(
                    ev,
                    "grasp",
                    {
                        "mass": float(self.oc_mass.value),
                        "offset": tuple(self.oc_offset.value),
                        "name": f"w{time.time_ns() % 10000}",
                    },
                )
            )
        with gui.add_folder("Push", expand_by_default=True):
            self.push_force = gui.add_number("force (N)", initial_value=15.0, min=0.0, max=100.0, step=0.5)
            self.push_dir = gui.add_dropdown("direction", options=tuple(PUSH_DIRECTIONS), initial_value="down")
            self.push_dur = gui.add_number("duration (s)", initial_value=0.3, min=0.02, max=5.0, step=0.05)
            self.push_btn = gui.add_button("Push 15 N", color="orange")
            self.push_btn.on_click(self._on_push)
            self.push_force.on_update(lambda ev: setattr(self.push_btn, "label", f"Push {float(ev.target.value):g} N"))
        with gui.add_folder("Fan and wind", expand_by_default=False):
            self.fan_on = gui.add_checkbox("Fan on", initial_value=False)
            self.fan_strength = gui.add_number("fan strength (N)", initial_value=10.0, min=0.0, max=60.0, step=0.5)
            self.fan_turb = gui.add_number("fan turbulence (N)", initial_value=2.0, min=0.0, max=20.0, step=0.5)
            self.fan_on.on_update(lambda ev: ev.client and self._apply_fan(ev))
            self.fan_strength.on_update(lambda ev: ev.client and self.fan_on.value and self._apply_fan(ev))
            self.gust_rms = gui.add_number("gusts RMS (N)", initial_value=0.4, min=0.0, max=10.0, step=0.05)
            gusts = gui.add_button_group("Gusts", options=("start", "stop"))
            gusts.on_click(
                lambda ev: self._inject(ev, "gusts", {"rms": float(self.gust_rms.value) if ev.target.value == "start" else 0.0})
            )
        with gui.add_folder("Battery, rates, sensors", expand_by_default=False):
            bat = gui.add_button_group("Battery", options=("full", "half", "aged"))
            bat.on_click(lambda ev: self._inject(ev, "battery", {"level": ev.target.value}))
            self.rate_scale = gui.add_number("loop-rate scale", initial_value=1.0, min=0.1, max=3.0, step=0.05)
            self.rate_jitter = gui.add_number("jitter (+- ms)", initial_value=0.0, min=0.0, max=20.0, step=0.5)
            gui.add_button("Apply rates").on_click(
                lambda ev: self._inject(
                    ev, "rates", {"scale": float(self.rate_scale.value), "jitter_ms": float(self.rate_jitter.value)}
                )
            )
            self.latency = gui.add_number("SLAM latency (s)", initial_value=0.03, min=0.0, max=0.5, step=0.005)
            gui.add_button("Apply latency").on_click(
                lambda ev: self._inject(ev, "sensor", {"latency": float(self.latency.value)})
            )
            self.dropout = gui.add_number("SLAM dropout (s)", initial_value=1.0, min=0.1, max=30.0, step=0.1)
            gui.add_button("Drop SLAM").on_click(lambda ev: self._inject(ev, "sensor", {"dropout": float(self.dropout.value)}))
            self.vibration = gui.add_number(
                "rotor vibration (m/s^2)",
                initial_value=2.0,
                min=0.0,
                max=50.0,
                step=0.5,
                hint="Peak acceleration one rotor's imbalance puts on the accelerometer at hover thrust; the 80 Hz "
                "IMU's averaging aliases it into a slow wobble. 0 = balanced rotors.",
            )
            gui.add_button("Apply vibration").on_click(
                lambda ev: self._inject(ev, "sensor", {"vibration": float(self.vibration.value)})
            )
        with gui.add_folder("Scenario files", expand_by_default=False):
            names = tuple(sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml")))
            self.scenario_pick = gui.add_dropdown(
                "scenario", options=names, initial_value="hover_push" if "hover_push" in names else names[0]
            )
            run = gui.add_button_group("Run", options=("Run scenario", "Manual flight"))
            run.on_click(
                lambda ev: (
                    self._submit(
                        ev, lambda s, n=self.scenario_pick.value: s.reset(scenario=n), f"Running {self.scenario_pick.value}"
                    )
                    if ev.target.value == "Run scenario"
                    else self._submit(ev, lambda s: s.reset(), "Manual flight")
                )
            )
        self.events_md = gui.add_markdown("")

    def _inject(self, ev: Any, kind: str, params: dict[str, Any]) -> None:
        self._submit(ev, lambda s: s.inject(kind, params))

    def _on_grasp(self, ev: Any) -> None:
        what = ev.target.value
        if what == "release":
            self._inject(ev, "release", {})  # the most recently grasped payload
        else:
            mass = 0.7 if what.startswith("centre") else 1.2
            self._inject(
                ev,
                "grasp",
                {"mass": mass, "where": "centre", "name": f"{'centre' if mass < 1 else 'heavy'}_{time.time_ns() % 10000}"},
            )

    def _on_push(self, ev: Any) -> None:
        f = float(self.push_force.value)
        d = PUSH_DIRECTIONS[self.push_dir.value]
        self._inject(ev, "push", {"force": tuple(f * c for c in d), "duration": float(self.push_dur.value)})

    def _apply_fan(self, ev: Any) -> None:
        self._inject(
            ev,
            "fan",
            {
                "enabled": bool(self.fan_on.value),
                "strength": float(self.fan_strength.value),
                "turbulence": float(self.fan_turb.value),
            },
        )

    def refresh_events(self) -> None:
        """The last events of the flight, newest first, on the flight's clock."""
        evs = self.session.timeline.events[-8:]
        self.events_md.content = md(
            (
                "**Events** (flight time):\n"
                + "\n".join(f"- {e.t - (self.session.armed_at or 0.0):.1f} s {text(e.label)}" for e in evs[::-1])
            )
            if evs
            else ""
        )

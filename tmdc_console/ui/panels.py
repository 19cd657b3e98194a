"""The console's GUI (viser), generated from the declarations it shows.

- Main panel (docked right): session controls and status, then tabs Fly / Gains / Scenario /
  Tune / Logs. Every declared gain gets a slider (range, step, unit and description from its
  declaration, description as hover text) with -10 % / +10 % / reset buttons; switches get
  checkboxes. No other control is a slider, so the page has exactly one slider per gain.
- Plots panel (docked left): live uPlot charts at the scene rate and the live metrics.

Callbacks run on viser's thread pool; they never touch the controller: they hand work to the
session's loop (``Session.submit``), which applies it between two ticks.
"""

from __future__ import annotations

import contextlib
import logging
import math
import threading
import time
from typing import Any

import numpy as np
import viser
import viser.uplot as uplot

from ..core import PRESETS, Gains, spec, specs
from ..core.gains import block_names
from ..scenarios.model import SCENARIO_DIR
from ..server.session import SPEEDS, Session
from ..server.telemetry import INDEX
from ..sweep.jobs import JobRunner
from ..vehicle import VEHICLE_DIR
from .scene import SceneView
from .sweeps_panel import SweepsPanel

log = logging.getLogger(__name__)

SCENE_HZ = 30.0
#: event kinds on the events chart, with their level and colour
EVENT_LEVELS = (
    ("grasp", "#2ca02c"),
    ("release", "#bcbd22"),
    ("push", "#d62728"),
    ("fan", "#1f77b4"),
    ("gusts", "#17becf"),
    ("other", "#7f7f7f"),
)
PLOT_POINTS = 240
PUSH_DIRECTIONS = {"down": (0, 0, -1), "up": (0, 0, 1), "+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0)}
TUNING_ORDER = """**The paper's tuning order** (TMAF first, then the loops around it; z first, then x and y):

1. **TMAF** alpha_z, beta_z — step z, watch thrust and e_a settle without ringing.
2. **PID_v z** — step z again: rise without a velocity overshoot.
3. **PID_p z**, then **PID_omega** (yaw) — step z, then yaw.
4. **PID_v x, y**, then **PID_p x, y** — step x and y.

Each step below is measured after 6 s: rise time (10-90 %), overshoot, settling (2 cm or 5 %).
"""


def _fmt(x: float | None, unit: str = "", digits: int = 2) -> str:
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}f}{unit}"


class ConsoleUI:
    """All of the browser UI for one :class:`Session`."""

    def __init__(self, server: viser.ViserServer, session: Session, jobs: JobRunner | None = None) -> None:
        self.server = server
        self.session = session
        self.jobs = jobs
        self.scene = SceneView(server)
        self.sliders: dict[str, viser.GuiSliderHandle] = {}
        self.switches: dict[str, viser.GuiCheckboxHandle] = {}
        self._stop = threading.Event()
        self._frame = 0
        self._last_frame_t = time.perf_counter()
        self._plots_frozen = False
        self._building = True
        self._window = 20.0
        server.gui.configure_theme(control_width="large", show_share_button=False, brand_color=(40, 90, 160))
        server.gui.set_panel_label("TMDC Console")
        self._build_main()
        self._build_plots()
        self._building = False
        self.scene.build(session.vehicle, session.workspace)
        session.on_change(self._on_session_change)
        server.on_client_connect(self._on_connect)

    # ---- lifecycle ----------------------------------------------------------------------------
    def start(self) -> None:
        self._thread = threading.Thread(target=self._publish_loop, name="tmdc-ui", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()

    def _on_connect(self, client: viser.ClientHandle) -> None:
        client.camera.up_direction = (0.0, 0.0, 1.0)
        client.camera.position = (-2.6, -2.6, 1.6)
        client.camera.look_at = (0.0, 0.0, 0.3)

    def _submit(self, ev: Any, fn, done: str | None = None) -> None:  # noqa: ANN001
        """Queue ``fn(session)`` on the loop; report refusals to the browser that asked."""
        client = getattr(ev, "client", None)

        def report(fut) -> None:  # noqa: ANN001
            exc = fut.exception()
            if exc is not None and client is not None:
                client.add_notification("Not applied", str(exc), color="red", auto_close_seconds=6.0)
            elif done and client is not None:
                client.add_notification(done, "", color="green", auto_close_seconds=2.0)

        self.session.submit(fn, wait=False).add_done_callback(report)

    def _on_kill(self, ev: Any) -> None:
        """KILL never queues behind the loop: it answers with the loop busy, stuck or restarting."""
        self.session.kill("KILL from the page")
        client = getattr(ev, "client", None)
        if client is not None:
            client.add_notification("Motors off", "", color="green", auto_close_seconds=2.0)

    # ---- main panel ---------------------------------------------------------------------------
    def _build_main(self) -> None:
        gui = self.server.gui
        self.server.gui.main_panel.dock_right()
        self.status_md = gui.add_markdown("starting ...")
        ctl = gui.add_button_group("Simulation", options=("Pause", "Resume", "Step 0.1 s", "Reset"))
        ctl.on_click(self._on_sim_control)
        self.speed = gui.add_dropdown("Speed", options=tuple(f"x{s:g}" for s in SPEEDS), initial_value=f"x{self.session.speed:g}")
        self.speed.on_update(lambda ev: ev.client and self._submit(ev, lambda s, v=float(ev.target.value[1:]): s.set_speed(v)))
        self.plant_md = gui.add_markdown("")
        self.kill = gui.add_button(
            "KILL motors", color="red", hint="Motors off at once, in the air too (the vehicle falls); on a link, a forced disarm."
        )
        self.kill.on_click(self._on_kill)
        tabs = gui.add_tab_group()
        with tabs.add_tab("Fly", viser.Icon.PLANE):
            self._build_fly()
        with tabs.add_tab("Gains", viser.Icon.ADJUSTMENTS):
            self._build_gains()
        with tabs.add_tab("Scenario", viser.Icon.BOLT):
            self._build_scenario()
        with tabs.add_tab("Tune", viser.Icon.CHART_LINE):
            self._build_tune()
        with tabs.add_tab("Logs", viser.Icon.FILE_DOWNLOAD):
            self._build_logs()
        with tabs.add_tab("Link", viser.Icon.ANTENNA):
            self._build_link()

    def _on_sim_control(self, ev: Any) -> None:
        action = ev.target.value
        if action == "Pause":
            self._submit(ev, lambda s: s.pause(True))
        elif action == "Resume":
            self._submit(ev, lambda s: s.pause(False))
        elif action == "Step 0.1 s":
            self._submit(ev, lambda s: s.single_step(0.1))
        elif action == "Reset":
            self._submit(ev, lambda s: s.reset(), "New flight")

    def _build_fly(self) -> None:
        gui = self.server.gui
        s = self.session
        self.preset = gui.add_dropdown(
            "Controller", options=tuple(PRESETS), initial_value=s.preset, hint="Switch in flight: bumpless."
        )
        self.preset.on_update(
            lambda ev: (
                ev.client and self._submit(ev, lambda ss, v=ev.target.value: ss.set_preset(v), f"Controller {ev.target.value}")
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
        shadows = gui.add_checkbox(
            "Shadows",
            initial_value=True,
            hint="Ground shadows show the height; turn them off on a slow (software-rendered) display.",
        )
        shadows.on_update(lambda ev: self.scene.set_shadows(bool(ev.target.value)))
        cam = gui.add_button_group("Camera", options=("follow", "side", "top"))
        cam.on_click(lambda ev: ev.client and self.scene.camera_preset(ev.client, ev.target.value, self.session.scene))

    def _on_flight(self, ev: Any) -> None:
        action = ev.target.value
        z = float(self.takeoff_z.value)
        if action == "Arm" and self.session.is_link:
            self._confirm_arm(ev)
            return
        if action == "Take off" and self.session.is_link and not self.session.pilot.armed:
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

    # ---- gains --------------------------------------------------------------------------------
    def _build_gains(self) -> None:
        gui = self.server.gui
        row = gui.add_button_group("All gains", options=("Reset all to paper", "Undo"))
        row.on_click(self._on_all_gains)
        self.diff_md = gui.add_markdown("")
        with gui.add_folder("Profiles", expand_by_default=False):
            self.profile_name = gui.add_text("Profile name", initial_value="my-tuning")
            gui.add_button("Save profile").on_click(
                lambda ev: self._submit(
                    ev, lambda s, n=self.profile_name.value: (s.save_profile(n), self._refresh_profiles()), "Saved"
                )
            )
            self.profile_pick = gui.add_dropdown("Saved profiles", options=tuple(self.session.profiles()) or ("(none)",))
            gui.add_button("Load profile").on_click(
                lambda ev: self._submit(ev, lambda s, n=self.profile_pick.value: s.load_profile(n), "Loaded")
            )
        by_block: dict[str, list] = {b: [] for b in block_names()}
        for sp in specs():
            by_block[sp.block].append(sp)
        g = self.session.gains
        for block, items in by_block.items():
            with gui.add_folder(items[0].block_title, expand_by_default=block in ("tmaf", "pid_v")):
                for sp in items:
                    hint = f"{sp.description} [{sp.unit}]" + (f" range {sp.min:g} .. {sp.max:g}" if sp.kind == "gain" else "")
                    if sp.kind == "switch":
                        box = gui.add_checkbox(sp.name, initial_value=bool(g.get(sp.key)), hint=sp.description)
                        box.on_update(lambda ev, k=sp.key: ev.client and self._set_gain(ev, k, bool(ev.target.value)))
                        self.switches[sp.key] = box
                        continue
                    sl = gui.add_slider(
                        f"{sp.name} ({sp.unit})",
                        min=sp.min,
                        max=sp.max,
                        step=sp.step,
                        initial_value=float(g.get(sp.key)),
                        hint=hint,
                    )
                    sl.on_update(lambda ev, k=sp.key: ev.client and self._set_gain(ev, k, float(ev.target.value)))
                    self.sliders[sp.key] = sl
                    nudge = gui.add_button_group("", options=("-10 %", "+10 %", "reset"))
                    nudge.on_click(lambda ev, k=sp.key: self._nudge(ev, k, ev.target.value))
        self._refresh_diff()

    def _set_gain(self, ev: Any, key: str, value: float | bool) -> None:
        asked = time.time()

        def apply(s: Session) -> None:
            s.set_gains(s.gains.with_updates({key: value}), note="slider", requested_wall=asked)

        self._submit(ev, apply)

    def _nudge(self, ev: Any, key: str, what: str) -> None:
        sp = spec(key)

        def apply(s: Session) -> None:
            cur = float(s.gains.get(key))
            if what == "reset":
                new = float(sp.default)
            else:
                new = cur * (1.1 if what == "+10 %" else 0.9)
                new = min(max(round(new / sp.step) * sp.step, sp.min), sp.max)
            s.set_gains(s.gains.with_updates({key: new}), note=what)

        self._submit(ev, apply)

    def _on_all_gains(self, ev: Any) -> None:
        if ev.target.value == "Undo":

            def undo(s: Session) -> None:
                if not s.undo_gains():
                    raise ValueError("nothing to undo")

            self._submit(ev, undo)
        else:
            self._submit(ev, lambda s: s.set_gains(Gains(), note="reset all"), "The paper's gains")

    def _refresh_diff(self) -> None:
        diff = self.session.gains.diff()
        if not diff:
            self.diff_md.content = "*All gains at the paper's defaults.*"
            return
        lines = [
            f"- `{k}`: {a:g} → **{b:g}**" if not isinstance(a, bool) else f"- `{k}`: {a} → **{b}**" for k, (a, b) in diff.items()
        ]
        self.diff_md.content = "**Changed from default:**\n" + "\n".join(lines)

    def _refresh_profiles(self) -> None:
        names = tuple(self.session.profiles()) or ("(none)",)
        self.profile_pick.options = names

    def _on_session_change(self, what: str) -> None:
        """Session changed (loop thread): mirror it in the widgets without re-sending."""
        if what in ("gains", "reset"):
            g = self.session.gains
            for key, sl in self.sliders.items():
                v = float(g.get(key))
                if sl.value != v:
                    sl.value = v  # fires on_update with client None: ignored there
            for key, box in self.switches.items():
                if box.value != bool(g.get(key)):
                    box.value = bool(g.get(key))
            self._refresh_diff()
        if what == "preset" and self.preset.value != self.session.preset:
            self.preset.value = self.session.preset
        if what in ("vehicle", "reset"):
            self.scene.build(self.session.vehicle, self.session.workspace)

    # ---- scenario panel -------------------------------------------------------------------------
    def _build_scenario(self) -> None:
        gui = self.server.gui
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

    # ---- tuning assistant -----------------------------------------------------------------------
    def _build_tune(self) -> None:
        gui = self.server.gui
        gui.add_markdown(TUNING_ORDER)
        self.step_size = {
            "z": gui.add_number("z step (m)", initial_value=0.2, min=0.02, max=1.0, step=0.01),
            "x": gui.add_number("x step (m)", initial_value=0.3, min=0.02, max=1.5, step=0.01),
            "y": gui.add_number("y step (m)", initial_value=0.3, min=0.02, max=1.5, step=0.01),
            "yaw": gui.add_number("yaw step (deg)", initial_value=30.0, min=2.0, max=90.0, step=1.0),
        }
        for ax in ("z", "x", "y", "yaw"):
            grp = gui.add_button_group(f"Step {ax}", options=(f"+{ax}", f"-{ax}"))
            grp.on_click(lambda ev, a=ax: self._step(ev, a, 1.0 if ev.target.value.startswith("+") else -1.0))
        self.steps_md = gui.add_markdown("*No steps yet: hover, then press a step.*")
        with gui.add_folder("Sweeps and auto-tunes", expand_by_default=False):
            self.sweeps = SweepsPanel(self.server, self.session, self.jobs, self._submit)

    def _step(self, ev: Any, axis: str, sign: float) -> None:
        size = float(self.step_size[axis].value)
        if axis == "yaw":
            size = math.radians(size)
        self._submit(ev, lambda s: s.tuning_step(axis, sign * size))

    def _refresh_steps(self) -> None:
        steps = self.session.steps
        if not steps:
            return
        lines = ["| axis | step | rise | overshoot | settling | gains changed |", "|---|---|---|---|---|---|"]
        for st in steps[-8:][::-1]:
            unit = " rad" if st.axis == "yaw" else " m"
            changed = (
                ", ".join(f"{k}={v:g}" if not isinstance(v, bool) else f"{k}={v}" for k, v in st.gains_changed.items()) or "paper"
            )
            if st.done:
                lines.append(
                    f"| {st.axis} | {st.start:.2f}→{st.end:.2f}{unit} | {_fmt(st.rise_s, ' s')} | {_fmt(st.overshoot_pct, ' %', 0)} | {_fmt(st.settling_s, ' s')} | {changed} |"
                )
            else:
                lines.append(f"| {st.axis} | {st.start:.2f}→{st.end:.2f}{unit} | measuring... | | | {changed} |")
        self.steps_md.content = "\n".join(lines)

    # ---- logs -------------------------------------------------------------------------------------
    def _build_logs(self) -> None:
        gui = self.server.gui
        gui.add_button("Keep this flight as A/B reference").on_click(
            lambda ev: self._submit(
                ev,
                lambda s: (
                    setattr(s, "reference", s.trace()),
                    setattr(s, "reference_label", f"{s.status.get('scenario')} [{s.preset}]"),
                ),
                "Reference kept",
            )
        )
        self.logs_md = gui.add_markdown("")

    def _refresh_logs(self) -> None:
        from ..server.recordings import list_recordings

        recs = list_recordings(self.session.logs_dir)[:12]
        cur = self.session.recording_dir
        lines = ["**Recordings** (ROS 2 MCAP: opens in Foxglove, PlotJuggler, rosbags)"]
        for r in recs:
            mark = " *(recording now)*" if cur is not None and r["path"] == str(cur.parent) else ""
            lines.append(f"- [{r['name']}](/api/recordings/{r['name']}/download) — {r['size_mb']:.1f} MB{mark}")
        ref = self.session.reference_label
        lines.append(f"\nA/B reference on the plots: **{ref or 'none (reset a flight, or keep one)'}**")
        self.logs_md.content = "\n".join(lines)

    # ---- the MAVLink link ---------------------------------------------------------------------------
    def _build_link(self) -> None:
        gui = self.server.gui
        from ..hil.profile import HIL_DIR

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
            self._confirm(
                ev,
                "Leave dry run?",
                "Set points will be SENT to the vehicle once it is armed. Arming still needs its own confirmation.",
                "Leave dry run",
                lambda s: s.set_dry_run(False),
            )
        elif what == "Arm...":
            self._confirm_arm(ev)
        elif what == "Disarm":
            self._submit(ev, lambda s: s.disarm())
        elif what == "Reconnect":
            self._submit(ev, lambda s: s.reconnect(), "Reconnecting")

    def _confirm_arm(self, ev: Any) -> None:
        self._confirm(
            ev,
            "Arm the vehicle?",
            "The console will stream set points, switch the vehicle to OFFBOARD and ARM it. Propellers will spin. KILL stays one click away.",
            "ARM",
            lambda s: s.arm(confirm=True),
        )

    def _confirm(self, ev: Any, title: str, body: str, yes: str, fn) -> None:  # noqa: ANN001
        """A per-browser confirmation dialog: nothing happens until its button is pressed."""
        client = ev.client
        if client is None:
            return
        with client.gui.add_modal(title) as modal:
            client.gui.add_markdown(body)
            ok = client.gui.add_button(yes, color="red")
            cancel = client.gui.add_button("Cancel")

            def do(e: Any) -> None:
                modal.close()
                self._submit(e, fn, f"{yes}: requested")

            ok.on_click(do)
            cancel.on_click(lambda _e: modal.close())

    def _refresh_link(self) -> None:
        st = self.session.link_status()
        if st is None:
            self.plant_md.content = "Plant: **simulated vehicle**"
            self.link_banner.content = "*Simulator: nothing to arm or send.*"
            self.link_md.content = ""
            return
        live = not st["dry_run"] and st["state"] in ("arming", "armed")
        if st["state"] in ("failsafe", "killed"):
            banner = f"**{st['state'].upper()}** — nothing streams until Reconnect. {((st.get('last_failsafe') or {}).get('reason') or '')}"
        elif live:
            banner = f"**LIVE — {st['state'].upper()}**: commands are being SENT to the vehicle on {st['url']}"
        elif st["dry_run"]:
            banner = f"**DRY RUN** on {st['url']} — set points computed and logged as *would send* ({st.get('would_send', 0)}); nothing is sent or armed"
        else:
            banner = f"**Dry run OFF**, not armed ({st['state']}) on {st['url']}: arming will send set points"
        self.link_banner.content = banner
        self.plant_md.content = banner
        lat = st.get("latency_ms") or {}
        fs = st.get("last_failsafe") or {}
        top_in = ", ".join(f"{k} {v:.0f}" for k, v in sorted((st.get("rates_in") or {}).items(), key=lambda kv: -kv[1])[:5])
        self.link_md.content = "\n".join(
            [
                f"- state **{st['state']}**, link {'ok' if st.get('link_ok') else 'DOWN'}, signing {'on' if st.get('signing') else 'off'}",
                f"- vehicle: {'seen' if st.get('vehicle_seen') else 'not seen'}, mode **{st.get('vehicle_mode') or '–'}**, {'ARMED' if st.get('vehicle_armed') else 'disarmed'}, landed state {st.get('landed_state')}",
                f"- in (Hz): {top_in or '–'}",
                f"- out: set points {st.get('setpoint_rate', 0):.0f} Hz, sent {st.get('setpoints_sent', 0)}, would send {st.get('would_send', 0)}, held {st.get('held', 0)}, clipped {st.get('clipped', 0)}",
                f"- round trip {_fmt(st.get('rtt_ms'), ' ms', 2)}; state-to-set-point latency median {_fmt(lat.get('median'), ' ms', 2)}, p99 {_fmt(lat.get('p99'), ' ms', 2)}",
                f"- dropped {st.get('dropped', 0)}, rejected {st.get('rejected') or {}}",
                f"- last failsafe: {fs.get('kind', 'none')} {('— ' + fs['reason']) if fs.get('reason') else ''}",
                f"- last error: {st.get('last_error') or '–'}; vehicle says: {st.get('statustext') or '–'}",
            ]
        )

    # ---- plots panel --------------------------------------------------------------------------------
    def _build_plots(self) -> None:
        gui = self.server.gui
        panel = gui.add_panel()
        panel.dock_left()
        panel.set_width(560)
        self.plots: dict[str, Any] = {}
        with panel.add_tab("Live", viser.Icon.CHART_LINE) as tab:
            self._live_tab = tab
            self.window_pick = gui.add_dropdown("Window", options=("10 s", "20 s", "30 s", "60 s"), initial_value="20 s", order=1)
            self.window_pick.on_update(lambda ev: setattr(self, "_window", float(ev.target.value.split()[0])))
            self.freeze = gui.add_checkbox("Pause plots", initial_value=False, order=2)
            self.freeze.on_update(lambda ev: setattr(self, "_plots_frozen", bool(ev.target.value)))
            self._plots_have_ref = False
            self._make_ab_plots(False)
            self._plot("tmaf", [("dGamma (%)", "#2ca02c"), ("e_a (m/s^2)", "#9467bd")], "dGamma / e_a", order=5)
            self._plot("xy", [("x - x*", "#1f77b4"), ("y - y*", "#ff7f0e")], "error (m)", order=6)
            self._plot("tilt", [("tilt", "#8c564b"), ("roll*", "#e377c2"), ("pitch*", "#17becf")], "deg", order=7)
            self._plot("events", [(f"{k} ({i + 1})", c) for i, (k, c) in enumerate(EVENT_LEVELS)], "event", order=8, height=110)
        with panel.add_tab("Metrics", viser.Icon.LIST):
            self.metrics_md = gui.add_markdown("")

    def _plot(self, name: str, labels: list[tuple[str, str]], y_label: str, order: float, height: int = 165) -> None:
        old = self.plots.pop(name, None)
        if old is not None:
            old.remove()
        series = [uplot.Series(label="t (s)")] + [uplot.Series(label=lab, stroke=col, width=1.5) for lab, col in labels]
        # while the panel is being built we are inside the tab already; later (a reference
        # appeared) the plot must be put back into it
        ctx = contextlib.nullcontext() if self._building else self._live_tab
        with ctx:
            self.plots[name] = self.server.gui.add_uplot(
                data=tuple([np.zeros(2)] * (len(labels) + 1)),
                series=tuple(series),
                scales={"x": uplot.Scale(time=False, auto=True), "y": uplot.Scale(auto=True)},
                axes=(uplot.Axis(label="t (s)"), uplot.Axis(label=y_label)),
                legend=uplot.Legend(show=True),
                height=height,
                order=order,
            )

    def _make_ab_plots(self, with_reference: bool) -> None:
        """z and thrust, with the A/B reference series when there is a reference."""
        z = [("z", "#1f77b4"), ("z*", "#222222")] + ([("z reference", "#9aa5b1")] if with_reference else [])
        thrust = [("thrust", "#d62728"), ("Gamma", "#ff9f40")] + ([("thrust reference", "#c9a0a0")] if with_reference else [])
        self._plot("z", z, "z (m)", order=3)
        self._plot("thrust", thrust, "thrust (%)", order=4)
        self._plots_have_ref = with_reference

    def _update_plots(self) -> None:
        rows = self.session.telemetry.window(self._window)
        if rows.shape[0] < 2:
            return
        step = max(1, rows.shape[0] // PLOT_POINTS)
        rows = rows[::step]
        t = rows[:, INDEX["t"]]
        col = lambda name: rows[:, INDEX[name]]  # noqa: E731
        # uPlot's auto-range breaks on NaN and numpy arrays cannot carry JS nulls (gaps), so:
        # an axis without a position set point (velocity mode) plots its set point on the
        # vehicle itself (zero error), and the reference series exist only while there is one.
        z, x, y = col("z"), col("x"), col("y")
        z_sp = np.where(np.isfinite(col("z_sp")), col("z_sp"), z)
        x_sp = np.where(np.isfinite(col("x_sp")), col("x_sp"), x)
        y_sp = np.where(np.isfinite(col("y_sp")), col("y_sp"), y)
        ref = self.session.reference
        has_ref = ref is not None and ref.t.size > 1
        if has_ref != self._plots_have_ref:
            self._make_ab_plots(has_ref)
        z_series = (t, z, z_sp)
        thrust_series = (t, col("thrust"), col("gamma"))
        if has_ref:
            # the reference, by time since its start, clipped to where it has data
            rt = np.clip(t, ref.t[0], ref.t[-1])
            z_series += (np.interp(rt, ref.t, ref.p[:, 2]),)
            thrust_series += (np.interp(rt, ref.t, ref.thrust),)
        with self.server.atomic():
            self.plots["z"].data = z_series
            self.plots["thrust"].data = thrust_series
            self.plots["tmaf"].data = (t, col("d_gamma"), col("e_a"))
            self.plots["xy"].data = (t, x - x_sp, y - y_sp)
            self.plots["tilt"].data = (t, col("tilt_deg"), np.degrees(col("roll_cmd")), np.degrees(col("pitch_cmd")))
            self.plots["events"].data = (t, *self._event_marks(t))

    def _event_marks(self, t: np.ndarray) -> list[np.ndarray]:
        """One step series per kind of event on the same time axis as the plots above: a
        kind's level (1, 2, ...) for 0.5 s from each event of that kind, zero otherwise."""
        marks = [np.zeros_like(t) for _ in EVENT_LEVELS]
        kinds = [k for k, _ in EVENT_LEVELS]
        for te, kind, _ in self.session.events_log:
            i = kinds.index(kind) if kind in kinds else len(kinds) - 1
            marks[i][(t >= te) & (t < te + 0.5)] = i + 1
        return marks

    def _refresh_status(self) -> None:
        st = self.session.status
        flag = f" — **CRASH: {st['crash']}** (Reset to fly again)" if st.get("crash") else ""
        if st.get("alert"):
            flag += f"\n\n⚠ **{st['alert']}**"
        pause = " ⏸ paused" if st.get("paused") else ""
        self.status_md.content = (
            f"**t = {st.get('t', 0):.1f} s** (x{st.get('speed', 1):g}){pause} · **{st.get('flight', '')}** · `{st.get('preset', '')}` · "
            f"{st.get('vehicle', '')} · {st.get('scenario', '')}\n\n"
            f"z = {st.get('z', 0):.3f} m · thrust {st.get('thrust', 0):.1f} % · payloads: {', '.join(st.get('payloads') or []) or 'none'}{flag}"
        )

    def _refresh_metrics(self) -> None:
        m = self.session.live_metrics()
        lines = [f"**Last {m['window_s']:.0f} s in position hold** (truth)"]
        lines.append(
            f"- RMSE x {_fmt(m.get('rmse_x'), ' m', 3)}, y {_fmt(m.get('rmse_y'), ' m', 3)}, z {_fmt(m.get('rmse_z'), ' m', 3)}"
        )
        lines.append(f"- max tilt {_fmt(m.get('max_tilt_deg'), ' deg', 1)}")
        ev = m.get("last_event")
        if ev:
            rec = ev.get("recovery_z_s")
            lines.append(
                f"\n**Last event:** {ev['kind']} at {ev['t']:.1f} s — peak z {_fmt(ev.get('peak_z'), ' m', 3)}, "
                + (f"back within 2 cm after {rec:.2f} s" if rec is not None else "not yet back within 2 cm for 1 s")
            )
        self.metrics_md.content = "\n".join(lines)
        evs = self.session.events_log[-8:]
        self.events_md.content = ("**Events:**\n" + "\n".join(f"- {t:.1f} s {k}" for t, k, _ in evs[::-1])) if evs else ""

    def _publish_loop(self) -> None:
        period = 1.0 / SCENE_HZ
        next_t = time.perf_counter()
        while not self._stop.is_set():
            now = time.perf_counter()
            dt, self._last_frame_t = now - self._last_frame_t, now
            try:
                self.publish(dt)
            except Exception:  # the UI must never stop over one bad frame
                log.exception("UI frame failed")
            next_t += period
            delay = next_t - time.perf_counter()
            if delay < -0.5:
                next_t = time.perf_counter()
            elif delay > 0:
                time.sleep(delay)

    def publish(self, dt: float) -> None:
        """One UI frame: scene, plots; status, metrics and logs at lower rates."""
        self._frame += 1
        st = self.session.scene
        self.scene.update(st, dt * self.session.speed)
        for cid in list(self.scene.follow_clients):
            client = self.server.get_clients().get(cid)
            if client is None:
                self.scene.follow_clients.discard(cid)
            elif self._frame % 3 == 0:
                self.scene.follow(client, st)
        if not self._plots_frozen:
            self._update_plots()
        if self._frame % 6 == 0:
            self._refresh_status()
        if self._frame % 10 == 0:
            self._refresh_link()
        if self._frame % 15 == 0:
            self._refresh_metrics()
            self._refresh_steps()
            self.sweeps.refresh_job()
        if self._frame % 150 == 1:
            self._refresh_logs()
            self.sweeps.refresh_results()


__all__ = ["ConsoleUI"]

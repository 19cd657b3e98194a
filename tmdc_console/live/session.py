"""The console's one live session: a simulated flight paced to the wall clock in its own thread.

One thread owns the run (plant, controller, flight plan, recorder). Everything else -- REST
handlers, viser callbacks, the tuning assistant -- hands it work through :meth:`Session.submit`,
which the loop executes between two controller ticks, so nothing ever races the controller.
Telemetry leaves through a ring buffer that readers copy from; a slow or closed browser tab
can never stall the loop.

Nothing may take the loop down or leave the motors without an off switch:

- a tick that raises is a *fault*: it is reported (``status["loop"]``, ``status["alert"]``) and
  the loop goes on; :data:`FAULT_TICKS` failed ticks in a row in a control stage (plant,
  scenario, controller) put the flight in the safe state -- motors off in the simulator, the
  failsafe (set points stop, the vehicle is asked to land) on a link. A scheduled event that
  cannot be applied is skipped as an error event; a failing recorder stops the recording;
  a failing telemetry publication is counted; none of them stops the flight;
- :meth:`Session.kill` is the KILL path of its own: any thread, under its own lock, never
  through the loop's queue -- it answers with the loop stuck or dead;
- a :class:`~tmdc_console.loop.supervisor.Supervisor` restarts a dead loop in the safe state
  and reports a stuck one (on a link, a loop stuck for :data:`STUCK_AFTER` s triggers the
  failsafe, since its set points have stopped).
"""

from __future__ import annotations

import logging
import math
import queue
import shutil
import statistics
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.metrics import Trace, step_response
from ..core import PRESETS, Gains
from ..core.types import AxisMode
from ..isolated import ChildLimits
from ..loop.headless import provenance
from ..loop.runner import SimRun, check_scenario
from ..loop.supervisor import Supervisor
from ..profiles import (
    PROFILE_NAME,
    SHIPPED_PROFILES,
    ProfileError,
    check_profile_name,
    load_profile,
    save_profile,
    user_profiles_dir,
)
from ..recording import Recorder
from ..scenarios import EVENTS, Scenario, load_scenario, scenario_from_mapping
from ..scenarios.model import MAX_DURATION, Event
from ..vehicle import DEFAULT_VEHICLE, VehicleSpec, load_vehicle
from . import references as refs
from .pilot import ManualPilot
from .telemetry import INDEX, TelemetryRing
from .timeline import Timeline

log = logging.getLogger(__name__)

SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0)
STEP_SETTLE = 6.0  # s of response the tuning assistant waits for after a set-point step
TRACE_WINDOW = 600.0  # s of a flight kept for the A/B reference (the rest is in the recording)
FAULT_TICKS = 8  # failed control ticks in a row (0.1 s at 80 Hz) before the safe state
CONTROL_STAGES = ("plant", "scenario", "controller")
STUCK_AFTER = 0.5  # s without a loop beat: stuck (a link's set-point stream has ended by then)
EVENTS_KEPT = 1000  # events of a flight listed (the recording has them all)
#: s between two updates of one slider within which they are one gesture (viser's slider sends
#: no release: a drag is a run of updates, as QGC and Betaflight take an edit as one change)
BURST_GAP_S = 0.4


@dataclass
class SceneState:
    """What the 3D view needs, swapped in whole by the loop each tick (readers never see a
    half-updated one). Positions m (world ENU), quaternion (w, x, y, z)."""

    t: float = 0.0
    p: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    p_sp: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotor_thrust: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    payloads: tuple[tuple[str, float, tuple[float, float, float], float], ...] = ()
    fan: tuple[bool, tuple[float, float], float, float] | None = None
    crashed: str | None = None


@dataclass
class StepResult:
    """One tuning-assistant step: the response metrics and the gains in force."""

    axis: str
    t: float
    start: float
    end: float
    rise_s: float | None = None
    overshoot_pct: float | None = None
    settling_s: float | None = None
    gains_changed: dict[str, Any] = field(default_factory=dict)
    done: bool = False


class CancelledByKill(ValueError):
    """A command sent before a KILL that had not run when the KILL came (answered 409)."""


class Session:
    """A paced simulated flight with everything the console can do to it."""

    def __init__(
        self,
        vehicle: str = DEFAULT_VEHICLE,
        preset: str = "tmdc",
        gains: Gains | None = None,
        logs_dir: Path | str = "logs",
        profiles_dir: Path | str | None = None,
        record: bool = True,
        speed: float = 1.0,
        workspace: str = "open",
        link: str | None = None,
        import_limits: ChildLimits | None = None,
    ) -> None:
        self.logs_dir = Path(logs_dir)
        #: memory and time a flight-log import may take (its child process's)
        self.import_limits = import_limits or ChildLimits()
        self.importing: str | None = None  # the log being imported for the overlay, if one is
        #: the user's saved profiles (the shipped ones in sim/profiles/ are read-only here)
        self.profiles_dir = Path(profiles_dir) if profiles_dir is not None else user_profiles_dir()
        self.record = record
        self.speed = speed
        self.paused = False
        self.preset = preset
        self.gains = gains or Gains()
        self.vehicle: VehicleSpec = load_vehicle(vehicle)
        self.workspace = workspace
        #: a MAVLink link (URL or profile) to fly instead of the simulator; None = simulation
        self.link = link
        self.telemetry = TelemetryRing()
        self.scene = SceneState()
        self.status: dict[str, Any] = {}
        #: A of the A/B comparison (B is the live flight): a kept flight or a flight log
        self.reference: refs.Reference | None = None
        self.references = refs.ReferenceStore(self.logs_dir / "references")
        #: how A is lined up with B: "flight time" (both since arming) or "last event" (A's newest
        #: disturbance on B's newest of the same kind), plus ``reference_offset`` s
        self.reference_align = "flight time"
        self.reference_offset = 0.0
        self.overlay: dict[str, Any] | None = None  # the flight log loaded as the reference
        self.steps: list[StepResult] = []
        #: this flight's events, disturbances and tuning actions alike, each with its response
        self.timeline = Timeline()
        #: sim time of the latest arming (flight time counts from it); None before the first
        self.armed_at: float | None = None
        self._was_armed = False
        self._quiet_tuning = False  # inside a profile load: its gains and preset are one event
        self.last_gain_change: dict[str, Any] | None = None
        self.pacing_errors: deque[float] = deque(maxlen=2000)
        self.recording_dir: Path | None = None
        #: undo stack: the gains before each change, and the preset when the change switched it
        self._undo: list[tuple[Gains, str | None]] = []
        self._burst: _Burst | None = None  # the gesture (a slider's drag) the newest change belongs to
        #: commands for the loop thread, each with the KILL generation it was sent in
        self._queue: queue.Queue[tuple[Callable[[Session], Any], Future | None, int]] = queue.Queue()
        self._step_budget = 0.0
        self._stop = threading.Event()
        self._wake = threading.Event()  # set by submit: the loop stops waiting and drains
        self._listeners: list[Callable[[str], None]] = []
        self._scenario: Scenario | None = None
        # the KILL path: kill() bumps the generation under the lock; the loop, under the same
        # lock, disarms the pilot once per generation and sets the flight controller's arming
        self._kill_lock = threading.Lock()
        self._kill_gen = self._kill_seen = 0
        #: the last KILL (t s plant time, wall time, reason) while it holds, else None
        self.killed: dict[str, Any] | None = None
        #: faults the loop survived, newest last: t (s), wall, stage, error
        self.faults: deque[dict[str, Any]] = deque(maxlen=50)
        self.fault_count = 0
        self._fault_streak = 0
        self._last_fault_key: tuple[str, str] | None = None
        self._fault_status_at = 0.0
        #: why the supervisor cut the motors / triggered the failsafe (t, wall, reason), or None
        self.safe_state: dict[str, Any] | None = None
        self._stage = ""  # what the loop thread is doing outside a run's step
        self._cycles = 0
        self._loop_note = ""  # what the supervisor last had to say (stuck, restarted)
        self.supervisor = Supervisor(
            self._loop,
            self._stop,
            name="tmdc-loop",
            on_death=self._loop_died,
            on_stuck=self._loop_stuck,
            on_recovered=self._loop_recovered,
            stage=self._where,
            stuck_after=STUCK_AFTER,
        )
        self._new_run()

    # ---- lifecycle ----------------------------------------------------------------------------
    def start(self) -> None:
        self.supervisor.start()

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        self.supervisor.join(timeout=5)
        self._close_run()

    def on_change(self, fn: Callable[[str], None]) -> None:
        """``fn(what)`` after gains, preset, vehicle or session state change (loop thread)."""
        self._listeners.append(fn)

    def _notify(self, what: str) -> None:
        for fn in list(self._listeners):
            try:
                fn(what)
            except Exception:  # a UI listener must never take the loop down
                log.exception("listener failed on %s", what)

    # ---- the loop -----------------------------------------------------------------------------
    def submit(self, fn: Callable[[Session], Any], wait: bool = True, timeout: float = 5.0) -> Any:
        """Run ``fn(session)`` on the loop thread between ticks; with ``wait``, return its
        result (or raise its exception). A KILL cancels every command sent before it that has
        not run yet (:class:`CancelledByKill`): a take-off clicked before KILL never flies after it."""
        fut: Future = Future()
        self._queue.put((fn, fut, self._kill_gen))
        self._wake.set()
        if not wait:
            return fut
        return fut.result(timeout=timeout)

    def _drain(self) -> None:
        while True:
            try:
                fn, fut, sent_in = self._queue.get_nowait()
            except queue.Empty:
                return
            if sent_in != self._kill_gen:
                if fut is not None:
                    fut.set_exception(CancelledByKill("not applied: KILL was pressed after this command was sent"))
                continue
            self._stage = "command"
            try:
                result = fn(self)
            except BaseException as exc:  # reported to the caller, the flight goes on
                if fut is not None:
                    fut.set_exception(exc)
                if not isinstance(exc, Exception):
                    raise  # the loop dies; the supervisor restarts it
            else:
                if fut is not None:
                    fut.set_result(result)
            finally:
                self._stage = ""
                self.supervisor.beat()

    def _loop(self) -> None:
        """Ticks paced to the wall clock; a tick that raises is a fault, never the end."""
        next_wall = time.perf_counter()
        while not self._stop.is_set():
            self.supervisor.beat()
            self._cycles += 1
            try:
                next_wall = self._cycle(next_wall)
            except Exception as exc:
                run = self.run
                stage = getattr(run, "stage", "") or self._stage or "loop"
                run.stage = self._stage = ""
                self._fault(exc, stage)
                self._wake.wait(0.01)  # a fault on every tick must not spin the CPU
                self._wake.clear()
                next_wall = time.perf_counter()

    def _cycle(self, next_wall: float) -> float:
        """One pass of the loop: commands, then a tick (or a wait); returns the next tick's
        wall time (perf_counter s)."""
        self._drain()
        self._apply_kill()
        run = self.run
        blocked = getattr(run.plant, "crash", None) is not None or (self._scenario is not None and run.finished)
        if self.is_link:
            # a companion computer: woken by each new state sample from the vehicle (its IMU
            # stream), so a set point leaves within a fraction of a millisecond of the state
            # it was computed from; commands are applied between those ticks as in simulation
            if run.plant.wait_state(0.05):
                self._tick()
            else:
                self._refresh_status()
            return next_wall
        if (self.paused and self._step_budget <= 0) or blocked:
            self._refresh_status()
            self._wake.wait(0.05)
            self._wake.clear()
            return time.perf_counter()
        self._tick()
        dt = run.last_step_dt
        if self.paused:
            self._step_budget -= dt
            return next_wall
        next_wall += dt / self.speed
        now = time.perf_counter()
        if now - next_wall > 0.25:  # fell behind (slow machine, debugger): do not spiral
            return now
        # sleep most of the way (waking early for commands, so a slider applies on the very
        # next tick), then spin the last 0.8 ms for an exact tick
        while True:
            left = next_wall - time.perf_counter()
            if left <= 0:
                break
            if left > 0.001:
                if self._wake.wait(left - 0.0008):
                    self._wake.clear()
                    self._drain()
        self.pacing_errors.append(time.perf_counter() - next_wall)
        return next_wall

    def _tick(self) -> None:
        """One controller call (a fault here propagates: the loop counts it), then its
        telemetry (a fault there is counted, the flight goes on)."""
        run = self.run
        plant = run.plant
        link = self.is_link
        self._stage = "tick"
        if not link:
            with self._kill_lock:
                self._apply_kill_locked()
                # a scenario flies armed unless killed; a manual flight is armed by the pilot
                plant.fc.armed = self.pilot.armed if isinstance(run.plan, ManualPilot) else self.killed is None
        cmd = run.step()
        self._fault_streak = 0
        self._stage = "telemetry"
        try:
            self._publish(run, cmd)
        except Exception as exc:
            self._fault(exc, "telemetry")
        if int(plant.time * 80) % 8 == 0:
            self._refresh_status()
        self._stage = ""

    def _publish(self, run: Any, cmd: Any) -> None:
        """The tick's telemetry row, 3D scene and (every 0.1 s) status."""
        plant = run.plant
        link = self.is_link
        est = run.last_estimate
        sp = run.last_setpoint
        tr = run.view() if link else plant.truth()
        self._track_arming(tr.t)
        roll, pitch, yaw = tr.rpy
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch)))))
        modes = [m is AxisMode.POSITION for m in sp.modes]
        self.telemetry.append(
            (
                tr.t,
                tr.p[0],
                tr.p[1],
                tr.p[2],
                sp.p[0] if modes[0] else math.nan,
                sp.p[1] if modes[1] else math.nan,
                sp.p[2] if modes[2] else math.nan,
                tr.v[2],
                est.p[2],
                cmd.thrust if self.motors_on else 0.0,  # what the motors give: none after KILL, a crash or disarming
                cmd.diag.gamma,
                cmd.diag.d_gamma,
                float(cmd.diag.e_a[2]),
                float(cmd.diag.a_sp[2]),
                roll,
                pitch,
                yaw,
                cmd.roll,
                cmd.pitch,
                sp.yaw,
                tilt,
                float(modes[0]),
                float(modes[1]),
                float(modes[2]),
                float(not est.on_ground),
                tr.t - self.armed_at if self.armed_at is not None else math.nan,
            )
        )
        spec = self.vehicle
        payloads = (
            ()
            if link
            else tuple((pl.name, pl.mass, tuple(float(x) for x in pl.offset), pl.size) for pl in plant.payloads.values())
        )
        fan = None if link else plant.fan
        self.scene = SceneState(
            t=tr.t,
            p=tuple(float(x) for x in tr.p),
            quat=tuple(float(x) for x in tr.quat),
            p_sp=tuple(float(x) for x in sp.p),
            rotor_thrust=tuple(float(x) for x in tr.rotor_thrust),
            payloads=payloads,
            fan=(fan.on, tuple(fan.center), fan.radius, spec.airframe.gear_height) if fan is not None else None,
            crashed=plant.crash.reason if getattr(plant, "crash", None) else None,
        )
        if self.last_gain_change is not None and self.last_gain_change.get("applied_tick_wall") is None:
            self.last_gain_change["applied_tick_wall"] = time.time()
            self.last_gain_change["applied_sim_t"] = tr.t
        self._finish_steps(tr.t)
        if int(tr.t * 80) % 8 == 0:
            self._refresh_status()
        if int(tr.t * 80) % 40 == 0:  # twice a second: measure (and maybe freeze) the open event
            self.timeline.update(self.telemetry, tr.t)

    # ---- runs ---------------------------------------------------------------------------------
    def _new_run(self, scenario: Scenario | None = None, seed: int = 0) -> Any:
        """Build a fresh run -- a manual flight (scenario None) or a scenario's plan -- and swap
        it in; returns the previous run (the caller closes it). When building fails nothing
        changes (and no empty recording folder is left behind)."""
        sc = scenario or scenario_from_mapping(
            {"name": "console", "workspace": self.workspace, "phases": [{"hover": {"duration": MAX_DURATION}}]},
            "<console>",
        )
        if self.link is not None and scenario is not None:
            raise ValueError("scenario files fly the simulator; on a link use the Fly controls (or `tmdc-console hil fly`)")
        if self.link is None:
            check_scenario(sc, self.vehicle, self.gains)  # refused before any file is made
        recorder = None
        recording_dir = folder = None
        pilot = ManualPilot(on_setpoint=self._on_setpoint)
        try:
            if self.record:
                stamp = datetime.now().strftime("%Y%m%d-%H%M%S-%f")[:-3]
                kind = "link" if self.link is not None else sc.name
                folder = self.logs_dir / f"{stamp}_{kind}_{self.preset}"
                folder.mkdir(parents=True, exist_ok=True)
                recording_dir = folder / "recording"
                if self.link is None:  # a link run records from its own thread, beside its tlog
                    recorder = Recorder(
                        recording_dir, provenance(sc, self.vehicle, self.preset, self.gains, seed) | {"source": "console"}
                    )
            if self.link is not None:
                from .link_run import LinkRun

                info = provenance(sc, self.vehicle, self.preset, self.gains, seed) | {"source": "console", "link": str(self.link)}
                run = LinkRun(self.link, self.preset, self.gains, folder, info, pilot, trace_window=TRACE_WINDOW)
            else:
                plan = None if scenario is not None else pilot
                run = SimRun(
                    sc, self.vehicle, self.preset, self.gains, seed=seed, recorder=recorder, plan=plan, trace_window=TRACE_WINDOW
                )
        except BaseException:
            if recorder is not None:
                recorder.close()
            if folder is not None:
                shutil.rmtree(folder, ignore_errors=True)
            raise
        run.on_event = self._on_event
        run.on_fault = self._on_run_fault
        with self._kill_lock:  # KILL always acts on the run in force
            old = getattr(self, "run", None)
            self.run, self.pilot, self._scenario = run, pilot, scenario
            self.recording_dir = recording_dir
            self._kill_seen = self._kill_gen  # a new flight starts disarmed, not killed
            self.killed = None
        self.safe_state = None
        self._fault_streak = 0
        self.telemetry.clear()
        self._run_started = datetime.now().strftime("%Y-%m-%d %H:%M:%S")
        self.timeline = Timeline()
        self.armed_at = None
        self._was_armed = False
        self.steps = []
        self._refresh_status()
        return old

    def _close_run(self, run: Any = None) -> None:
        run = run if run is not None else getattr(self, "run", None)
        if run is not None:
            run.close()

    def _on_event(self, t: float, ev: Event) -> None:
        params = ev.params.model_dump()
        self._add_event(ev.kind, params, _describe_event(ev.kind, params), t)

    # ---- the event timeline and the flight clock (loop thread) ----------------------------------
    def flight_time(self, t: float) -> float | None:
        """Seconds since the latest arming at sim time ``t`` (None before the first arming)."""
        return None if self.armed_at is None else t - self.armed_at

    def _add_event(self, kind: str, params: dict[str, Any], label: str, t: float | None = None) -> None:
        t = self.run.plant.time if t is None else t
        self._track_arming(t)  # an arming in the same command (take off) starts the flight clock first
        self.timeline.add(self.telemetry, kind, t, self.flight_time(t), params, label)
        self._notify("event")

    def _tuning_event(self, kind: str, params: dict[str, Any], label: str) -> None:
        if not self._quiet_tuning:
            self._add_event(kind, params, label)

    def _on_setpoint(self, what: str) -> None:
        self._add_event("setpoint", {"what": what}, what)

    def _track_arming(self, t: float) -> None:
        """Flight time starts at each arming; disarming or a crash ends the flight's open event."""
        armed = self.pilot.armed if isinstance(self.run.plan, ManualPilot) else True
        if armed and not self._was_armed:
            self.armed_at = t
        elif self._was_armed and not armed:
            self.timeline.end_flight(self.telemetry, t, "disarmed")
        self._was_armed = armed
        if getattr(self.run.plant, "crash", None) is not None:
            if self.timeline.last() and self.timeline.last().open:
                self.timeline.end_flight(self.telemetry, t, "crashed")
            if isinstance(self.run.plan, ManualPilot) and self.pilot.armed:
                self.pilot.disarm()  # a crashed vehicle's flight is over: the page must not say "armed"
                self._was_armed = False

    @property
    def events_log(self) -> list[tuple[float, str, dict[str, Any]]]:
        """(sim time, kind, params) of this flight's events, oldest first."""
        return [(e.t, e.kind, e.params) for e in list(self.timeline.events)]

    def _log_event(self, t: float, kind: str, params: dict[str, Any]) -> None:
        label = f"error in {params.get('stage')}: {params.get('error')}" if kind == "error" else kind
        self._add_event(kind, params, label, t)

    def _on_run_fault(self, t: float, stage: str, message: str) -> None:
        """A fault the run survived (an event skipped, the recording stopped): an error event."""
        log.warning("%s fault at t = %.2f s, the flight goes on: %s", stage, t, message)
        self._record_fault(stage, message, t)
        self._log_event(t, "error", {"stage": stage, "error": message})

    @property
    def is_link(self) -> bool:
        """Flying a vehicle on a MAVLink link (not the simulator)."""
        return getattr(self.run, "is_link", False)

    def use_plant(self, link: str | None) -> None:
        """Switch between the simulator (None) and a MAVLink link (URL or profile name), in dry
        run. Refused while a vehicle on the current link is armed."""
        if self.is_link and self.run.plant.status().vehicle_armed:
            raise ValueError("the vehicle on the link is armed: land and disarm (or kill) before switching")
        old = self.link
        self.link = link
        try:
            self.reset(keep_reference=False)
        except Exception:
            # back to the link of the run in force (the old one, or none after a fallback)
            self.link = old if self.is_link == (old is not None) else None
            raise
        self._notify("plant")

    # ---- arming (both plants; on a link through the vehicle's own arming) ---------------------
    def arm(self, confirm: bool = False) -> None:
        """Arm. On a link this needs ``confirm`` and dry run off, and starts the vehicle's
        arming sequence (set points, OFFBOARD, ARM); in the simulator it just arms -- but never a
        crashed vehicle: that takes a reset (a new flight) first."""
        self.refuse_if_crashed()
        if self.is_link:
            self.run.plant.arm(confirm=confirm)
        self.pilot.arm()

    def refuse_if_crashed(self) -> None:
        """ValueError if the vehicle crashed: arming or taking off again takes a reset first."""
        crash = getattr(self.run.plant, "crash", None)
        if crash is not None:
            raise ValueError(f"the vehicle crashed ({crash.reason}): Reset to fly again")

    def disarm(self) -> None:
        if self.is_link:
            self.run.plant.disarm()
        self.pilot.disarm()

    def kill(self, reason: str = "KILL") -> dict[str, Any]:
        """Motors off now, in every state, from any thread, without waiting for the loop: the
        simulator's flight controller is disarmed (its motors stop on the next physics step);
        on a link the vehicle is force-disarmed (repeated by the link's own I/O thread) and set
        points stop. The pilot is disarmed by the loop's next pass. Holds until the next arm
        (a manual flight) or the next flight (a scenario). Returns the kill record."""
        with self._kill_lock:
            run = self.run
            error = None
            if getattr(run, "is_link", False):
                try:
                    run.plant.kill()
                except Exception as exc:  # noqa: BLE001 - reported with the kill, never lost in a 500
                    error = f"the forced disarm could not be sent: {type(exc).__name__}: {exc}"
                    log.exception("KILL on the link failed")
            else:
                run.plant.fc.armed = False
            self._kill_gen += 1
            self.killed = {"t": round(run.plant.time, 3), "wall": time.time(), "reason": reason}
            if error:
                self.killed["error"] = error
            killed = self.killed
        self._wake.set()
        log.warning("motors off (%s) at t = %.2f s", reason, killed["t"])
        return killed

    def _apply_kill(self) -> None:
        with self._kill_lock:
            new = self._apply_kill_locked()
        if new is not None:  # on the timeline (and so on the plots), outside the kill's lock
            self._add_event("kill", {"reason": new["reason"]}, "KILL", new["t"])

    def _apply_kill_locked(self) -> dict[str, Any] | None:
        """Loop thread, kill lock held: a new KILL disarms the pilot (and is returned); arming
        again ends it."""
        if self._kill_gen != self._kill_seen:
            self._kill_seen = self._kill_gen
            self.pilot.disarm()
            return self.killed
        if self.killed is not None and self._scenario is None and self.pilot.armed:
            self.killed = None  # armed again after the kill: a new flight of the same session
        return None

    # ---- faults, the safe state and the supervisor's reports ---------------------------------
    def _where(self) -> str:
        """The stage the loop thread is in now (for a stuck loop's report)."""
        stage = self._stage
        if stage == "tick":
            return getattr(self.run, "stage", "") or "tick"
        return stage or "idle"

    def _record_fault(self, stage: str, message: str, t: float | None = None) -> dict[str, Any]:
        t = self.run.plant.time if t is None else t
        entry = {"t": round(t, 3), "wall": time.time(), "stage": stage, "error": message}
        self.faults.append(entry)
        self.fault_count += 1
        return entry

    def _fault(self, exc: Exception, stage: str) -> None:
        """Loop thread: a tick (or its telemetry) raised. Reported; the loop goes on; a control
        stage failing FAULT_TICKS times in a row puts the flight in the safe state."""
        message = f"{type(exc).__name__}: {exc}"
        self._record_fault(stage, message)
        key = (stage, message)
        if key != self._last_fault_key:  # the first of a run of identical faults, with its traceback
            log.error("loop fault in the %s stage", stage, exc_info=exc)
            self._last_fault_key = key
        if stage in CONTROL_STAGES:
            self._fault_streak += 1
            if self._fault_streak >= FAULT_TICKS and not self._in_safe_state():
                self._to_safe_state(f"{self._fault_streak} ticks in a row failed in the {stage} stage ({message})")
        now = time.monotonic()
        if now - self._fault_status_at > 0.1:  # a fault on every tick: the status at 10 Hz, not per tick
            self._fault_status_at = now
            try:
                self._refresh_status()
            except Exception:  # noqa: BLE001 - the status itself may be what fails; the supervisor reports
                pass

    def _in_safe_state(self) -> bool:
        """Motors off (the simulator: killed and not armed again), or nothing streaming (a link)."""
        run = self.run
        if getattr(run, "is_link", False):
            from ..hil.plant import LinkState

            return run.plant.state not in (LinkState.ARMING, LinkState.ARMED)
        return self.killed is not None

    def _to_safe_state(self, reason: str) -> None:
        """Any thread. The simulator: motors off (KILL). A link: the failsafe -- set points stop,
        the vehicle is asked to land -- when it is armed or arming (force-disarming a flying
        vehicle would drop it)."""
        run = self.run
        if getattr(run, "is_link", False):
            from ..hil.plant import LinkState

            if run.plant.state in (LinkState.ARMING, LinkState.ARMED):
                run.plant.failsafe("control_fault", reason)
        else:
            self.kill(reason)
        self.safe_state = {"t": round(run.plant.time, 3), "wall": time.time(), "reason": reason}
        log.error("safe state: %s", reason)

    def _loop_died(self, exc: BaseException) -> None:
        """Supervisor thread, before the restart: the flight goes to the safe state."""
        message = f"{type(exc).__name__}: {exc}"
        self._record_fault("loop", f"the control loop stopped: {message}")
        self._to_safe_state(f"the control loop stopped ({message}) and was restarted")
        self._loop_note = f"control loop restarted after {message}"
        try:  # the loop is dead: nothing else is touching its objects
            self._refresh_status()
        except Exception:  # noqa: BLE001 - what killed the loop may break the status too
            self.status = self.status | {"loop": self._loop_view(), "alert": self._alert()}

    def _loop_stuck(self, seconds: float, stage: str) -> None:
        """Supervisor thread, every 50 ms while the loop has not beaten for STUCK_AFTER s."""
        if not self._loop_note.startswith("control loop stuck"):
            log.warning("control loop stuck in %s for %.2f s", stage, seconds)
        self._loop_note = f"control loop stuck in {stage} for {seconds:.1f} s"
        if getattr(self.run, "is_link", False) and not self._in_safe_state():
            self._to_safe_state(f"the control loop was stuck in {stage} for {seconds:.1f} s: set points stopped")
        self.status = self.status | {"loop": self._loop_view(state="stuck", stuck_s=round(seconds, 2), stage=stage)}
        self.status["alert"] = self._alert()

    def _loop_recovered(self, seconds: float) -> None:
        log.warning("control loop running again after %.2f s stuck", seconds)
        self._loop_note = f"control loop was stuck for {seconds:.1f} s, running again"

    def _loop_view(self, state: str | None = None, **extra: Any) -> dict[str, Any]:
        sup = self.supervisor
        if state is None:
            state = "stuck" if sup.stuck_since is not None else ("restarted" if sup.restarts else "running")
        return {
            "state": state,
            "cycles": self._cycles,
            "faults": self.fault_count,
            "last_fault": self.faults[-1] if self.faults else None,
            "restarts": sup.restarts,
            "note": self._loop_note,
            "safe_state": self.safe_state,
            **extra,
        }

    def _alert(self) -> str | None:
        """One line for the page when something needs the user's attention, else None."""
        parts = []
        if self.safe_state is not None:
            parts.append(f"SAFE STATE at t = {self.safe_state['t']:.1f} s: {self.safe_state['reason']}")
        elif self.killed is not None:
            parts.append(f"KILLED at t = {self.killed['t']:.1f} s ({self.killed['reason']}): motors off")
        if self._loop_note and (self.supervisor.stuck_since is not None or self.supervisor.restarts):
            parts.append(self._loop_note)
        f = self.faults[-1] if self.faults else None
        if f is not None and self.safe_state is None:
            parts.append(f"fault in {f['stage']} at t = {f['t']:.1f} s: {f['error']}")
        rec_err = getattr(self.run, "recorder_error", None)
        if rec_err:
            parts.append(f"recording stopped: {rec_err}")
        return " · ".join(parts) or None

    def set_dry_run(self, on: bool) -> None:
        if not self.is_link:
            raise ValueError("dry run applies to a MAVLink link; the simulator cannot hurt anybody")
        self.run.plant.set_dry_run(on)

    def reconnect(self) -> None:
        if not self.is_link:
            raise ValueError("reconnect applies to a MAVLink link")
        self.run.plant.reconnect()
        self.pilot.disarm()

    def link_status(self) -> dict[str, Any] | None:
        return self.run.plant.status().as_dict() if self.is_link else None

    def reset(self, scenario: str | None = None, seed: int = 0, keep_reference: bool = True) -> None:
        """New flight (loop thread): the finished one is kept as the reference 'previous', and
        becomes A unless another reference is chosen."""
        if keep_reference and self.armed_at is not None and self.run.plant.time - self.armed_at > 1.0:
            try:
                prev = self.keep_reference(PREVIOUS, select=self.reference is None or self.reference.name == PREVIOUS)
                log.info("kept the finished flight as reference %r", prev.name)
            except (OSError, ValueError):
                log.exception("could not keep the finished flight as a reference")
        sc = load_scenario(scenario) if scenario else None
        if self.is_link and self.link is not None:
            # a link's port opens once: the old connection closes before the new one opens, and
            # if the new one fails the console falls back to the simulator (never without a run)
            self._close_run()
            try:
                self._new_run(sc, seed)
            except Exception:
                self.link = None
                self._new_run()
                raise
        else:  # built first: if that fails, the flight in force goes on untouched
            self._close_run(self._new_run(sc, seed))
        self.paused = False
        self._notify("reset")

    # ---- commands (all run on the loop thread through submit) -----------------------------------
    def set_gains(
        self, gains: Gains, note: str = "", requested_wall: float | None = None, burst: str | None = None
    ) -> dict[str, tuple[Any, Any]]:
        """Apply gains bumplessly between ticks; remember the old ones for undo.

        ``requested_wall`` (time.time() when the UI or API received the change) is kept with
        the wall time of the first tick that uses the new gains: the change's latency.
        ``burst`` names a gesture (a slider's drag): changes with the same name less than
        :data:`BURST_GAP_S` apart, with nothing else between them, are one change -- one undo
        step (back to before the gesture) and one event (from the gesture's first value to its
        last) -- as a tuner means a drag. Each value still reaches the controller at once.
        """
        changed = gains.diff(self.gains)
        if not changed:
            return {}
        self.run.set_gains(gains)  # first: a refusal (a rate scale in force) changes nothing
        now = time.time()
        b = self._burst
        going_on = (
            burst is not None
            and b is not None
            and b.name == burst
            and now - b.last_wall < BURST_GAP_S
            and self.timeline.last() is b.event
            and bool(self._undo)
            and self._undo[-1][0] is b.before
        )
        if going_on and not gains.diff(b.before):  # back where the gesture began: it leaves nothing
            self._undo.pop()
            self.timeline.events.pop()
            self._burst = None
            self._notify("event")
        elif going_on:
            b.last_wall = now
            total = gains.diff(b.before)
            b.event.params = {"changed": {k: list(v) for k, v in total.items()}, "note": note}
            b.event.label = _describe_gains(total, note)
            self._notify("event")
        else:
            if not self._quiet_tuning:  # a profile load pushes its own single undo step
                self._undo.append((self.gains, None))
                del self._undo[:-100]
            before = self.gains
            self._tuning_event(
                "gains", {"changed": {k: list(v) for k, v in changed.items()}, "note": note}, _describe_gains(changed, note)
            )
            last = self.timeline.last()
            started = burst is not None and last is not None and last.kind == "gains" and self._undo[-1][0] is before
            self._burst = _Burst(burst, before, last, now) if started else None
        self.gains = gains
        self.last_gain_change = {
            "keys": list(changed),
            "requested_wall": requested_wall or now,
            "received_wall": now,
            "note": note,
            "applied_tick_wall": None,
        }
        self._notify("gains")
        return changed

    def undo_gains(self) -> bool:
        if not self._undo:
            return False
        prev, preset = self._undo[-1]
        self.run.set_gains(prev)  # first: a refusal leaves the undo stack as it was
        self._undo.pop()
        changed = prev.diff(self.gains)
        self.gains = prev
        label = _describe_gains(changed, "undo")
        if preset is not None and preset != self.preset:
            self._quiet_tuning = True
            try:
                self.set_preset(preset)
            finally:
                self._quiet_tuning = False
            label += f", preset back to {preset}"
        self._tuning_event(
            "gains", {"changed": {k: list(v) for k, v in changed.items()}, "note": "undo", "preset": preset}, label
        )
        self._notify("gains")
        return True

    def set_preset(self, preset: str) -> None:
        if preset not in PRESETS:
            raise ValueError(f"unknown preset {preset!r}; choose one of {', '.join(PRESETS)}")
        old, self.preset = self.preset, preset
        self.run.set_preset(preset)
        if old != preset:
            self._tuning_event("preset", {"from": old, "to": preset}, f"preset {old} -> {preset}")
        self._notify("preset")

    def set_vehicle(self, name: str) -> None:
        self.vehicle = load_vehicle(name)
        self.reset()
        self._notify("vehicle")

    def set_speed(self, speed: float) -> None:
        if self.is_link and speed != 1.0:
            raise ValueError("a vehicle on a link flies in real time (x1)")
        if speed not in SPEEDS:
            raise ValueError(f"speed must be one of {', '.join(f'x{s:g}' for s in SPEEDS)}, got {speed!r}")
        self.speed = speed

    def pause(self, on: bool) -> None:
        if on and self.is_link:
            raise ValueError("a vehicle on a link cannot be paused (its offboard failsafe would trigger): land, or KILL")
        self.paused = on
        self._refresh_status()  # the status says so (and shows the time it stopped at) before the caller reads it

    def single_step(self, seconds: float = 0.1) -> None:
        """While paused: advance ``seconds`` of plant time, then pause again."""
        if self.is_link:
            raise ValueError("a vehicle on a link cannot be single-stepped")
        if not 0 < seconds <= 10:
            raise ValueError(f"a single step must be 0 .. 10 s, got {seconds!r}")
        self.paused = True
        self._step_budget = seconds

    def inject(self, kind: str, params: dict[str, Any]) -> Event:
        """Apply a scenario event now (validated exactly as in scenario files)."""
        if kind not in EVENTS:
            raise ValueError(f"unknown event {kind!r}; known: {', '.join(EVENTS)}")
        ev = Event(at=self.run.plant.time, kind=kind, params=EVENTS[kind](**params))
        self.run.inject(ev)
        return ev

    def save_profile(self, name: str) -> Path:
        """Save the gains in force as the user's profile ``name`` (in ``profiles_dir``)."""
        check_profile_name(name)
        if (SHIPPED_PROFILES / f"{name}.yaml").exists():
            raise ProfileError(f"{name!r} is a shipped profile (sim/profiles/); save under another name")
        path = self.profiles_dir / f"{name}.yaml"
        return save_profile(
            path,
            self.gains,
            {
                "name": name,
                "preset": self.preset,
                "vehicle": self.vehicle.name,
                "saved": datetime.now().isoformat(timespec="seconds"),
            },
        )

    def profile_path(self, name: str) -> Path:
        """The file of profile ``name``: the user's, else a shipped one. ProfileError if none."""
        check_profile_name(name)
        for folder in (self.profiles_dir, SHIPPED_PROFILES):
            if (folder / f"{name}.yaml").is_file():
                return folder / f"{name}.yaml"
        raise ProfileError(f"no profile named {name!r} (yours: {self.profiles_dir}; shipped: sim/profiles/)")

    def profile_preview(self, path: Path | str, name: str | None = None) -> dict[str, Any]:
        """What loading a profile file would change, before it is loaded: the gains it sets
        that differ from those in force (key -> [in force, profile]), its preset, and whether
        it is the paper's table itself. Any thread: reads the file and the gains in force."""
        gains, meta = load_profile(path)
        preset = meta.get("preset") if meta.get("preset") in PRESETS else None
        return {
            "name": name or Path(path).stem,
            "path": str(path),
            "preset": preset,
            "preset_in_force": self.preset,
            "changes": {k: [a, b] for k, (a, b) in gains.diff(self.gains).items()},
            "identical_to_paper": not gains.diff(),
            "from_paper": {k: [a, b] for k, (a, b) in gains.diff().items()},
            "note": meta.get("note", ""),
            "meta": meta,
        }

    def load_profile(self, name: str) -> dict[str, tuple[Any, Any]]:
        return self.load_profile_file(self.profile_path(name), note=f"profile {name}", name=name)

    def load_profile_file(self, path: Path, note: str | None = None, name: str | None = None) -> dict[str, tuple[Any, Any]]:
        """Apply a profile file (an auto-tune's best_profile.yaml, say) and its preset: one event
        on the timeline and one undo step, which restores the gains and the preset before it."""
        preview = self.profile_preview(path, name)
        gains, _ = load_profile(path)
        old_gains, old_preset = self.gains, self.preset
        self._quiet_tuning = True
        try:
            changed = self.set_gains(gains, note=note or f"profile {path}")
            if preview["preset"] is not None and preview["preset"] != self.preset:
                self.set_preset(preview["preset"])
        finally:
            self._quiet_tuning = False
        if changed or self.preset != old_preset:
            self._undo.append((old_gains, old_preset if self.preset != old_preset else None))
            del self._undo[:-100]
        label = f"profile {preview['name']}: " + (
            "the paper's table" if preview["identical_to_paper"] else f"{len(preview['from_paper'])} gains off the paper's"
        )
        label += f", {len(changed)} changed" + (f", preset {old_preset} -> {self.preset}" if self.preset != old_preset else "")
        self._add_event("profile", {k: preview[k] for k in ("name", "path", "preset", "changes", "identical_to_paper")}, label)
        return changed

    def profiles(self) -> list[str]:
        """Profile names on offer: the user's and the shipped ones."""
        names = {p.stem for folder in (self.profiles_dir, SHIPPED_PROFILES) for p in folder.glob("*.yaml")}
        return sorted(n for n in names if PROFILE_NAME.fullmatch(n))

    def tuning_step(self, axis: str, size: float) -> StepResult:
        """A set-point step whose rise time, overshoot and settling are measured STEP_SETTLE s later."""
        if axis not in ("x", "y", "z", "yaw"):
            raise ValueError(f"axis must be x, y, z or yaw, got {axis!r}")
        if not isinstance(self.run.plan, ManualPilot) or self.pilot.state != "flying":
            raise ValueError("steps need a manual flight in the air: take off first")
        start, end = self.pilot.step(axis, size)
        res = StepResult(
            axis=axis, t=self.run.plant.time, start=start, end=end, gains_changed={k: v[1] for k, v in self.gains.diff().items()}
        )
        self.steps.append(res)
        return res

    def _finish_steps(self, t: float) -> None:
        for s in self.steps:
            if s.done or t < s.t + STEP_SETTLE:
                continue
            rows = self.telemetry.window(STEP_SETTLE + 1.0)
            col = INDEX["yaw"] if s.axis == "yaw" else INDEX[s.axis]
            y = np.unwrap(rows[:, col]) if s.axis == "yaw" else rows[:, col]
            r = step_response(rows[:, 0], y, s.t, s.start, s.end)
            s.rise_s, s.overshoot_pct, s.settling_s, s.done = r["rise_s"], r["overshoot_pct"], r["settling_s"], True
            self._notify("step")

    # ---- views (any thread; they read snapshots) -----------------------------------------------
    @property
    def motors_on(self) -> bool:
        """Whether the motors turn: the simulator's flight controller armed, or on a link the
        console armed and not killed; never after a crash."""
        plant = self.run.plant
        if getattr(plant, "crash", None) is not None or self.killed is not None:
            return False
        fc = getattr(plant, "fc", None)
        return bool(fc.armed) if fc is not None else self.pilot.armed

    def _refresh_status(self) -> None:
        run = self.run
        pl = run.plant
        pe = list(self.pacing_errors)
        self.status = {
            "t": round(pl.time, 3),
            "flight_t": None if self.armed_at is None else round(pl.time - self.armed_at, 3),
            "armed_at": self.armed_at,
            "speed": self.speed,
            "paused": self.paused,
            "preset": self.preset,
            "vehicle": self.vehicle.name,
            "scenario": self._scenario.name if self._scenario else "manual",
            "flight": self.pilot.state if isinstance(run.plan, ManualPilot) else ("done" if run.finished else "scenario"),
            "armed": (self.pilot.armed if isinstance(run.plan, ManualPilot) else True)
            and self.killed is None
            and getattr(pl, "crash", None) is None,
            "crash": pl.crash.reason if getattr(pl, "crash", None) else None,
            "z": round(float(self.scene.p[2]), 4),
            "plant": "mavlink" if self.is_link else "simulation",
            "thrust": round(run.last_command.thrust, 2) if run.last_command and self.motors_on else 0.0,
            "motors": "on" if self.motors_on else "off",
            "payloads": [p.name for p in pl.payloads.values()] if not self.is_link else [],
            "link": self.link_status(),
            "recording": str(self.recording_dir) if self.recording_dir else None,
            "recording_error": getattr(run, "recorder_error", None),
            "killed": self.killed,
            "loop": self._loop_view(),
            "alert": self._alert(),
            "pacing_error_ms_median": round(1000 * statistics.median(pe), 3) if pe else None,
            "pacing_error_ms_p95": round(1000 * float(np.percentile(pe, 95)), 3) if pe else None,
        }

    def live_metrics(self, window: float = 10.0) -> dict[str, Any]:
        """RMSE over the last ``window`` s in position hold, this flight's events with their
        peak and recovery (``last_event`` the newest), the last tuning steps -- from the
        telemetry ring; times on the sim clock, ``t_flight`` / ``flight_t`` since arming."""
        rows = self.telemetry.window(60.0)
        out: dict[str, Any] = {"window_s": window}
        if rows.shape[0] < 2:
            return out
        t = rows[:, 0]
        recent = (t >= t[-1] - window) & (rows[:, INDEX["flying"]] > 0.5)
        for ax in "xyz":
            m = recent & (rows[:, INDEX[f"pos_{ax}"]] > 0.5)
            err = rows[m, INDEX[ax]] - rows[m, INDEX[f"{ax}_sp"]]
            out[f"rmse_{ax}"] = float(np.sqrt(np.mean(err**2))) if err.size > 10 else None
        out["max_tilt_deg"] = float(np.nanmax(rows[recent, INDEX["tilt_deg"]])) if recent.any() else None
        events = self.timeline.as_list()
        if events:
            # measured from the timeline: each event's window is frozen when it closes, so a
            # later event is never charged to an earlier one
            out["last_event"] = events[-1]
            out["events"] = events[-12:]
        out["flight_t"] = self.flight_time(float(t[-1]))
        out["steps"] = [s.__dict__ for s in self.steps[-6:]]
        return out

    def trace(self) -> Trace:
        return self.run.trace()

    # ---- A/B references ---------------------------------------------------------------------------
    def keep_reference(self, name: str, select: bool = True) -> refs.Reference:
        """Keep this flight (as far as the telemetry ring reaches) as reference ``name``: saved
        under logs/references/, so it outlives a restart; with ``select`` it becomes A. Any
        thread (it only reads snapshots); call it off the loop, the file takes a moment."""
        rows = self.telemetry.newer_than(-math.inf)
        if rows.shape[0] < 2:
            raise ValueError("nothing flown yet to keep")
        started = self.recording_dir.parent.name[:17] if self.recording_dir else ""
        if started:
            started = datetime.strptime(started[:15], "%Y%m%d-%H%M%S").strftime("%Y-%m-%d %H:%M:%S")
        presets = [self.preset] + [e.params.get("to") for e in self.timeline.events if e.kind == "preset"]
        meta = {
            "kept": refs.now_label(),
            "flight_started": started or self._run_started,
            "recording": self.recording_dir.parent.name if self.recording_dir else None,
            "scenario": self.status.get("scenario", ""),
            "vehicle": self.vehicle.name,
            "preset": self.preset,
            "presets_flown": sorted({p for p in presets if p}),
            "gains_changed": {k: v[1] for k, v in self.gains.diff().items()},
            "armed_at": self.armed_at,
            "sim_t": float(rows[-1, INDEX["t"]]),
        }
        ref = refs.from_rows(name, rows, self.armed_at, meta, self._metrics_snapshot())
        self.references.save(ref)
        if select:
            self.reference = ref
        self._notify("reference")
        return ref

    def select_reference(self, name: str | None) -> refs.Reference | None:
        """Use a kept reference as A (None: no reference)."""
        self.reference = None if name is None else self.references.load(name)
        self._notify("reference")
        return self.reference

    def delete_reference(self, name: str) -> None:
        self.references.delete(name)
        if self.reference is not None and self.reference.kind == "flight" and self.reference.name == name:
            self.reference = None
        self._notify("reference")

    def set_reference_align(self, align: str, offset: float = 0.0) -> None:
        if align not in ALIGNS:
            raise ValueError(f"align must be one of {', '.join(ALIGNS)}, got {align!r}")
        if not math.isfinite(offset) or abs(offset) > 3600:
            raise ValueError(f"offset must be a finite number of seconds within +-3600, got {offset!r}")
        self.reference_align, self.reference_offset = align, float(offset)
        if self.overlay is not None and self.reference is not None and self.reference.kind == "log":
            self.overlay["offset"] = float(offset)

    def reference_shift(self) -> tuple[float, str]:
        """Seconds to subtract from B's flight time to read A, and how it was lined up."""
        ref = self.reference
        if ref is None:
            return 0.0, ""
        if self.reference_align == "last event":
            b = refs.last_event(self.timeline.as_list())
            a = refs.last_event(ref.metrics.get("events", []), b["kind"]) if b else None
            if a is not None and a.get("t_flight") is not None and b.get("t_flight") is not None:
                return b["t_flight"] - a["t_flight"] + self.reference_offset, f"A's last {b['kind']} on B's"
            return self.reference_offset, "no matching event in A and B: by flight time"
        return self.reference_offset, "by flight time"

    def _metrics_snapshot(self) -> dict[str, Any]:
        m = self.live_metrics()
        return {k: m.get(k) for k in ("window_s", "rmse_x", "rmse_y", "rmse_z", "max_tilt_deg")} | {
            "events": self.timeline.as_list()
        }

    def ab_metrics(self) -> dict[str, Any]:
        """A and B side by side: what each is, RMSE over their last 10 s in position hold, and
        for every kind of disturbance either has, the newest one's peak and recovery."""
        ref = self.reference
        b = self._metrics_snapshot()
        a = ref.metrics if ref is not None else {}
        rows: list[dict[str, Any]] = [
            {"metric": f"RMSE {ax} (m, last {b.get('window_s') or 10:g} s)", "A": a.get(f"rmse_{ax}"), "B": b.get(f"rmse_{ax}")}
            for ax in "xyz"
        ]
        rows.append({"metric": "max tilt (deg)", "A": a.get("max_tilt_deg"), "B": b.get("max_tilt_deg")})
        kinds = [k for k in refs.DISTURBANCES if any(e["kind"] == k for e in a.get("events", []) + b["events"])]
        for k in kinds:
            ea, eb = refs.last_event(a.get("events", []), k), refs.last_event(b["events"], k)
            for key, what in (("peak_z", "peak z (m)"), ("recovery_z_s", "back within 2 cm (s)"), ("peak_xy", "peak xy (m)")):
                rows.append({"metric": f"last {k}: {what}", "A": (ea or {}).get(key), "B": (eb or {}).get(key)})
        shift, how = self.reference_shift()
        return {
            "A": ref.label if ref is not None else None,
            "A_kind": ref.kind if ref is not None else None,
            "B": f"live: {self.status.get('scenario', '')} flight, {self.preset}, "
            + (f"{len(self.gains.diff())} gains off the paper's" if self.gains.diff() else "paper gains")
            + (
                f", flight time {self.flight_time(self.run.plant.time):.0f} s" if self.armed_at is not None else ", not armed yet"
            ),
            "align": self.reference_align,
            "shift_s": shift,
            "aligned": how,
            "rows": rows,
        }

    # ---- flight-log overlay -------------------------------------------------------------------
    def load_overlay(self, path: str | Path, offset: float = 0.0) -> dict[str, Any]:
        """Import a flight log (bag, MCAP, ULog, or one of our recordings) as the A/B reference
        on the plots, shifted by ``offset`` s. Returns the log's summary. Raises LogError."""
        from .log_import import import_for_overlay

        self.importing = str(path)
        try:  # in a child process under self.import_limits: this thread only waits for it
            log = import_for_overlay(Path(path), self.import_limits)
        finally:
            self.importing = None
        self.reference = refs.from_trace(Path(path).name, log.trace, 0.0, {"file": Path(path).name, "path": str(path)})
        self.reference_align = "flight time"
        self.overlay = {
            "name": Path(path).name,
            "path": str(path),
            "summary": log.summary,
            "metrics": log.metrics,
        }
        self.set_overlay_offset(offset)
        return self.overlay

    def set_overlay_offset(self, offset: float) -> None:
        """Shift the loaded log on the time axis (s): log time + offset = plot time."""
        if not math.isfinite(offset) or abs(offset) > 3600:
            raise ValueError(f"offset must be a finite number of seconds within +-3600, got {offset!r}")
        if self.overlay is None or self.reference is None or self.reference.kind != "log":
            raise ValueError("no log loaded: load one first")
        self.reference_offset = float(offset)
        self.overlay["offset"] = offset


PREVIOUS = "previous"  # the reference name a reset keeps the finished flight under
ALIGNS = ("flight time", "last event")


def _describe_event(kind: str, params: dict[str, Any]) -> str:
    """A short label for a scenario event on the timeline."""
    if kind == "push":
        f = params.get("force") or (0, 0, 0)
        return f"push {math.sqrt(sum(x * x for x in f)):.0f} N for {params.get('duration', 0):g} s"
    if kind == "grasp":
        return f"grasp {params.get('mass', 0):g} kg" + (f" ({params['where']})" if params.get("where") else "")
    return kind


@dataclass
class _Burst:
    """A gesture's changes so far: its name, the gains before it, its one event, its last change."""

    name: str
    before: Gains
    event: Any  # the TimelineEvent the gesture updates
    last_wall: float  # time.time() of its newest change (s)


def _describe_gains(changed: dict[str, tuple[Any, Any]], note: str) -> str:
    """``alpha_z 0.6 -> 0.7`` style label for a gain change (the first few keys)."""
    parts = [f"{k} {a:g} -> {b:g}" if not isinstance(a, bool) else f"{k} {a} -> {b}" for k, (a, b) in list(changed.items())[:3]]
    more = f" (+{len(changed) - 3} more)" if len(changed) > 3 else ""
    return ", ".join(parts) + more + (f" [{note}]" if note and note not in ("slider", "api") else "")


__all__ = ["SPEEDS", "SceneState", "Session", "StepResult"]

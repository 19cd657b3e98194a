"""The console's one live session: a flight -- simulated, or a vehicle on a link -- flown in its
own thread, paced to the wall clock (or clocked by the vehicle's state stream).

One thread owns the run (a :class:`~tmdc_console.loop.runs.Run`: plant, controller, flight
plan, recorder). Everything else -- REST handlers, viser callbacks, the tuning assistant --
hands it work through :meth:`Session.submit`, which the loop executes between two controller
ticks, so nothing ever races the controller. Telemetry leaves through a ring buffer that
readers copy from; a slow or closed browser tab can never stall the loop.

The session is a composition; each part is handed what it needs and never imports it:

- :class:`~.commands.CommandQueue`: work for the loop thread (a KILL cancels what was sent before);
- :class:`~.safety.Safety`: KILL (any thread, its own lock, never the queue), faults, the safe state;
- :class:`~.gain_book.GainBook` (``session.book``): gains, undo, gestures, presets, profiles;
- :class:`~.steps.TuningSteps`: the tuning assistant's set-point steps;
- :class:`~.comparison.Comparison` (``session.compare``): the A/B reference and the log overlay;
- :class:`~tmdc_console.loop.supervisor.Supervisor`: restarts a dead loop in the safe state and
  reports a stuck one (on a link, a loop stuck for :data:`STUCK_AFTER` s triggers the failsafe,
  since its set points have stopped).

Nothing may take the loop down: a tick that raises is a fault, reported (``status.loop``,
``status.alert``), and the loop goes on (see :mod:`.safety`); a scheduled event that cannot
be applied is skipped as an error event; a failing recorder stops the recording; a failing
telemetry publication is counted; none of them stops the flight.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from datetime import datetime
from pathlib import Path
from typing import Any

from ..analysis.metrics import Trace
from ..core import Gains
from ..hil.status import LinkStatus as LinkSnapshot
from ..isolated import ChildLimits
from ..loop.runs import Run
from ..loop.supervisor import Supervisor
from ..profiles import user_profiles_dir
from ..scenarios import EVENTS, Scenario, load_scenario, scenario_from_mapping
from ..scenarios.model import MAX_DURATION, Event
from ..vehicle import DEFAULT_VEHICLE, VehicleSpec, load_vehicle
from . import references as refs
from .commands import CancelledByKill, CommandQueue
from .comparison import ALIGNS, PREVIOUS, Comparison
from .flight_ab import ab_metrics, keep_flight
from .gain_book import GainBook
from .loop import LoopThread, Pace
from .pilot import ManualPilot
from .run_factory import open_run
from .safety import LoopHealth, Safety
from .sim_run import SPEEDS
from .status import LoopView, Status, status_of
from .steps import AXES, StepResult, TuningSteps
from .telemetry import TelemetryRing, telemetry_row
from .timeline import Timeline, describe_event
from .views import SceneState, live_metrics

log = logging.getLogger(__name__)

TRACE_WINDOW = 600.0  # s of a flight kept for the A/B reference (the rest is in the recording)
STUCK_AFTER = 0.5  # s without a loop beat: stuck (a link's set-point stream has ended by then)


class Session:
    """A paced flight with everything the console can do to it."""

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
        self.record = record
        self.pace = Pace(speed=speed)
        self.vehicle: VehicleSpec = load_vehicle(vehicle)
        self.workspace = workspace
        #: a MAVLink link (URL or profile) to fly instead of the simulator; None = simulation
        self.link = link
        self.telemetry = TelemetryRing()
        self.scene = SceneState()
        #: rebuilt ten times a second (and after each command); set by the first run below
        self.status: Status
        #: this flight's events, disturbances and tuning actions alike, each with its response
        self.timeline = Timeline()
        #: sim time of the latest arming (flight time counts from it); None before the first
        self.armed_at: float | None = None
        self._was_armed = False
        self.recording_dir: Path | None = None
        self._listeners: list[Callable[[str], None]] = []
        self.book = GainBook(
            gains or Gains(),
            preset,
            Path(profiles_dir) if profiles_dir is not None else user_profiles_dir(),
            run=lambda: self.run,
            timeline=lambda: self.timeline,
            add_event=self._add_event,
            notify=self._notify,
        )
        self.steps = TuningSteps(self.telemetry, self._notify)
        self.compare = Comparison(self.logs_dir, import_limits or ChildLimits(), self._notify)
        self.safety = Safety()
        self._stop = threading.Event()
        self._wake = threading.Event()  # set by submit: the loop stops waiting and drains
        self._commands: CommandQueue[Session] = CommandQueue(self._wake)
        #: the scenario flown; None: a manual flight (the console's pilot)
        self.scenario: Scenario | None = None
        self._fault_status_at = 0.0
        self.loop = LoopThread(self, lambda: self.run, self.pace, self._stop, self._wake, lambda: self.supervisor.beat())
        self.supervisor = Supervisor(
            self.loop.run_until_stopped,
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
        self.run.close()

    def on_change(self, fn: Callable[[str], None]) -> None:
        """``fn(what)`` after gains, preset, vehicle or session state change (loop thread)."""
        self._listeners.append(fn)

    def _notify(self, what: str) -> None:
        for fn in list(self._listeners):
            try:
                fn(what)
            except Exception:  # a UI listener must never take the loop down
                log.exception("listener failed on %s", what)

    # ---- what the rest of the console reads -----------------------------------------------------
    @property
    def gains(self) -> Gains:
        """The gains in force (change them through ``session.book``)."""
        return self.book.gains

    @property
    def preset(self) -> str:
        return self.book.preset

    @property
    def speed(self) -> float:
        """x real time (set it with :meth:`set_speed`)."""
        return self.pace.speed

    @property
    def paused(self) -> bool:
        return self.pace.paused

    @property
    def killed(self) -> dict[str, Any] | None:
        """The last KILL (t s plant time, wall time, reason) while it holds, else None."""
        return self.safety.killed

    @property
    def is_link(self) -> bool:
        """Flying a vehicle on a MAVLink link (not the simulator)."""
        return self.run.caps.kind == "mavlink"

    @property
    def manual(self) -> bool:
        """A manual flight (the console's pilot), not a scenario's plan."""
        return self.scenario is None

    # ---- the loop -----------------------------------------------------------------------------
    def submit(self, fn: Callable[[Session], Any], wait: bool = True, timeout: float = 5.0) -> Any:
        """Run ``fn(session)`` on the loop thread between ticks; with ``wait``, return its
        result (or raise its exception). A KILL cancels every command sent before it that has
        not run yet (:class:`CancelledByKill`): a take-off clicked before KILL never flies after it."""
        fut = self._commands.put(fn, self.safety.generation)
        return fut.result(timeout=timeout) if wait else fut

    # ---- what the loop thread calls (the Ticker of .loop) ------------------------------------------
    def drain(self) -> None:
        self._commands.drain(self, self.safety.generation, self._command_started, self._command_done)

    def _command_started(self) -> None:
        self.loop.stage = "command"

    def _command_done(self) -> None:
        self.loop.stage = ""
        self.supervisor.beat()

    def blocked(self) -> bool:
        return self.run.crash_reason is not None or (self.scenario is not None and self.run.finished)

    def idle(self) -> None:
        self._refresh_status()

    def tick(self) -> None:
        """One controller call (a fault here propagates: the loop counts it), then its
        telemetry (a fault there is counted, the flight goes on)."""
        run = self.run
        self.loop.stage = "tick"
        with self.safety.lock:
            new = self._apply_kill_locked()
            # a scenario flies armed unless killed; a manual flight is armed by the pilot
            run.set_motors(self.pilot.armed if self.manual else self.killed is None)
        if new is not None:  # a KILL since this pass's commands: on the timeline all the same
            self._add_event("kill", {"reason": new["reason"]}, "KILL", new["t"])
        cmd = run.step()
        self.safety.tick_ok()
        self.loop.stage = "telemetry"
        try:
            self._publish(run, cmd)
        except Exception as exc:  # noqa: BLE001 - a telemetry fault is reported, the flight goes on
            self.fault(exc, "telemetry")
        if int(run.time * 80) % 8 == 0:
            self._refresh_status()
        self.loop.stage = ""

    def _publish(self, run: Run, cmd: Any) -> None:
        """The tick's telemetry row, 3D scene and (every 0.1 s) status."""
        tr = run.view()
        self._track_arming(tr.t)
        self.telemetry.append(
            telemetry_row(tr, run.last_estimate, run.last_setpoint, cmd, self.motors_on, self.flight_time(tr.t))
        )
        self.scene = SceneState(
            t=tr.t,
            p=tuple(float(x) for x in tr.p),
            quat=tuple(float(x) for x in tr.quat),
            p_sp=tuple(float(x) for x in run.last_setpoint.p),
            rotor_thrust=tuple(float(x) for x in tr.rotor_thrust),
            payloads=run.payloads(),
            fan=run.fan(),
            gear_height=self.vehicle.airframe.gear_height,
            crashed=run.crash_reason,
        )
        self.book.mark_applied(tr.t)
        self.steps.finish(tr.t)
        if int(tr.t * 80) % 8 == 0:
            self._refresh_status()
        if int(tr.t * 80) % 40 == 0:  # twice a second: measure (and maybe freeze) the open event
            self.timeline.update(self.telemetry, tr.t)

    # ---- runs ---------------------------------------------------------------------------------
    def _new_run(self, scenario: Scenario | None = None, seed: int = 0) -> Run | None:
        """Build a fresh run -- a manual flight (scenario None) or a scenario's plan -- and swap
        it in; returns the previous run (the caller closes it). When building fails nothing
        changes (and no empty recording folder is left behind)."""
        sc = scenario or scenario_from_mapping(
            {"name": "console", "workspace": self.workspace, "phases": [{"hover": {"duration": MAX_DURATION}}]},
            "<console>",
        )
        if self.link is not None and scenario is not None:
            raise ValueError("scenario files fly the simulator; on a link use the Fly controls (or `tmdc-console hil fly`)")
        pilot = ManualPilot(on_setpoint=self._on_setpoint)
        run, folder = open_run(
            self.link,
            sc,
            scenario is None,
            self.vehicle,
            self.preset,
            self.gains,
            seed,
            self.logs_dir if self.record else None,
            pilot,
            TRACE_WINDOW,
        )
        run.on_event = self._on_event
        run.on_fault = self._on_run_fault
        run.set_motors(scenario is not None)  # a manual flight starts disarmed: its status says so at once
        with self.safety.lock:  # KILL always acts on the run in force
            old = getattr(self, "run", None)
            self.run, self.pilot, self.scenario = run, pilot, scenario
            self.recording_dir = folder / "recording" if folder is not None else None
            self.safety.new_flight()
        self.telemetry.clear()
        self.scene = SceneState(t=run.time)  # until its first tick, not the last flight's pose
        self.run_started = datetime.now().strftime("%Y-%m-%d %H:%M:%S")
        self.timeline = Timeline()
        #: (sim time s, the gains in force) when this flight began
        self.start_gains = (run.time, self.book.in_force())
        self.armed_at = None
        self._was_armed = False
        self.steps.clear()
        self._refresh_status()
        return old

    def _on_event(self, t: float, ev: Event) -> None:
        params = ev.params.model_dump()
        self._add_event(ev.kind, params, describe_event(ev.kind, params), t)

    def use_plant(self, link: str | None) -> None:
        """Switch between the simulator (None) and a MAVLink link (URL or profile name), in dry
        run. Refused while a vehicle on the current link is armed."""
        refused = self.run.refuse_switch()
        if refused:
            raise ValueError(refused)
        old = self.link
        self.link = link
        try:
            self.reset(keep_reference=False)
        except Exception:
            # back to the link of the run in force (the old one, or none after a fallback)
            self.link = old if self.is_link == (old is not None) else None
            raise
        self._notify("plant")

    def reset(self, scenario: str | None = None, seed: int = 0, keep_reference: bool = True) -> None:
        """New flight (loop thread): the finished one is kept as the reference 'previous', and
        becomes A unless another reference is chosen."""
        if keep_reference and self.armed_at is not None and self.run.time - self.armed_at > 1.0:
            ref = self.compare.reference
            try:
                prev = self.keep_reference(PREVIOUS, select=ref is None or ref.name == PREVIOUS)
                log.info("kept the finished flight as reference %r", prev.name)
            except (OSError, ValueError):
                log.exception("could not keep the finished flight as a reference")
        sc = load_scenario(scenario) if scenario else None
        if self.run.caps.exclusive and self.link is not None:
            # a link's port opens once: the old connection closes before the new one opens, and
            # if the new one fails the console falls back to the simulator (never without a run)
            self.run.close()
            try:
                self._new_run(sc, seed)
            except Exception:
                self.link = None
                self._new_run()
                raise
        else:  # built first: if that fails, the flight in force goes on untouched
            self._new_run(sc, seed).close()
        self.pace.paused = False
        self._refresh_status()  # the answer to a reset says the flight runs
        self._notify("reset")

    # ---- the event timeline and the flight clock (loop thread) ----------------------------------
    def flight_time(self, t: float) -> float | None:
        """Seconds since the latest arming at sim time ``t`` (None before the first arming)."""
        return None if self.armed_at is None else t - self.armed_at

    def _add_event(self, kind: str, params: dict[str, Any], label: str, t: float | None = None) -> None:
        t = self.run.time if t is None else t
        self._track_arming(t)  # an arming in the same command (take off) starts the flight clock first
        self.timeline.add(self.telemetry, kind, t, self.flight_time(t), params, label, gains=self.book.in_force())
        self._notify("event")

    def _on_setpoint(self, what: str) -> None:
        self._add_event("setpoint", {"what": what}, what)

    def _track_arming(self, t: float) -> None:
        """Flight time starts at each arming; disarming or a crash ends the flight's open event."""
        armed = self.pilot.armed if self.manual else True
        if armed and not self._was_armed:
            self.armed_at = t
        elif self._was_armed and not armed:
            self.timeline.end_flight(self.telemetry, t, "disarmed")
        self._was_armed = armed
        if self.run.crash_reason is not None:
            last = self.timeline.last()
            if last is not None and last.open:
                self.timeline.end_flight(self.telemetry, t, "crashed")
            if self.manual and self.pilot.armed:
                self.pilot.disarm()  # a crashed vehicle's flight is over: the page must not say "armed"
                self._was_armed = False

    @property
    def events_log(self) -> list[tuple[float, str, dict[str, Any]]]:
        """(sim time, kind, params) of this flight's events, oldest first."""
        return [(e.t, e.kind, e.params) for e in list(self.timeline.events)]

    def _on_run_fault(self, t: float, stage: str, message: str) -> None:
        """A fault the run survived (an event skipped, the recording stopped): an error event."""
        log.warning("%s fault at t = %.2f s, the flight goes on: %s", stage, t, message)
        self.safety.record_fault(stage, message, t)
        self._add_event("error", {"stage": stage, "error": message}, f"error in {stage}: {message}", t)

    # ---- arming and KILL (any plant; on a link through the vehicle's own arming) ----------------
    def arm(self, confirm: bool = False) -> None:
        """Arm. On a link this needs ``confirm`` and dry run off, and starts the vehicle's
        arming sequence (set points, OFFBOARD, ARM); in the simulator it just arms -- but never a
        crashed vehicle: that takes a reset (a new flight) first."""
        self.refuse_if_crashed()
        self.run.arm(confirm)
        self.pilot.arm()

    def refuse_if_crashed(self) -> None:
        """ValueError if the vehicle crashed: arming or taking off again takes a reset first."""
        reason = self.run.crash_reason
        if reason is not None:
            raise ValueError(f"the vehicle crashed ({reason}): Reset to fly again")

    def disarm(self) -> None:
        self.run.disarm()
        self.pilot.disarm()

    def kill(self, reason: str = "KILL") -> dict[str, Any]:
        """Motors off now, in every state, from any thread, without waiting for the loop: the
        simulator's flight controller is disarmed (its motors stop on the next physics step);
        on a link the vehicle is force-disarmed (repeated by the link's own I/O thread) and set
        points stop. The pilot is disarmed by the loop's next pass. Holds until the next arm
        (a manual flight) or the next flight (a scenario). Returns the kill record."""
        with self.safety.lock:
            killed = self.safety.kill_locked(self.run, reason)
        self._wake.set()
        log.warning("motors off (%s) at t = %.2f s", reason, killed["t"])
        return killed

    def apply_kill(self) -> None:
        with self.safety.lock:
            new = self._apply_kill_locked()
        if new is not None:  # on the timeline (and so on the plots), outside the kill's lock
            self._add_event("kill", {"reason": new["reason"]}, "KILL", new["t"])

    def _apply_kill_locked(self) -> dict[str, Any] | None:
        """Loop thread, kill lock held: a new KILL disarms the pilot (and is returned); arming
        again ends it."""
        new = self.safety.take_new_kill()
        if new is not None:
            self.pilot.disarm()
            return new
        if self.safety.killed is not None and self.manual and self.pilot.armed:
            self.safety.killed = None  # armed again after the kill: a new flight of the same session
        return None

    @property
    def motors_on(self) -> bool:
        """Whether the motors turn: the simulator's flight controller armed, or on a link the
        console armed and not killed; never after a crash."""
        if self.run.crash_reason is not None or self.killed is not None:
            return False
        return self.run.motors_on(self.pilot.armed)

    # ---- faults, the safe state and the supervisor's reports ---------------------------------
    def _where(self) -> str:
        """The stage the loop thread is in now (for a stuck loop's report)."""
        stage = self.loop.stage
        if stage == "tick":
            return self.run.stage or "tick"
        return stage or "idle"

    def _health(self) -> LoopHealth:
        return LoopHealth(restarts=self.supervisor.restarts, stuck_since=self.supervisor.stuck_since)

    def fault(self, exc: Exception, stage: str) -> None:
        """Loop thread: a tick (or its telemetry) raised. Reported; the loop goes on; a control
        stage failing FAULT_TICKS times in a row puts the flight in the safe state."""
        unsafe = self.safety.fault(exc, stage, self.run)
        if unsafe is not None:
            self._to_safe_state(unsafe)
        now = time.monotonic()
        if now - self._fault_status_at > 0.1:  # a fault on every tick: the status at 10 Hz, not per tick
            self._fault_status_at = now
            try:
                self._refresh_status()
            except Exception:  # noqa: BLE001 - the status itself may be what fails; the supervisor reports
                pass

    def _to_safe_state(self, reason: str) -> None:
        """Any thread. The simulator: motors off (KILL). A link: the failsafe -- set points stop,
        the vehicle is asked to land -- when it is armed or arming."""
        run = self.run
        if not run.to_safe_state(reason):
            self.kill(reason)
        self.safety.note_safe_state(run, reason)

    def _loop_died(self, exc: BaseException) -> None:
        """Supervisor thread, before the restart: the flight goes to the safe state."""
        message = f"{type(exc).__name__}: {exc}"
        self.safety.record_fault("loop", f"the control loop stopped: {message}", self.run.time)
        self._to_safe_state(f"the control loop stopped ({message}) and was restarted")
        self.safety.loop_note = f"control loop restarted after {message}"
        try:  # the loop is dead: nothing else is touching its objects
            self._refresh_status()
        except Exception:  # noqa: BLE001 - what killed the loop may break the status too
            self.status = self.status.model_copy(update={"loop": self.loop_view(), "alert": self.alert()})

    def _loop_stuck(self, seconds: float, stage: str) -> None:
        """Supervisor thread, every 50 ms while the loop has not beaten for STUCK_AFTER s."""
        if not self.safety.loop_note.startswith("control loop stuck"):
            log.warning("control loop stuck in %s for %.2f s", stage, seconds)
        self.safety.loop_note = f"control loop stuck in {stage} for {seconds:.1f} s"
        if self.run.caps.streams_setpoints and not self.safety.in_safe_state(self.run):
            self._to_safe_state(f"the control loop was stuck in {stage} for {seconds:.1f} s: set points stopped")
        loop = self.loop_view(state="stuck", stuck_s=round(seconds, 2), stage=stage)
        self.status = self.status.model_copy(update={"loop": loop, "alert": self.alert()})

    def _loop_recovered(self, seconds: float) -> None:
        log.warning("control loop running again after %.2f s stuck", seconds)
        self.safety.loop_note = f"control loop was stuck for {seconds:.1f} s, running again"

    def loop_view(self, state: str | None = None, **extra: Any) -> LoopView:
        return self.safety.loop_view(self._health(), self.loop.cycles, state, **extra)

    def alert(self) -> str | None:
        return self.safety.alert(self._health(), self.run.recorder_error)

    # ---- link controls ----------------------------------------------------------------------------
    def set_dry_run(self, on: bool) -> None:
        self.run.set_dry_run(on)

    def reconnect(self) -> None:
        self.run.reconnect()
        self.pilot.disarm()

    def link_status(self) -> LinkSnapshot | None:
        return self.run.link_status()

    # ---- commands (all run on the loop thread through submit) -----------------------------------
    def set_vehicle(self, name: str) -> None:
        self.vehicle = load_vehicle(name)
        self.reset()
        self._notify("vehicle")

    def set_speed(self, speed: float) -> None:
        speeds = self.run.caps.speeds
        if speeds == (1.0,) and speed != 1.0:
            raise ValueError("a vehicle on a link flies in real time (x1)")
        if speed not in speeds:
            raise ValueError(f"speed must be one of {', '.join(f'x{s:g}' for s in speeds)}, got {speed!r}")
        self.pace.speed = speed

    def pause(self, on: bool) -> None:
        if on and not self.run.caps.can_pause:
            raise ValueError("a vehicle on a link cannot be paused (its offboard failsafe would trigger): land, or KILL")
        self.pace.paused = on
        self._refresh_status()  # the status says so (and shows the time it stopped at) before the caller reads it

    def single_step(self, seconds: float = 0.1) -> None:
        """While paused: advance ``seconds`` of plant time, then pause again."""
        if not self.run.caps.can_pause:
            raise ValueError("a vehicle on a link cannot be single-stepped")
        if not 0 < seconds <= 10:
            raise ValueError(f"a single step must be 0 .. 10 s, got {seconds!r}")
        self.pace.paused = True
        self.pace.step_budget = seconds

    def inject(self, kind: str, params: dict[str, Any]) -> Event:
        """Apply a scenario event now (validated exactly as in scenario files)."""
        if kind not in EVENTS:
            raise ValueError(f"unknown event {kind!r}; known: {', '.join(EVENTS)}")
        ev = Event(at=self.run.time, kind=kind, params=EVENTS[kind](**params))
        self.run.inject(ev)
        return ev

    def tuning_step(self, axis: str, size: float) -> StepResult:
        """A set-point step whose rise time, overshoot and settling are measured STEP_SETTLE s later."""
        if axis not in AXES:
            raise ValueError(f"axis must be x, y, z or yaw, got {axis!r}")
        if not self.manual or self.pilot.state != "flying":
            raise ValueError("steps need a manual flight in the air: take off first")
        start, end = self.pilot.step(axis, size)
        changed = {k: v[1] for k, v in self.gains.diff().items()}
        return self.steps.add(StepResult(axis=axis, t=self.run.time, start=start, end=end, gains_changed=changed))

    def save_profile(self, name: str) -> Path:
        """Save the gains in force as the user's profile ``name``."""
        return self.book.save_profile(name, self.vehicle.name)

    # ---- views (any thread; they read snapshots) -----------------------------------------------
    def _refresh_status(self) -> None:
        self.status = status_of(self)

    def live_metrics(self, window: float = 10.0) -> dict[str, Any]:
        """See :func:`~.views.live_metrics`."""
        return live_metrics(self.telemetry, self.timeline, self.flight_time, self.steps.results, window)

    def trace(self) -> Trace:
        return self.run.trace()

    # ---- A/B references (the flight's side, :mod:`.flight_ab`; the rest is ``session.compare``) ----
    def keep_reference(self, name: str, select: bool = True) -> refs.Reference:
        """See :func:`.flight_ab.keep_flight`."""
        return keep_flight(self, name, select)

    def reference_shift(self) -> tuple[float, str]:
        """Seconds to subtract from B's flight time to read A, and how it was lined up."""
        return self.compare.shift(self.timeline.as_list())

    def ab_metrics(self) -> dict[str, Any]:
        """See :func:`.flight_ab.ab_metrics`."""
        return ab_metrics(self)


__all__ = ["ALIGNS", "SPEEDS", "CancelledByKill", "SceneState", "Session", "StepResult"]

"""A vehicle on a MAVLink link as a :class:`~tmdc_console.loop.runs.Run`: what the console flies
on a link, and what a headless HIL flight (:class:`~.session.HilSession`) drives.

Same surface as the simulator's run (step, gains, preset, events, trace, recording), so the
console's session, plots and API do not care which plant is connected. The differences are the
point of hardware-in-the-loop: time is the link's clock (x1 only: no pause, no speed-up); ground
truth exists only in a HIL world (:class:`~.world.HilWorld`), so elsewhere the run shows and
records the estimate; dry run is the default and arming goes through :meth:`MavlinkPlant.arm`
with an explicit confirmation; the kill switch works in every state.

:meth:`LinkRun.step` may run on the link's I/O thread (a HIL flight steps on each trigger sample
there): it never waits -- the recorder writes from its own thread (:class:`.AsyncRecorder`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..analysis.metrics import Trace
from ..core import Gains, make_controller
from ..core.frames import euler_to_quat
from ..core.types import Command, Estimate, Setpoint
from ..loop.runner import trace_row
from ..loop.runs import Capabilities, Conditions, FanView, PayloadView, Plan
from ..loop.trace_window import TraceWindow
from ..plants.base import TruthState
from ..recording import Recorder
from ..scenarios.model import Event
from ..vehicle import VehicleSpec
from .async_recorder import AsyncRecorder
from .plant import LinkState, MavlinkPlant
from .status import LinkStatus

CALL_HZ = 80.0  # controller calls per second, as in the simulation (the TMAF rate)

CAPS = Capabilities(
    kind="mavlink",
    paced=False,  # woken by each state sample from the vehicle, as a companion computer is
    can_pause=False,  # its offboard failsafe would trigger
    speeds=(1.0,),
    scenarios=False,
    streams_setpoints=True,
    exclusive=True,
    confirm_arm=True,
    replayable=False,  # a real vehicle's flight does not repeat from its commands
)

#: ``on_link_event(t, kind, params)``: the link's own events (connected, armed, failsafe, ...)
LinkEventHook = Callable[[float, str, dict[str, Any]], None]


class LinkRun:
    """One connection to a vehicle, flying a plan: the console's pilot, or a scenario's (headless HIL)."""

    caps = CAPS

    def __init__(
        self,
        plant: MavlinkPlant,
        preset: str,
        gains: Gains,
        plan: Plan,
        recorder: AsyncRecorder | None = None,
        trace_window: float = 600.0,
        folder: Path | None = None,
    ) -> None:
        """Fly ``plan`` on ``plant`` (already open) with ``preset``/``gains``; ``recorder``: where
        the flight is written (it is closed with the run); ``folder``: where the run's files are."""
        self.plant = plant
        self.folder = folder
        self.controller = make_controller(preset, gains)
        self.preset = preset
        self.base_gains = gains
        self.plan = plan
        self.recorder = recorder
        if recorder is not None:
            recorder.gains(max(plant.time, 0.0), gains, preset)
        self.call_period = 1.0 / CALL_HZ
        self.last_step_dt = self.call_period
        self.last_command: Command | None = None
        self.last_estimate: Estimate | None = None
        self.last_setpoint: Setpoint | None = None
        self.on_event: Callable[[float, Event], None] | None = None
        #: ``on_fault(t, stage, message)`` for a scheduled event the vehicle cannot take (skipped);
        #: None: it raises. The recorder reports its own errors when closed (its own thread).
        self.on_fault: Callable[[float, str, str], None] | None = None
        self.on_link_event: LinkEventHook | None = None
        self.recorder_error: str | None = None
        self.finished = False
        self.rate_scale = 1.0  # rates events fly the simulator only
        self.stage = ""  # as SimRun.stage: what the step is doing now
        self._rows = TraceWindow(trace_window)

    @classmethod
    def open(
        cls,
        link: str | Path,
        preset: str,
        gains: Gains,
        folder: Path | None,
        run_info: dict[str, Any],
        plan: Plan,
        trace_window: float = 600.0,
        vehicle: VehicleSpec | None = None,
    ) -> LinkRun:
        """Connect to ``link`` (a MAVLink URL or profile) in dry run; record into ``folder``
        (the raw stream as ``session.tlog``, what dry run would send as ``would_send.tlog``).
        ``vehicle``: the airframe on the link, drawn in the recording's model (None: no model)."""
        tlog = folder / "session.tlog" if folder else None
        would = folder / "would_send.tlog" if folder else None
        plant = MavlinkPlant.from_profile(link, dry_run=True, tlog=tlog, would_send_tlog=would)
        try:
            # no ground truth on a link: /tf follows the estimate
            recorder = AsyncRecorder(Recorder(folder / "recording", run_info, tf_from="estimate")) if folder else None
        except BaseException:
            plant.close()
            raise
        if recorder is not None and vehicle is not None:
            recorder.model(0.0, vehicle)
        return cls(plant, preset, gains, plan, recorder, trace_window, folder)

    # ---- the Run surface ------------------------------------------------------------------------
    def step(self) -> Command:
        pl = self.plant
        t = pl.time
        self.stage = "plant"
        est = pl.estimate()
        self.stage = "scenario"
        sp = self.plan.setpoint(t, est)
        for ev in self.plan.due_events(t):
            self._apply_scheduled(t, ev)
        self.stage = "controller"
        cmd = self.controller.update(est, sp)
        self.stage = "plant"
        pl.command(cmd)  # sent (armed), or counted as "would send" (dry run), after the safety chain
        self.stage = "recorder"
        self.last_command, self.last_estimate, self.last_setpoint = cmd, est, sp
        truth = pl.truth()
        tr = truth if truth is not None else self._from_estimate(est)
        self._rows.append(trace_row(t, tr.p, tr.v, tr.rpy, est, sp, cmd, len(self.plan.phases) - 1))
        rec = self.recorder
        if rec is not None:
            if truth is not None:
                rec.truth(truth)
            rec.estimate(est)
            rec.setpoint(t, sp)
            rec.command(cmd, self.preset)
        self.drain()
        self.stage = ""
        return cmd

    def drain(self) -> None:
        """The IMU samples and link events that came in since the last step, to the recorder."""
        pl, rec = self.plant, self.recorder
        imu = pl.drain_imu()
        if rec is not None:
            for t_imu, acc, gyro in imu:
                rec.imu(t_imu, acc, gyro)
        for t_ev, kind, params in pl.drain_events():
            if rec is not None:
                rec.event(t_ev, f"link_{kind}", params)
            if self.on_link_event is not None:
                self.on_link_event(t_ev, kind, params)

    def view(self) -> TruthState:
        """What the console shows: truth in a HIL world, else the estimate (hardware has no truth)."""
        tr = self.plant.truth()
        return tr if tr is not None else self._from_estimate(self.last_estimate or self.plant.estimate())

    @staticmethod
    def _from_estimate(est: Estimate) -> TruthState:
        q = euler_to_quat(est.roll, est.pitch, est.yaw)
        return TruthState(t=est.t, p=est.p, v=est.v, a=est.a, quat=q, omega=est.omega, rpy=(est.roll, est.pitch, est.yaw))

    @property
    def time(self) -> float:
        return self.plant.time

    @property
    def crash_reason(self) -> str | None:
        return None  # a vehicle on a link reports no crash of its own

    def wait_tick(self, timeout: float) -> bool:
        return self.plant.wait_state(timeout)

    def payloads(self) -> tuple[PayloadView, ...]:
        return ()

    def fan(self) -> FanView | None:
        return None

    def set_motors(self, armed: bool) -> None:
        """A link's motors follow the vehicle's own arming (:meth:`arm`, :meth:`kill`)."""

    def motors_on(self, pilot_armed: bool) -> bool:
        return pilot_armed

    def arm(self, confirm: bool) -> None:
        self.plant.arm(confirm=confirm)

    def disarm(self) -> None:
        self.plant.disarm()

    def kill(self) -> None:
        self.plant.kill()

    def in_safe_state(self, killed: bool) -> bool:
        return self.plant.state not in (LinkState.ARMING, LinkState.ARMED)

    def to_safe_state(self, reason: str) -> bool:
        """The failsafe when armed or arming (force-disarming a flying vehicle would drop it)."""
        if self.plant.state in (LinkState.ARMING, LinkState.ARMED):
            self.plant.failsafe("control_fault", reason)
        return True

    def refuse_switch(self) -> str | None:
        if self.plant.status().vehicle_armed:
            return "the vehicle on the link is armed: land and disarm (or kill) before switching"
        return None

    def link_status(self) -> LinkStatus | None:
        return self.plant.status()

    def conditions(self) -> Conditions:
        return Conditions(seed=None, battery=None)  # a real vehicle: no seed; its battery is in the link status

    def live_recorder(self) -> Recorder | None:
        return self.recorder.recorder if self.recorder is not None else None  # behind its writer thread

    def set_dry_run(self, on: bool) -> None:
        self.plant.set_dry_run(on)

    def reconnect(self) -> None:
        self.plant.reconnect()

    def set_gains(self, gains: Gains) -> None:
        self.base_gains = gains
        self.controller.set_gains(gains)
        if self.recorder is not None:
            self.recorder.gains(self.plant.time, gains, self.preset)

    def set_preset(self, preset: str) -> None:
        self.controller.set_preset(preset)
        self.preset = preset
        if self.recorder is not None:
            self.recorder.gains(self.plant.time, self.controller.gains, preset)

    def inject(self, ev: Event) -> None:
        """Apply an event now: in a HIL world any world event (a push, a grasp, the fan, ...);
        on a vehicle only a push, through the test vehicle's hook. ValueError otherwise."""
        t = self.plant.time
        self._apply(ev)
        self.plan.record_event(t, ev)
        self._log_event(t, ev)

    def _apply(self, ev: Event) -> None:
        world = self.plant.world
        if ev.kind == "push":
            self.plant.push(tuple(ev.params.force), ev.params.duration)
        elif world is not None:
            world.apply(ev)
        else:
            raise ValueError(f"a {ev.kind} event cannot be injected into a vehicle on a link (only push, on the test vehicle)")

    def _apply_scheduled(self, t: float, ev: Event) -> None:
        """A scenario's event; one the vehicle cannot take is a fault the run survives when it
        has a handler: skipped and reported."""
        try:
            self._apply(ev)
        except ValueError as exc:
            if self.on_fault is None:
                raise
            self.on_fault(t, "scenario", f"{ev.kind} event at {t:.2f} s refused: {exc}")
            return
        self._log_event(t, ev)

    def _log_event(self, t: float, ev: Event) -> None:
        if self.recorder is not None:
            self.recorder.event(t, ev.kind, ev.params.model_dump())
        if self.on_event is not None:
            self.on_event(t, ev)

    def trace(self) -> Trace:
        return self._rows.trace()

    def close(self) -> None:
        try:
            self.plant.close()
        finally:
            if self.recorder is not None:
                self.recorder.close()

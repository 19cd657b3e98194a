"""The console flying a vehicle on a MAVLink link instead of the simulator.

Same surface as :class:`~tmdc_console.loop.runner.SimRun` (step, gains, preset, events, trace,
recording), so the console's session, plots and API do not care which plant is connected. The
differences are the point of hardware-in-the-loop: time is the link's clock (x1 only: no
pause, no speed-up); there is no ground truth, so the console shows and records the estimate;
dry run is the default and arming goes through :meth:`MavlinkPlant.arm` with an explicit
confirmation; the kill switch works in every state.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..analysis.metrics import Trace
from ..core import Gains, make_controller
from ..core.frames import euler_to_quat
from ..core.types import Command, Estimate, Setpoint
from ..hil.plant import LinkState, MavlinkPlant
from ..hil.session import AsyncRecorder
from ..hil.status import LinkStatus
from ..loop.runner import trace_row
from ..loop.trace_window import TraceWindow
from ..plants.base import TruthState
from ..recording import Recorder
from ..scenarios.model import Event
from ..vehicle import VehicleSpec
from .pilot import ManualPilot
from .runs import Capabilities, Conditions, FanView, PayloadView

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


class LinkRun:
    """One connection to a vehicle, flown from the console's pilot."""

    caps = CAPS

    def __init__(
        self,
        link: str | Path,
        preset: str,
        gains: Gains,
        folder: Path | None,
        run_info: dict[str, Any],
        pilot: ManualPilot,
        trace_window: float = 600.0,
        vehicle: VehicleSpec | None = None,
    ) -> None:
        """``vehicle``: the airframe on the link, drawn in the recording's model (None: no model)."""
        self.folder = folder
        tlog = folder / "session.tlog" if folder else None
        would = folder / "would_send.tlog" if folder else None
        self.plant = MavlinkPlant.from_profile(link, dry_run=True, tlog=tlog, would_send_tlog=would)
        self.link = str(link)
        self.controller = make_controller(preset, gains)
        self.preset = preset
        self.base_gains = gains
        self.plan = pilot
        # no ground truth on a link: /tf follows the estimate
        self.recorder = AsyncRecorder(Recorder(folder / "recording", run_info, tf_from="estimate")) if folder else None
        if self.recorder is not None:
            if vehicle is not None:
                self.recorder.model(0.0, vehicle)
            self.recorder.gains(0.0, gains, preset)
        self.call_period = 1.0 / CALL_HZ
        self.last_step_dt = self.call_period
        self.last_command: Command | None = None
        self.last_estimate: Estimate | None = None
        self.last_setpoint: Setpoint | None = None
        self.on_event = None
        self.on_fault = None  # the recorder writes from its own thread (AsyncRecorder)
        self.recorder_error: str | None = None
        self.finished = False
        self.rate_scale = 1.0  # rates events fly the simulator only
        self.stage = ""  # as SimRun.stage: what the step is doing now
        self._rows = TraceWindow(trace_window)

    # ---- the SimRun surface -------------------------------------------------------------------
    def step(self) -> Command:
        pl = self.plant
        t = pl.time
        self.stage = "plant"
        est = pl.estimate()
        self.stage = "scenario"
        sp = self.plan.setpoint(t, est)
        self.stage = "controller"
        cmd = self.controller.update(est, sp)
        self.stage = "plant"
        pl.command(cmd)  # sent (armed), or counted as "would send" (dry run), after the safety chain
        self.stage = "recorder"
        self.last_command, self.last_estimate, self.last_setpoint = cmd, est, sp
        tr = self.view()
        self._rows.append(trace_row(t, tr.p, tr.v, tr.rpy, est, sp, cmd, len(self.plan.phases) - 1))
        rec = self.recorder
        if rec is not None:
            rec.estimate(est)
            rec.setpoint(t, sp)
            rec.command(cmd, self.preset)
            for t_imu, acc, gyro in pl.drain_imu():
                rec.imu(t_imu, acc, gyro)
        else:
            pl.drain_imu()
        for t_ev, kind, params in pl.drain_events():
            if rec is not None:
                rec.event(t_ev, f"link_{kind}", params)
        self.stage = ""
        return cmd

    def view(self) -> TruthState:
        """What the console shows: truth in a HIL world, else the estimate (hardware has no truth)."""
        tr = self.plant.truth()
        if tr is not None:
            return tr
        est = self.last_estimate or self.plant.estimate()
        q = euler_to_quat(est.roll, est.pitch, est.yaw)
        return TruthState(t=est.t, p=est.p, v=est.v, a=est.a, quat=q, omega=est.omega, rpy=(est.roll, est.pitch, est.yaw))

    # ---- the Run surface beyond SimRun's -------------------------------------------------------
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
        """On a link only a push exists (the test vehicle's hook, or a HIL world)."""
        if ev.kind != "push":
            raise ValueError(f"a {ev.kind} event cannot be injected into a vehicle on a link (only push, on the test vehicle)")
        self.plant.push(tuple(ev.params.force), ev.params.duration)
        self.plan.record_event(self.plant.time, ev)
        if self.recorder is not None:
            self.recorder.event(self.plant.time, ev.kind, ev.params.model_dump())
        if self.on_event is not None:
            self.on_event(self.plant.time, ev)

    def trace(self) -> Trace:
        return self._rows.trace()

    def close(self) -> None:
        try:
            self.plant.close()
        finally:
            if self.recorder is not None:
                self.recorder.close()

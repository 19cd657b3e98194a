"""A headless HIL flight: a scenario's flight plan flown through a :class:`MavlinkPlant`.

The flight is a :class:`~.link_run.LinkRun`, the run the console flies on a link, with the
scenario's plan in place of the console's pilot; this module adds what a flight without a
console needs: when to step, when the plan may start, when the flight is over.

The loop is the companion computer's: it wakes on each sample of the trigger stream (the IMU
by default), builds the estimate, runs TMDC, and hands the command to the plant, which sends
it (armed) or logs it as "would send" (dry run). At most ``rates.setpoint`` calls per second;
if the trigger stream is slower the loop also runs on a timer (fresh state is still required).

In an armed session the plan starts once the vehicle reports armed in OFFBOARD; before that
TMDC sees the vehicle on the ground and commands idle thrust, which is also PX4's required
set-point stream before the offboard switch. In dry run the plan starts at once (the vehicle
stays on the ground, so the take-off's thrust ramp is what "would be sent").

Everything is recorded like a simulation run (:class:`~tmdc_console.recording.Recorder`, plant
time), with the raw MAVLink stream beside it (``session.tlog``) and, in dry run, the frames
that would have been sent (``would_send.tlog``).
"""

from __future__ import annotations

import json
import math
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.metrics import Trace
from ..core import Gains
from ..core.types import Estimate, Setpoint
from ..scenarios.engine import FlightPlan, PhaseRecord
from ..scenarios.model import Event, Scenario
from .async_recorder import AsyncRecorder
from .link_run import LinkRun
from .plant import LinkState, MavlinkPlant


@dataclass
class HilResult:
    """How a session ended, and what it flew. Arrays per controller call; p is the truth in a
    HIL world, the estimate otherwise (``source`` says which)."""

    reason: str
    status: Any
    t: np.ndarray
    p: np.ndarray
    p_est: np.ndarray
    z_sp: np.ndarray
    thrust: np.ndarray
    live: np.ndarray  #: the plan was running (armed flight, or dry run)
    plan: FlightPlan
    source: str
    events: list[tuple[float, str, dict[str, Any]]] = field(default_factory=list)
    files: dict[str, Path] = field(default_factory=dict)
    world: dict[str, Any] | None = None

    def summary(self) -> dict[str, Any]:
        """Numbers for a report: highest z, per hover phase the mean z and RMSE from 2 s after
        first reaching the set point (the 3 s after a push left out), per push the dip below the
        set point and the recovery time (back within 5 cm and staying there for 1 s), whether it
        ended landed."""
        out: dict[str, Any] = {
            "reason": self.reason,
            "source": self.source,
            "duration": float(self.t[-1] - self.t[0]) if self.t.size else 0.0,
        }
        if not self.t.size:
            return out
        z = self.p[:, 2]
        out["z_max"] = float(z.max())
        calm = np.ones(self.t.size, bool)
        for t_ev, ev in self.plan.fired:
            if ev.kind == "push":
                calm &= ~((self.t >= t_ev) & (self.t < t_ev + 3.0))
        hovers = []
        for rec in self.plan.phases:
            if rec.kind != "hover" or rec.reached is None:
                continue
            end = rec.end if rec.end is not None else self.t[-1]
            m = (self.t >= rec.reached + 2.0) & (self.t <= end) & calm
            if m.sum() > 10:
                err = z[m] - rec.target[2]
                hovers.append(
                    {"z_target": rec.target[2], "z_mean": float(z[m].mean()), "z_rmse": float(np.sqrt(np.mean(err**2)))}
                )
        out["hover"] = hovers
        pushes = []
        for t_ev, ev in self.plan.fired:
            if ev.kind != "push":
                continue
            z_sp = float(np.interp(t_ev, self.t, self.z_sp))
            m = (self.t >= t_ev) & (self.t <= t_ev + 4.0)
            if not m.any():
                continue
            dip = float(z_sp - z[m].min())
            rec_t = None
            i0 = int(np.searchsorted(self.t, t_ev))
            bad = np.abs(z[i0:] - z_sp) > 0.05
            cum = np.concatenate([[0], np.cumsum(bad)])
            ends = np.searchsorted(self.t[i0:], self.t[i0:] + 1.0)
            for i in range(len(bad)):
                if not bad[i] and ends[i] < len(bad) and cum[ends[i]] - cum[i] == 0:
                    rec_t = float(self.t[i0 + i] - t_ev)
                    break
            pushes.append({"t": t_ev, "force": list(ev.params.force), "dip": dip, "recovered_after": rec_t})
        out["pushes"] = pushes
        st = self.status
        out["landed"] = bool(self.p_est[-1, 2] < 0.05)
        out["vehicle_armed_at_end"] = bool(st.vehicle_armed)
        out["setpoints_sent"] = st.setpoints_sent
        out["would_send"] = st.would_send
        out["latency_ms"] = st.latency_ms
        return out


class UntilLive:
    """A scenario's plan that starts only when told (``live``): before, and once it is done, the
    vehicle is asked to stay where it is on the ground (TMDC holds idle thrust and its integrators)
    and no event fires."""

    def __init__(self, plan: FlightPlan) -> None:
        self.flight = plan
        self.live = False

    @property
    def phases(self) -> list[PhaseRecord]:
        return self.flight.phases

    def setpoint(self, t: float, est: Estimate) -> Setpoint:
        if self.live:
            return self.flight.setpoint(t, est)
        return Setpoint.vertical_velocity(0.0, float(est.p[0]), float(est.p[1]), float(est.yaw))

    def due_events(self, t: float) -> list[Event]:
        return self.flight.due_events(t) if self.live else []

    def record_event(self, t: float, ev: Event) -> None:
        self.flight.record_event(t, ev)


class HilSession:
    """Fly ``scenario`` through ``plant`` with a TMDC controller (``preset``/``gains``).

    ``arm``: arm and fly (the plant must be out of dry run: the session turns dry run off only
    when ``arm`` is given -- the CLI's ``--arm`` flag). Without it the session is a dry run.
    ``recorder``: where the flight is written (the caller closes it, and the plant).
    """

    def __init__(
        self,
        plant: MavlinkPlant,
        scenario: Scenario,
        preset: str = "tmdc",
        gains: Gains | None = None,
        *,
        arm: bool = False,
        recorder: AsyncRecorder | None = None,
        duration: float | None = None,
        connect_timeout: float = 10.0,
        log: Any = None,
    ) -> None:
        self.plant = plant
        self.scenario = scenario
        self.plan = FlightPlan(scenario)
        self._gate = UntilLive(self.plan)
        self.arm = arm
        self.duration = duration
        self.connect_timeout = connect_timeout
        self.log = log or (lambda *_: None)
        self._events: list[tuple[float, str, dict[str, Any]]] = []
        #: plant times (s) the plan started and ended: the calls in between flew it
        self._live_from: float | None = None
        self._live_until: float | None = None
        #: the whole flight is kept (a headless flight's result covers it from take-off on)
        self.link_run = LinkRun(plant, preset, gains or Gains(), self._gate, recorder, trace_window=math.inf)
        self.link_run.on_link_event = self._link_event
        self.link_run.on_event = lambda t, ev: self._events.append((t, ev.kind, ev.params.model_dump()))
        self.link_run.on_fault = self._skipped

    def _link_event(self, t: float, kind: str, params: dict[str, Any]) -> None:
        self._events.append((t, f"link_{kind}", params))
        if kind in ("connected", "arming", "armed", "failsafe", "arm_failed", "disarmed", "kill", "reconnect"):
            self.log(f"{t:7.2f} s  {kind} {json.dumps(params) if params else ''}".rstrip())

    def _skipped(self, t: float, stage: str, message: str) -> None:
        self._events.append((t, "event_skipped", {"stage": stage, "reason": message}))
        if self.link_run.recorder is not None:
            self.link_run.recorder.event(t, "event_skipped", {"stage": stage, "reason": message})
        self.log(message)

    def run(self, max_time: float = 600.0) -> HilResult:
        """Fly until the plan is done (armed: and the vehicle disarmed), a failsafe or kill, the
        ``duration``, or ``max_time`` s. Returns what happened."""
        pl = self.plant
        rate = pl.profile.rates.setpoint
        ok = pl.wait_until(lambda s: s.vehicle_seen and s.state_age is not None and s.state_age < 0.5, self.connect_timeout)
        self.link_run.drain()  # what the link said while connecting, recorded
        if not ok:
            return self._result("no_vehicle")
        if self.arm:
            pl.set_dry_run(False)
            pl.arm(confirm=True)
        self._t_start = pl.time
        self._started = not self.arm  # a dry run flies the plan at once
        self._was_armed = False
        self._last_disarm = -1e9
        self._tokens, self._t_tok = 1.0, pl.time  # token bucket: on average at most `rate` calls/s, bursts of 2
        self._last_tick = pl.time
        self._reason: str | None = None
        self._error: BaseException | None = None
        self._done = threading.Event()
        self._tick_lock = threading.Lock()
        # The control step runs in the plant's I/O thread, right after each trigger sample is
        # parsed: no thread hand-off between the state's arrival and the set point (the hand-off
        # cost ~2 ms at p99 on a loaded 2-core machine). This thread only covers a late stream.
        pl.set_trigger_callback(self._tick)
        try:
            while not self._done.wait(1.5 / rate):
                if pl.time - self._last_tick >= 1.5 / rate:
                    self._tick(timer=True)  # the trigger stream is late: run on the latest state
                if pl.time - self._t_start >= max_time:
                    self._finish("max_time")
        finally:
            pl.set_trigger_callback(None)
            self._done.set()
        with self._tick_lock:  # a tick that was running finishes first
            pass
        if self._error is not None:
            raise self._error
        if self.arm and pl.state == LinkState.ARMED:
            pl.disarm()
            pl.wait_until(lambda s: not s.vehicle_armed, 3.0)
        self.link_run.drain()  # the disarm's events, recorded
        return self._result(self._reason or "max_time")

    def _finish(self, reason: str) -> None:
        if self._reason is None:
            self._reason = reason
        self._done.set()

    def _tick(self, timer: bool = False) -> None:
        """One controller call (I/O thread on a trigger sample, or the run thread on the timer)."""
        with self._tick_lock:
            if self._done.is_set():
                return
            try:
                self._step()
            except BaseException as exc:  # noqa: BLE001 - handed to run(), which re-raises
                self._error = exc
                self._finish("error")

    def _step(self) -> None:
        pl = self.plant
        rate = pl.profile.rates.setpoint
        now = pl.time
        self._tokens, self._t_tok = min(2.0, self._tokens + (now - self._t_tok) * rate), now
        if self._tokens < 1.0:
            return  # the trigger stream is faster than the declared set-point rate
        self._tokens -= 1.0
        self._last_tick = now
        state = pl.state
        if state in (LinkState.FAILSAFE, LinkState.KILLED):
            self._finish(state.value)
            return
        if pl.world is not None and pl.world.crash:
            self._finish("crash")
            return
        if self.arm:
            if state == LinkState.ARMED:
                self._was_armed = self._started = True
            elif state == LinkState.CONNECTED:
                if self._was_armed:  # disarmed on the ground (in the air it is a failsafe)
                    self._finish("plan_done" if self.plan.done or self._on_final_landing() else "vehicle_disarmed")
                    return
                if pl.status().last_error:
                    self._finish("arm_failed")
                    return
        live = self._started and not self.plan.done
        if live and self._live_from is None:
            self._live_from = now
        elif not live and self._live_from is not None and self._live_until is None:
            self._live_until = now
        self._gate.live = live
        self.link_run.step()
        if self.plan.done:
            if not self.arm:
                self._finish("plan_done")
                return
            if state == LinkState.ARMED and now - self._last_disarm > 1.0:
                self._last_disarm = now
                pl.disarm()  # idle keeps streaming until the vehicle reports disarmed
        if self.duration is not None and now - self._t_start >= self.duration:
            self._finish("duration")

    def _on_final_landing(self) -> bool:
        """The plan is in its last phase, a landing: a vehicle that disarms itself on the ground
        then (PX4's COM_DISARM_LAND) has ended the landing, whichever land detector said so first."""
        phases = self.plan.phases
        return bool(phases) and phases[-1].kind == "land" and len(phases) == len(self.scenario.phases)

    def _result(self, reason: str) -> HilResult:
        tr: Trace = self.link_run.trace()
        t = tr.t
        live = np.zeros(t.size, bool)
        if self._live_from is not None:
            live = (t >= self._live_from) & (t < (self._live_until if self._live_until is not None else np.inf))
        world = self.plant.world.stats() if self.plant.world is not None else None
        return HilResult(
            reason=reason,
            status=self.plant.status(),
            t=t,
            p=tr.p,
            p_est=tr.p_est,
            z_sp=tr.p_sp[:, 2] if t.size else np.zeros(0),
            thrust=tr.thrust,
            live=live,
            plan=self.plan,
            source="truth" if self.plant.world is not None else "estimate",
            events=list(self._events),
            world=world,
        )


def wait_for_vehicle(plant: MavlinkPlant, timeout: float) -> bool:
    """True once the vehicle's HEARTBEAT and fresh state arrived (CLI helper)."""
    deadline = time.monotonic() + timeout
    return plant.wait_until(
        lambda s: s.vehicle_seen and s.state_age is not None and s.state_age < 0.5, max(0.0, deadline - time.monotonic())
    )

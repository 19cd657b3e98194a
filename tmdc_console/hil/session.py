"""A headless HIL flight: a scenario's flight plan flown through a :class:`MavlinkPlant`.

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
import queue
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ..core import Controller, Gains, make_controller
from ..core.types import Estimate, Setpoint
from ..loop.runner import apply_event
from ..recording import Recorder
from ..scenarios.engine import FlightPlan
from ..scenarios.model import Event, Scenario
from .plant import LinkState, MavlinkPlant


class AsyncRecorder:
    """Runs a :class:`Recorder` in its own thread so the control loop never waits for a write
    (an MCAP chunk's compression takes tens of ms). Calls are queued in order; the recorder
    itself is only ever touched by that one thread, as it requires."""

    def __init__(self, recorder: Recorder) -> None:
        self.recorder = recorder
        self._q: queue.SimpleQueue = queue.SimpleQueue()
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="hil-recorder", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while True:
            item = self._q.get()
            if item is None:
                return
            name, args = item
            if self.error is None:
                try:
                    getattr(self.recorder, name)(*args)
                except BaseException as exc:  # noqa: BLE001 - reported by close()
                    self.error = exc

    def __getattr__(self, name: str) -> Any:
        if name not in ("truth", "estimate", "setpoint", "command", "imu", "event", "gains", "model"):
            raise AttributeError(name)
        return lambda *args: self._q.put((name, args))

    def close(self) -> None:
        self._q.put(None)
        self._thread.join()
        self.recorder.close()
        if self.error is not None:
            raise self.error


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


class HilSession:
    """Fly ``scenario`` through ``plant`` with a TMDC controller (``preset``/``gains``).

    ``arm``: arm and fly (the plant must be out of dry run: the session turns dry run off only
    when ``arm`` is given -- the CLI's ``--arm`` flag). Without it the session is a dry run.
    """

    def __init__(
        self,
        plant: MavlinkPlant,
        scenario: Scenario,
        preset: str = "tmdc",
        gains: Gains | None = None,
        *,
        arm: bool = False,
        recorder: Recorder | AsyncRecorder | None = None,
        duration: float | None = None,
        connect_timeout: float = 10.0,
        log: Any = None,
    ) -> None:
        self.plant = plant
        self.scenario = scenario
        self.preset = preset
        self.gains = gains or Gains()
        self.controller: Controller = make_controller(preset, self.gains)
        self.plan = FlightPlan(scenario)
        self.arm = arm
        self.recorder = recorder
        self.duration = duration
        self.connect_timeout = connect_timeout
        self.log = log or (lambda *_: None)
        self._rows: list[HilSample] = []
        self._events: list[tuple[float, str, dict[str, Any]]] = []
        self.last_estimate: Estimate | None = None

    def _idle(self, est: Estimate) -> Setpoint:
        # on the ground, no climb demand: TMDC holds idle thrust and its integrators
        return Setpoint.vertical_velocity(0.0, float(est.p[0]), float(est.p[1]), float(est.yaw))

    def _apply(self, ev: Event, t: float) -> None:
        pl = self.plant
        try:
            if ev.kind == "push":
                pl.push(tuple(ev.params.force), ev.params.duration)
            elif pl.world is not None and ev.kind != "rates":
                with pl.world._lock:  # noqa: SLF001 - the world's physics lock
                    apply_event(ev, pl.world.plant)
            else:
                raise ValueError(f"a {ev.kind!r} event cannot be applied to a real vehicle")
            self._record_event(t, f"event:{ev.kind}", ev.params.model_dump())
        except ValueError as exc:
            self._record_event(t, "event_skipped", {"kind": ev.kind, "reason": str(exc)})
            self.log(f"event {ev.kind} skipped: {exc}")

    def _record_event(self, t: float, kind: str, params: dict[str, Any]) -> None:
        self._events.append((t, kind, params))
        if self.recorder is not None:
            self.recorder.event(t, kind, params)

    def _drain(self) -> None:
        for t, kind, params in self.plant.drain_events():
            self._record_event(t, kind, params)
            if kind in ("connected", "arming", "armed", "failsafe", "arm_failed", "disarmed", "kill", "reconnect"):
                self.log(f"{t:7.2f} s  {kind} {json.dumps(params) if params else ''}".rstrip())
        if self.recorder is not None:
            for t_imu, acc, gyro in self.plant.drain_imu():
                self.recorder.imu(t_imu, acc, gyro)
        else:
            self.plant.drain_imu()

    def run(self, max_time: float = 600.0) -> HilResult:
        """Fly until the plan is done (armed: and the vehicle disarmed), a failsafe or kill, the
        ``duration``, or ``max_time`` s. Returns what happened."""
        pl = self.plant
        rate = pl.profile.rates.setpoint
        if self.recorder is not None:
            self.recorder.gains(max(pl.time, 0.0), self.controller.gains, self.preset)
        ok = pl.wait_until(lambda s: s.vehicle_seen and s.state_age is not None and s.state_age < 0.5, self.connect_timeout)
        self._drain()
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
        self._drain()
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
                self._step(timer)
            except BaseException as exc:  # noqa: BLE001 - handed to run(), which re-raises
                self._error = exc
                self._finish("error")

    def _step(self, timer: bool) -> None:
        pl = self.plant
        rate = pl.profile.rates.setpoint
        now = pl.time
        self._tokens, self._t_tok = min(2.0, self._tokens + (now - self._t_tok) * rate), now
        if self._tokens < 1.0:
            return  # the trigger stream is faster than the declared set-point rate
        self._tokens -= 1.0
        self._last_tick = now
        self._drain()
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
                if self._was_armed:
                    self._finish("plan_done" if self.plan.done else "vehicle_disarmed")
                    return
                if pl.status().last_error:
                    self._finish("arm_failed")
                    return
        est = pl.estimate()
        self.last_estimate = est
        live = self._started and not self.plan.done
        if live:
            sp = self.plan.setpoint(now, est)
            for ev in self.plan.due_events(now):
                self._apply(ev, now)
        else:
            sp = self._idle(est)
        cmd = self.controller.update(est, sp)
        pl.command(cmd)
        self._sample(now, est, sp, cmd, live)
        if self.plan.done:
            if not self.arm:
                self._finish("plan_done")
                return
            if state == LinkState.ARMED and now - self._last_disarm > 1.0:
                self._last_disarm = now
                pl.disarm()  # idle keeps streaming until the vehicle reports disarmed
        if self.duration is not None and now - self._t_start >= self.duration:
            self._finish("duration")

    def _sample(self, t: float, est: Estimate, sp: Setpoint, cmd: Any, live: bool) -> None:
        tr = self.plant.truth()
        self._rows.append(
            HilSample(t, tr.p.copy() if tr is not None else est.p.copy(), est.p.copy(), float(sp.p[2]), cmd.thrust, live)
        )
        rec = self.recorder
        if rec is not None:
            if tr is not None:
                rec.truth(tr)
            rec.estimate(est)
            rec.setpoint(t, sp)
            rec.command(cmd, self.preset)

    def _result(self, reason: str) -> HilResult:
        rows = self._rows
        cols = (
            {f: np.array(c) for f, c in zip(HilSample._fields, zip(*rows, strict=True), strict=True)}
            if rows
            else {f: np.zeros((0, 3) if f in ("p", "p_est") else 0) for f in HilSample._fields}
        )
        world = self.plant.world.stats() if self.plant.world is not None else None
        return HilResult(
            reason=reason,
            status=self.plant.status(),
            t=cols["t"],
            p=cols["p"],
            p_est=cols["p_est"],
            z_sp=cols["z_sp"],
            thrust=cols["thrust"],
            live=cols["live"].astype(bool),
            plan=self.plan,
            source="truth" if self.plant.world is not None else "estimate",
            events=list(self._events),
            world=world,
        )


class HilSample(NamedTuple):
    """One controller call of a HIL flight: sim time (s), the position shown (m, ENU: the HIL
    world's truth, else the estimate), the estimate, the z set point (m), the thrust command
    (%), and whether set points were going out (armed, not dry run)."""

    t: float
    p: np.ndarray
    p_est: np.ndarray
    z_sp: float
    thrust: float
    live: bool


def wait_for_vehicle(plant: MavlinkPlant, timeout: float) -> bool:
    """True once the vehicle's HEARTBEAT and fresh state arrived (CLI helper)."""
    deadline = time.monotonic() + timeout
    return plant.wait_until(
        lambda s: s.vehicle_seen and s.state_age is not None and s.state_age < 0.5, max(0.0, deadline - time.monotonic())
    )

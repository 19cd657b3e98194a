"""The MAVLink plant: TMDC flies a real (or test) flight controller through its offboard
attitude interface, behind the same :class:`~tmdc_console.plants.base.Plant` interface as the
simulator.

Data flow (the paper's setup: TMDC on a companion computer, the autopilot's attitude loop below):

- in: HEARTBEAT (mode, armed), ATTITUDE, LOCAL_POSITION_NED or ODOMETRY, HIGHRES_IMU or
  SCALED_IMU, EXTENDED_SYS_STATE, COMMAND_ACK, STATUSTEXT, TIMESYNC; converted to ENU/FLU
  (``frames``) as they arrive, with out-of-order and delayed samples refused;
- out: SET_ATTITUDE_TARGET (q from roll*, pitch* at the current heading, body yaw rate,
  thrust = % / 100) -- only when armed (or arming), never in dry run; HEARTBEAT; TIMESYNC;
  MAV_CMD_SET_MESSAGE_INTERVAL for the declared streams; arming and mode commands.

Time is the console's monotonic clock in s since the plant was created. A background I/O
thread reads the link, sends heartbeats, watches link health and runs the arming sequence, so
link loss is caught even when nobody calls the plant.

The parts, each on the plant's clock and without I/O of its own unless said: :mod:`.inbox`
(messages in, routed), :mod:`.outbox` (messages out; the ENU/FLU -> NED/FRD of the set point),
:mod:`.timesync`, :mod:`.rates`, :mod:`.health` (link-loss verdicts), :mod:`.setpoints` (the
stream's counters and latency), :mod:`.arming` (the arming sequence, the KILL repeats) and
:mod:`.status` (:class:`LinkStatus` and the states). The plant holds their state under one lock
and runs the state machine between them.

Safety, in order of precedence (each stops everything after it):

1. kill / failsafe latch: after :meth:`kill` or a failsafe nothing streams until :meth:`reconnect`;
2. dry run (the default): set points are computed, counted and written to ``would_send.tlog``,
   the vehicle is never armed or switched to offboard;
3. arming: set points leave only after an explicit :meth:`arm` (``confirm=True``), first as the
   PX4 "proof of life" before the offboard switch, then armed;
4. fresh state: no set point is sent on state older than ``safety.stale_after``;
5. geofence: leaving the box is a failsafe (the vehicle is asked to land);
6. limits: thrust, roll*, pitch*, yaw rate clamped;
7. link loss: no accepted state for ``link_timeout`` (or no HEARTBEAT for
   ``heartbeat_timeout``) -> failsafe. Signing (when configured) refuses unsigned frames at
   the parser, before any of this sees them; the peer lock (:mod:`.peer`: the vehicle's address
   and ids) drops every other sender's frames, and the console sends to the vehicle only.
"""

from __future__ import annotations

import threading
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..core.types import Command, Estimate
from ..plants.base import Plant, TruthState
from . import px4
from .clock import SYSTEM_CLOCK, Clock
from .health import Heard, link_ok, state_age
from .inbox import Inbox
from .link import MavLink, TlogWriter
from .linkio import LinkIO
from .outbox import Outbox, WouldSend, yaw_of
from .profile import LinkProfile, resolve_profile
from .safety import limit_command
from .setpoints import SetpointStream
from .state import StateDecoder
from .status import UNSIGNED_NOTE, ArmingRefused, Failsafe, LinkState, LinkStatus, landed_name, latency_summary
from .supervisor import STOPPED, STREAMING, Supervisor

__all__ = ["ArmingRefused", "Failsafe", "LinkState", "LinkStatus", "MavlinkPlant", "yaw_of"]


class MavlinkPlant(Plant):
    """A vehicle on a MAVLink link (offboard attitude), optionally with a HIL world.

    Use :meth:`from_profile` (a profile file/name in ``hil/`` or a bare URL). ``world`` (a
    :class:`~.world.HilWorld`) makes this a HIL simulation session: the world feeds the
    vehicle's sensors and gives :meth:`truth`. ``clock``: the monotonic clock and sleep of
    the plant and its link (:mod:`.clock`; the real one by default).
    """

    kind = "mavlink"

    def __init__(
        self,
        profile: LinkProfile,
        *,
        dry_run: bool = True,
        tlog: str | Path | None = None,
        would_send_tlog: str | Path | None = None,
        world: Any | None = None,
        clock: Clock = SYSTEM_CLOCK,
    ) -> None:
        self.profile = profile
        self._clock = clock
        self._t0 = clock.monotonic()
        self._sp = SetpointStream()
        self._out = Outbox(profile, lambda: self._io.link)
        self._sup = Supervisor(profile, self._out, self._sp, lambda: self.time, dry_run)
        self.world = world
        self._io = LinkIO(profile, self._sup, self._sp, self._out, clock=clock, mono=self._mono, world=world)
        self._lock, self._cond, self._stop = self._io.lock, self._io.cond, self._io.stop
        self._tlog = TlogWriter(tlog) if tlog else None
        self._io.tlog = self._io.link.tlog = self._tlog
        self._would = WouldSend(self._io.link.mod, profile, would_send_tlog)
        self._seen_seq = 0
        self._est_trigger_t: float | None = None
        if world is not None:
            world.attach(self)
        self._io.start()
        if world is not None:
            world.start()

    @classmethod
    def from_profile(cls, path_or_url: str | Path | LinkProfile, dry_run: bool = True, **kwargs: Any) -> MavlinkPlant:
        """Build from a profile file, a profile name in ``hil/`` or a bare link URL.

        kwargs: ``tlog``, ``would_send_tlog``, ``world``, ``clock``, and any top-level profile key
        (e.g. ``url=...``) to override."""
        own = {k: kwargs.pop(k) for k in ("tlog", "would_send_tlog", "world", "clock") if k in kwargs}
        return cls(resolve_profile(path_or_url, **kwargs), dry_run=dry_run, **own)

    # ---- link --------------------------------------------------------------------------------
    @property
    def _link(self) -> MavLink:
        return self._io.link

    @property
    def _in(self) -> Inbox:
        return self._io.inbox

    @property
    def _dec(self) -> StateDecoder:
        return self._io.inbox.dec

    @property
    def _thread(self) -> threading.Thread:
        return self._io.thread

    def _send(self, msg: Any) -> None:
        self._link.send(msg)

    def send_message(self, msg: Any) -> None:
        """Send any MAVLink message (the HIL world uses this; not subject to the set-point checks)."""
        self._send(msg)

    @property
    def mav(self) -> Any:
        """The codec (``self.mav.<message>_encode(...)`` builds messages)."""
        return self._link.mav

    @property
    def link(self) -> MavLink:
        return self._link

    # ---- Plant interface -----------------------------------------------------------------
    @property
    def time(self) -> float:
        return self._clock.monotonic() - self._t0

    def _mono(self, t: float) -> float:
        return t - self._t0

    def advance(self, t: float) -> None:
        """Wait (reading the link in the background) until plant time ``t`` (s)."""
        with self._cond:
            while not self._stop.is_set():
                left = t - self.time
                if left <= 0:
                    return
                self._cond.wait(min(left, 0.05))

    def set_trigger_callback(self, fn: Any) -> None:
        """Call ``fn()`` in the link's I/O thread right after each new trigger sample (None to
        stop): the lowest-latency way to run a control step on fresh state. ``fn`` must be quick
        and may call estimate() and command(); while it runs, the link is not read."""
        with self._lock:
            self._io.on_trigger = fn

    def wait_state(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s for a new sample of the trigger stream (``profile.trigger``,
        the IMU by default: a companion woken by each IMU sample). True if one arrived."""
        deadline = self._clock.monotonic() + timeout
        with self._cond:
            while self._dec.seq == self._seen_seq and not self._stop.is_set():
                left = deadline - self._clock.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
            new = self._dec.seq != self._seen_seq
            self._seen_seq = self._dec.seq
            return new

    def estimate(self) -> Estimate:
        """The latest accepted state in ENU/FLU, gravity removed from the IMU's specific force
        (:class:`~.state.StateDecoder`). Before any state has arrived: zeros, on the ground."""
        with self._lock:
            self._est_trigger_t = self._dec.trigger_t
            return self._dec.estimate(self.time)

    def command(self, cmd: Command) -> None:
        """Hand a TMDC command to the vehicle after the safety checks (module docstring)."""
        now = self._clock.monotonic()
        with self._lock:
            # what the controller asks for, sent or not: the land detector weighs it
            self._dec.land.command(cmd.thrust, cmd.diag.v_sp[2])
            state = self._sup.state
            if state in STOPPED:
                self._sp.held += 1
                return
            lim = limit_command(cmd, self.profile.safety)
            if lim is None:
                self._sp.held += 1
                self._sup.event("held", reason="non-finite command")
                return
            if lim.clipped:
                self._sp.clipped += 1
            age = self._state_age(now)
            if age is None or age > self.profile.safety.stale_after:
                self._sp.held += 1
                return
            p = self._dec.position()
            if p is not None and not self.profile.safety.geofence.contains(p):
                self._sup.failsafe("geofence", f"left the geofence at ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) m")
                return
            msg = self._out.attitude_target(lim, self._dec.yaw(), int(self.time * 1000))
            live = not self._sup.dry_run and state in STREAMING
            trig = self._est_trigger_t
        if live:
            self._send(msg)
        else:
            self._would.write(msg)
        done = self._clock.monotonic()
        with self._lock:
            if live:
                self._sp.went_out(now)
            else:
                self._sp.kept()
            if trig is not None:
                self._sp.latency.append((done - trig) * 1e3)

    def truth(self) -> TruthState | None:
        """Ground truth of the HIL world (stamped with plant time); None on a real vehicle."""
        if self.world is None:
            return None
        tr = self.world.truth()
        return replace(tr, t=self.time) if tr is not None else None

    def close(self) -> None:
        if self._stop.is_set():
            return
        if self.world is not None:
            self.world.stop()
        self._io.close()
        for t in (self._tlog, self._would.tlog):
            if t is not None:
                t.close()

    # ---- user actions ------------------------------------------------------------------------
    @property
    def dry_run(self) -> bool:
        return self._sup.dry_run

    @property
    def state(self) -> LinkState:
        return self._sup.state

    def set_dry_run(self, on: bool) -> None:
        """Dry run on (nothing is ever sent or armed) or off (set points may leave after arm()).
        Refused while armed: land and disarm first (or kill)."""
        with self._lock:
            self._sup.set_dry_run(on)

    def arm(self, confirm: bool = False) -> None:
        """Start the arming sequence: stream set points (PX4's proof of life, ``offboard_warmup``
        s), switch to OFFBOARD, then arm. Returns at once; watch ``status().state`` (ARMED) or
        ``last_error``. Needs ``confirm=True`` (the UI's confirmation), dry run off, a live link
        with fresh state, the vehicle disarmed and inside the geofence (:class:`ArmingRefused`
        says which is missing)."""
        with self._lock:
            self._sup.arm(self._clock.monotonic(), confirm, self._in, self._heard())

    def disarm(self) -> None:
        """Ask the vehicle to disarm (PX4 refuses in flight: use kill to cut the motors). Set
        points keep streaming until the vehicle reports disarmed."""
        with self._lock:
            self._sup.disarm()
        self._out.disarm()

    def kill(self) -> None:
        """Cut the motors now: force-disarm (ARM_DISARM param2 = 21196), repeated, and stop
        streaming. Works in every state, dry run included (a disarm cannot move a vehicle)."""
        with self._lock:
            self._sup.kill(self._clock.monotonic())
        self._io.send_kill()

    def failsafe(self, kind: str, reason: str) -> None:
        """Stop streaming now as a failsafe of ``kind`` (the console's supervisor: its control loop
        stopped or failed): armed, the vehicle is asked to land. Any thread; reconnect() resumes."""
        with self._lock:
            self._sup.failsafe(kind, reason)

    def reconnect(self) -> None:
        """Leave failsafe/killed: reopen the link and start over (CONNECTING, then CONNECTED
        once the vehicle's HEARTBEAT is back). Nothing streams until the next arm()."""
        with self._lock:
            self._io.reopen()
            self._seen_seq = 0
            self._est_trigger_t = None
            self._sup.event("reconnect")

    def push(self, force: tuple[float, float, float], duration: float) -> None:
        """An external push (N, world ENU) for ``duration`` s: applied to the HIL world, or sent
        to the test vehicle as its MAV_CMD_USER_1 hook (profile ``test_hooks: true`` only)."""
        if self.world is not None:
            self.world.push(force, duration)
            return
        if not self.profile.test_hooks:
            raise ValueError("push needs a HIL world or the test vehicle's hook (profile test_hooks: true)")
        self._out.push(force, duration)

    def vehicle_stats(self, timeout: float = 2.0) -> dict[str, float]:
        """Ask the test vehicle for its counters (MAV_CMD_USER_2 -> NAMED_VALUE_INT) and return
        the values that arrived after the request (empty if none within ``timeout`` s)."""
        t_req = self._clock.monotonic()
        self._out.command_long(px4.CMD_TEST_STATS)
        deadline = t_req + timeout
        while self._clock.monotonic() < deadline:
            self._clock.sleep(0.05)
            with self._lock:
                fresh = self._in.named_since(t_req)
            if fresh and "hil_gap" in fresh:  # the last value the vehicle sends
                return fresh
        with self._lock:
            return self._in.named_since(t_req)

    def named_values(self) -> dict[str, float]:
        """The latest NAMED_VALUE_INT / NAMED_VALUE_FLOAT per name from the vehicle."""
        with self._lock:
            return {k: v.value for k, v in self._in.named.items()}

    def set_mode(self, name: str) -> None:
        """Ask for a PX4 mode by name (AUTO.LAND, AUTO.LOITER, ...). OFFBOARD only via arm()."""
        if name == "OFFBOARD":
            raise ValueError("offboard is entered by arm(confirm=True), after the set-point stream")
        self._out.set_mode(name)

    # ---- status ------------------------------------------------------------------------------
    def status(self) -> LinkStatus:
        now = self._clock.monotonic()
        with self._lock:
            lat = np.fromiter(self._sp.latency, float, len(self._sp.latency))
        lat_ms = latency_summary(lat)  # outside the lock: the I/O thread must never wait for a UI poll
        with self._lock:
            inbox, link, sp, sup = self._in, self._link, self._sp, self._sup
            hb = inbox.hb
            rejected = dict(inbox.rejected + self._dec.rejected)
            for reason, n in link.rx_bad.items():
                rejected[f"bad:{reason}"] = n
            if link.rx_unknown:
                rejected["unknown_id"] = link.rx_unknown
            stranger = link.lock.last_stranger
            rates = self._io.rates
            return LinkStatus(
                state=sup.state,
                dry_run=sup.dry_run,
                url=str(link.url),
                link_ok=link_ok(now, self._heard(), self.profile.safety),
                vehicle_seen=hb is not None,
                vehicle_armed=inbox.armed,
                vehicle_mode=inbox.mode,
                base_mode=hb.base_mode if hb is not None else 0,
                custom_mode=hb.custom_mode if hb is not None else 0,
                system_status=hb.system_status if hb is not None else 0,
                landed_state=landed_name(inbox.landed_state),
                arm_step=sup.arming.step if sup.arming is not None else "",
                rates_in=dict(rates.rates_in),
                rates_out=dict(rates.rates_out),
                setpoint_rate=rates.rates_out.get("SET_ATTITUDE_TARGET", 0.0) or rates.rates_out.get("would_send", 0.0),
                setpoints_sent=sp.sent,
                would_send=sp.would_send,
                held=sp.held,
                clipped=sp.clipped,
                rtt_ms=self._io.timesync.rtt_ms,
                latency_ms=lat_ms,
                dropped=link.seq_gaps,
                peer=str(link.peer) if link.peer is not None else "",
                strangers=link.strangers,
                last_stranger=f"{stranger[0]}:{stranger[1]}" if stranger else "",
                clock_jumps=self._dec.clock_jumps,
                rejected=rejected,
                state_age=self._state_age(now),
                last_failsafe=sup.last_failsafe,
                last_error=sup.last_error,
                signing=self._io.signed,
                signing_note="" if self._io.signed else UNSIGNED_NOTE,
                statustext=inbox.statustext,
                time=self.time,
            )

    def drain_events(self) -> list[tuple[float, str, dict[str, Any]]]:
        """(t s, kind, params) of state changes since the last call (for the recording)."""
        with self._lock:
            out, self._sup.events = self._sup.events, []
        return out

    def drain_imu(self) -> list[tuple[float, np.ndarray, np.ndarray]]:
        """Accepted IMU samples (t s, specific force m/s^2 body FLU, gyro rad/s FLU) since the last call."""
        with self._lock:
            out, self._dec.imu_log = self._dec.imu_log, []
        return out

    def flush_logs(self) -> None:
        """Flush the tlogs to disk (they are complete on close anyway)."""
        for t in (self._tlog, self._would.tlog):
            if t is not None:
                t.flush()

    def reset_latency(self) -> None:
        """Forget latency samples (benchmarks measure a steady phase only)."""
        with self._lock:
            self._sp.latency.clear()

    def wait_until(self, pred: Any, timeout: float) -> bool:
        """Poll ``pred(status)`` every 20 ms for up to ``timeout`` s (tests, CLI)."""
        deadline = self._clock.monotonic() + timeout
        while self._clock.monotonic() < deadline:
            if pred(self.status()):
                return True
            self._clock.sleep(0.02)
        return bool(pred(self.status()))

    # ---- internals (caller holds the lock unless noted) ---------------------------------------
    def _heard(self) -> Heard:
        return self._io.heard()

    def _state_age(self, now: float) -> float | None:
        return state_age(now, self._heard())

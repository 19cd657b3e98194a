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
from collections import Counter, deque
from dataclasses import asdict, dataclass, field, replace
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np

from ..core.frames import euler_to_quat, quat_to_euler
from ..core.types import Command, Estimate
from ..plants.base import Plant, TruthState
from . import px4
from .arming import KILL_REPEAT, MAV_CMD_ARM_DISARM, MAV_CMD_DO_SET_MODE, STREAM_GAP, ArmingSequence, KillRepeat, Seen
from .clock import SYSTEM_CLOCK, Clock
from .frames import (
    ned_to_enu,
    quat_enu_flu_to_ned_frd,
    quat_ned_frd_to_enu_flu,
)
from .link import LinkError, MavLink, Received, TlogWriter
from .peer import PeerRule
from .profile import LinkProfile, resolve_profile
from .safety import limit_command
from .state import STATE_KINDS, StateDecoder

MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, MAV_STATE_ACTIVE = 18, 8, 4
MAV_FRAME_LOCAL_NED, MAV_FRAME_BODY_FRD = 1, 12
ATTITUDE_TARGET_IGNORE_ROLL_PITCH_RATE = 1 | 2  # roll and pitch rate ignored: attitude + yaw rate + thrust
MAV_LANDED_STATE = {0: "undefined", 1: "on_ground", 2: "in_air", 3: "takeoff", 4: "landing"}
UNSIGNED_NOTE = (
    "unsigned: any program that can send to this link can try to command the vehicle or feed it "
    "to the console; sign it (profile signing: {key: FILE}, the same key on the vehicle)"
)


class LinkState(StrEnum):
    """The console's side of the session."""

    CONNECTING = "connecting"  #: link open, no vehicle HEARTBEAT yet
    CONNECTED = "connected"  #: vehicle seen; nothing streams (dry run, or disarmed)
    ARMING = "arming"  #: streaming set points, asking for offboard, then arming
    ARMED = "armed"  #: armed in offboard, set points streaming
    FAILSAFE = "failsafe"  #: streaming stopped (link loss, geofence, vehicle left offboard); reconnect() to resume
    KILLED = "killed"  #: force-disarm sent; reconnect() to resume
    CLOSED = "closed"


class ArmingRefused(ValueError):
    """arm() was refused (no confirmation, dry run, no link, failsafe, ...): one-line reason."""


@dataclass(frozen=True)
class Failsafe:
    """Why streaming stopped: time (s, plant clock), kind (link_loss, stale_state, geofence,
    vehicle_mode, vehicle_disarmed, kill) and a one-line reason."""

    t: float
    kind: str
    reason: str


@dataclass(frozen=True)
class LinkStatus:
    """A snapshot for the UI. Rates in Hz (1-s window), times in s, latencies in ms."""

    state: LinkState
    dry_run: bool
    url: str
    link_ok: bool  #: state and heartbeats arriving within their timeouts
    vehicle_seen: bool
    vehicle_armed: bool
    vehicle_mode: str  #: PX4 mode name from HEARTBEAT (e.g. OFFBOARD, AUTO.LAND)
    base_mode: int
    custom_mode: int
    system_status: int
    landed_state: str
    arm_step: str  #: what an arming sequence waits for ("" when not arming)
    rates_in: dict[str, float]
    rates_out: dict[str, float]
    setpoint_rate: float  #: SET_ATTITUDE_TARGET sent per s (would-send per s in dry run)
    setpoints_sent: int
    would_send: int  #: set points computed but not sent (dry run or not armed)
    held: int  #: set points blocked by a safety check (stale state, non-finite, failsafe)
    clipped: int  #: set points changed by the thrust/tilt/yaw-rate limits
    rtt_ms: float | None  #: TIMESYNC round trip, median of the last 20
    latency_ms: dict[str, float]  #: state arrival -> set point out: median, p99, max, n
    dropped: int  #: MAVLink sequence gaps (lost frames) from the vehicle
    peer: str  #: the vehicle the link is locked to (address, system, component); "" before the lock
    strangers: int  #: frames dropped because they were not the peer's (anyone else on the link)
    last_stranger: str  #: the address of the latest of them ("" when none)
    clock_jumps: int  #: jumps of the vehicle's clock the state streams followed (reboot, glitch)
    rejected: dict[str, int]  #: frames/samples refused: signature, bad data, stale, out_of_order, ...
    state_age: float | None  #: s since the newest accepted state sample
    last_failsafe: Failsafe | None
    last_error: str
    signing: bool
    signing_note: str  #: "" on a signed link; else what that means and how to sign
    statustext: str  #: the vehicle's latest STATUSTEXT
    time: float

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["state"] = self.state.value
        return d


@dataclass
class _Rates:
    last_t: float = 0.0
    last_in: Counter = field(default_factory=Counter)
    last_out: Counter = field(default_factory=Counter)
    rates_in: dict[str, float] = field(default_factory=dict)
    rates_out: dict[str, float] = field(default_factory=dict)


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
        self._lock = threading.RLock()
        self._cond = threading.Condition(self._lock)
        self._dry_run = bool(dry_run)
        self._key = profile.signing_key()
        self._tlog: TlogWriter | None = None
        self._link = self._open_link()  # first: a link that cannot open leaves no files behind
        self._tlog = TlogWriter(tlog) if tlog else None
        self._link.tlog = self._tlog
        self._would_tlog = TlogWriter(would_send_tlog) if would_send_tlog else None
        self._dry_mav = self._link.mod.MAVLink(_Sink(), srcSystem=profile.source_system, srcComponent=profile.source_component)
        self._state = LinkState.CONNECTING
        self._events: list[tuple[float, str, dict[str, Any]]] = []
        self._imu_log: list[tuple[float, np.ndarray, np.ndarray]] = []
        self._setpoints_sent = self._would_send = self._held = self._clipped = 0
        self._tx_stream: Counter[str] = Counter()
        self._latency: deque[float] = deque(maxlen=10000)  # the last 100 s at 100 Hz
        self._rtt: deque[float] = deque(maxlen=20)
        self._rates = _Rates()
        self._last_failsafe: Failsafe | None = None
        self._last_error = ""
        self._statustext = ""
        self._kills = KillRepeat(KILL_REPEAT)
        self._on_trigger: Any = None
        self._stop = threading.Event()
        self._reset_session()
        self.world = world
        if world is not None:
            world.attach(self)
        self._thread = threading.Thread(target=self._io_loop, name="mavlink-io", daemon=True)
        self._thread.start()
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
    def _peer_rule(self) -> PeerRule:
        """The vehicle: the profile's ids (target_component 0: any), at the profile's ``peer``
        or at the first autopilot HEARTBEAT's address."""
        p = self.profile
        return PeerRule(p.peer_addr(), p.target_system, p.target_component or None, heartbeat="vehicle")

    def _open_link(self, local_port: int = 0) -> MavLink:
        p = self.profile
        return MavLink(
            p.url,
            baud=p.baud,
            source_system=p.source_system,
            source_component=p.source_component,
            dialect=p.dialect,
            signing_key=self._key,
            signing_link_id=p.signing.link_id if p.signing else 1,
            allow_unsigned=p.signing.allow_unsigned if p.signing else (),
            tlog=self._tlog,
            peer=self._peer_rule(),
            local_port=local_port,
            clock=self._clock,
        )

    def _reopen(self, port: int) -> MavLink:
        """A new link, from the same UDP ``port`` when there is one: a vehicle locked to this
        console keeps answering it. The old socket's port is free once the I/O thread's wait on
        it returns (a few ms); after 0.5 s without it, any port."""
        deadline = self._clock.monotonic() + 0.5
        while port:
            try:
                return self._open_link(port)
            except LinkError:
                if self._clock.monotonic() > deadline:
                    break
                self._clock.sleep(0.01)
        return self._open_link()

    def _reset_session(self) -> None:
        """Forget everything learnt from the vehicle (new link or reconnect)."""
        self._dec = StateDecoder(self.profile, self._mono)
        self._rejected: Counter[str] = Counter()
        self._last_hb_t: float | None = None
        self._hb: Any = None
        self._landed_state = 0
        self._acks: dict[int, tuple[int, float]] = {}
        self._named: dict[str, tuple[float, float]] = {}
        self._stream_tries: Counter[int] = Counter()
        self._next_stream_req = 0.0
        self._seen_seq = 0
        self._est_trigger_t: float | None = None
        self._arming: ArmingSequence | None = None
        self._stream_since: float | None = None
        self._last_sent_t: float | None = None
        self._next_hb = 0.0
        self._next_ts = 0.0
        self._ts_pending: dict[int, float] = {}
        self._connected_at: float | None = None
        self._peer_seen: Any = None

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
            self._on_trigger = fn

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
            state = self._state
            if state in (LinkState.FAILSAFE, LinkState.KILLED, LinkState.CLOSED):
                self._held += 1
                return
            lim = limit_command(cmd, self.profile.safety)
            if lim is None:
                self._held += 1
                self._event("held", reason="non-finite command")
                return
            if lim.clipped:
                self._clipped += 1
            age = self._state_age(now)
            if age is None or age > self.profile.safety.stale_after:
                self._held += 1
                return
            p = self._dec.position()
            if p is not None and not self.profile.safety.geofence.contains(p):
                self._failsafe("geofence", f"left the geofence at ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) m")
                return
            msg = self._attitude_target(lim, self._dec.yaw())
            live = not self._dry_run and state in (LinkState.ARMING, LinkState.ARMED)
            trig = self._est_trigger_t
        if live:
            self._send(msg)
        elif self._would_tlog is not None:
            self._would_tlog.write(msg.pack(self._dry_mav))
            self._dry_mav.seq = (self._dry_mav.seq + 1) % 256
        done = self._clock.monotonic()
        with self._lock:
            if live:
                self._setpoints_sent += 1
                if self._last_sent_t is None or now - self._last_sent_t > STREAM_GAP:
                    self._stream_since = now
                self._last_sent_t = now
            else:
                self._would_send += 1
                self._tx_stream["would_send"] += 1
            if trig is not None:
                self._latency.append((done - trig) * 1e3)

    def _attitude_target(self, lim: Any, yaw: float) -> Any:
        """SET_ATTITUDE_TARGET: attitude q (NED/FRD) of roll*, pitch* at the current heading,
        body yaw rate (FRD z is down: the FLU rate changes sign), thrust 0..1."""
        q = quat_enu_flu_to_ned_frd(euler_to_quat(lim.roll, lim.pitch, yaw))
        p = self.profile
        t_ms = int(self.time * 1000) & 0xFFFFFFFF
        return self._link.mod.MAVLink_set_attitude_target_message(
            t_ms,
            p.target_system,
            p.target_component,
            ATTITUDE_TARGET_IGNORE_ROLL_PITCH_RATE,
            [float(x) for x in q],
            0.0,
            0.0,
            -lim.yaw_rate,
            lim.thrust / 100.0,
        )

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
        self._stop.set()
        with self._cond:
            self._cond.notify_all()
        self._thread.join(timeout=2.0)
        with self._lock:
            self._state = LinkState.CLOSED
        self._link.close()
        for t in (self._tlog, self._would_tlog):
            if t is not None:
                t.close()

    # ---- user actions ------------------------------------------------------------------------
    @property
    def dry_run(self) -> bool:
        return self._dry_run

    @property
    def state(self) -> LinkState:
        return self._state

    def set_dry_run(self, on: bool) -> None:
        """Dry run on (nothing is ever sent or armed) or off (set points may leave after arm()).
        Refused while armed: land and disarm first (or kill)."""
        with self._lock:
            if on and self._state == LinkState.ARMED:
                raise ArmingRefused("cannot switch to dry run while armed: land and disarm first, or kill")
            if on and self._state == LinkState.ARMING:
                self._state = LinkState.CONNECTED
                self._arming = None
                self._event("arm_aborted", reason="dry run switched on")
            self._dry_run = bool(on)
            self._event("dry_run", on=bool(on))

    def arm(self, confirm: bool = False) -> None:
        """Start the arming sequence: stream set points (PX4's proof of life, ``offboard_warmup``
        s), switch to OFFBOARD, then arm. Returns at once; watch ``status().state`` (ARMED) or
        ``last_error``. Needs ``confirm=True`` (the UI's confirmation), dry run off, a live link
        with fresh state, the vehicle disarmed and inside the geofence."""
        with self._lock:
            if not confirm:
                raise ArmingRefused("arming needs an explicit confirmation (arm(confirm=True))")
            if self._dry_run:
                raise ArmingRefused("dry run is on: nothing is armed in dry run (set_dry_run(False) first)")
            if self._state in (LinkState.FAILSAFE, LinkState.KILLED):
                raise ArmingRefused(f"console is in {self._state.value}: reconnect() first")
            if self._state == LinkState.CONNECTING or self._hb is None:
                raise ArmingRefused("no vehicle on the link yet")
            if self._state in (LinkState.ARMING, LinkState.ARMED):
                return
            now = self._clock.monotonic()
            age = self._state_age(now)
            if age is None or age > self.profile.safety.link_timeout:
                raise ArmingRefused("no fresh vehicle state: check the telemetry streams")
            if self._hb.base_mode & px4.FLAG_SAFETY_ARMED:
                raise ArmingRefused("the vehicle is already armed by someone else")
            if self.profile.zero_origin:
                self._dec.zero_origin()  # world origin at the take-off point
            p = self._dec.position()
            p = np.zeros(3) if p is None else p
            if not self.profile.safety.geofence.contains(p):
                raise ArmingRefused("the vehicle is outside the geofence")
            self._arming = ArmingSequence(now, self.profile.offboard_warmup, self.profile.arm_timeout)
            self._state = LinkState.ARMING
            self._last_error = ""
            self._event("arming", origin=self._dec.origin.tolist())

    def disarm(self) -> None:
        """Ask the vehicle to disarm (PX4 refuses in flight: use kill to cut the motors). Set
        points keep streaming until the vehicle reports disarmed."""
        with self._lock:
            if self._state == LinkState.ARMING:
                self._state = LinkState.CONNECTED
                self._arming = None
            self._event("disarm")
        self._command_long(MAV_CMD_ARM_DISARM, 0.0, 0.0)

    def kill(self) -> None:
        """Cut the motors now: force-disarm (ARM_DISARM param2 = 21196), repeated, and stop
        streaming. Works in every state, dry run included (a disarm cannot move a vehicle)."""
        with self._lock:
            self._kills.start(self._clock.monotonic())
            prev = self._state
            self._state = LinkState.KILLED
            self._arming = None
            self._last_failsafe = Failsafe(self.time, "kill", "kill by the user")
            self._event("kill", previous=prev.value)
        self._send_kill()

    def failsafe(self, kind: str, reason: str) -> None:
        """Stop streaming now as a failsafe of ``kind`` (the console's supervisor: its control loop
        stopped or failed): armed, the vehicle is asked to land. Any thread; reconnect() resumes."""
        with self._lock:
            self._failsafe(kind, reason)

    def _send_kill(self) -> None:
        self._command_long(MAV_CMD_ARM_DISARM, 0.0, float(px4.FORCE_DISARM_MAGIC))
        self._kills.sent_one()

    def reconnect(self) -> None:
        """Leave failsafe/killed: reopen the link and start over (CONNECTING, then CONNECTED
        once the vehicle's HEARTBEAT is back). Nothing streams until the next arm()."""
        with self._lock:
            old = self._link
            port = old.local_port if old.url.kind == "udpout" else 0
            old.close()
            self._link = self._reopen(port)
            self._reset_session()
            self._state = LinkState.CONNECTING
            self._kills.stop()
            self._event("reconnect")

    def push(self, force: tuple[float, float, float], duration: float) -> None:
        """An external push (N, world ENU) for ``duration`` s: applied to the HIL world, or sent
        to the test vehicle as its MAV_CMD_USER_1 hook (profile ``test_hooks: true`` only)."""
        if self.world is not None:
            self.world.push(force, duration)
            return
        if not self.profile.test_hooks:
            raise ValueError("push needs a HIL world or the test vehicle's hook (profile test_hooks: true)")
        f = ned_to_enu(force)  # the map is its own inverse: ENU -> NED
        self._command_long(px4.CMD_TEST_PUSH, float(f[0]), float(f[1]), float(f[2]), float(duration))

    def vehicle_stats(self, timeout: float = 2.0) -> dict[str, float]:
        """Ask the test vehicle for its counters (MAV_CMD_USER_2 -> NAMED_VALUE_INT) and return
        the values that arrived after the request (empty if none within ``timeout`` s)."""
        t_req = self._clock.monotonic()
        self._command_long(px4.CMD_TEST_STATS)
        deadline = t_req + timeout
        while self._clock.monotonic() < deadline:
            self._clock.sleep(0.05)
            with self._lock:
                fresh = {k: v for k, (v, t) in self._named.items() if t >= t_req}
            if fresh and "hil_gap" in fresh:  # the last value the vehicle sends
                return fresh
        with self._lock:
            return {k: v for k, (v, t) in self._named.items() if t >= t_req}

    def named_values(self) -> dict[str, float]:
        """The latest NAMED_VALUE_INT / NAMED_VALUE_FLOAT per name from the vehicle."""
        with self._lock:
            return {k: v for k, (v, _) in self._named.items()}

    def set_mode(self, name: str) -> None:
        """Ask for a PX4 mode by name (AUTO.LAND, AUTO.LOITER, ...). OFFBOARD only via arm()."""
        if name == "OFFBOARD":
            raise ValueError("offboard is entered by arm(confirm=True), after the set-point stream")
        main, sub = px4.MODES[name]
        self._command_long(MAV_CMD_DO_SET_MODE, float(px4.FLAG_CUSTOM_MODE_ENABLED), float(main), float(sub))

    def _command_long(self, command: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        pr = self.profile
        self._send(self._link.mod.MAVLink_command_long_message(pr.target_system, pr.target_component, command, 0, *p))

    # ---- status ------------------------------------------------------------------------------
    def status(self) -> LinkStatus:
        now = self._clock.monotonic()
        with self._lock:
            lat = np.fromiter(self._latency, float, len(self._latency))
        # percentiles outside the lock: the I/O thread must never wait for a UI poll
        lat_ms = (
            {"median": float(np.median(lat)), "p99": float(np.percentile(lat, 99)), "max": float(lat.max()), "n": int(lat.size)}
            if lat.size
            else {}
        )
        with self._lock:
            hb = self._hb
            rejected = dict(self._rejected + self._dec.rejected)
            for reason, n in self._link.rx_bad.items():
                rejected[f"bad:{reason}"] = n
            if self._link.rx_unknown:
                rejected["unknown_id"] = self._link.rx_unknown
            link = self._link
            stranger = link.lock.last_stranger
            age = self._state_age(now)
            sp_rate = self._rates.rates_out.get("SET_ATTITUDE_TARGET", 0.0) or self._rates.rates_out.get("would_send", 0.0)
            return LinkStatus(
                state=self._state,
                dry_run=self._dry_run,
                url=str(self._link.url),
                link_ok=self._link_ok(now),
                vehicle_seen=hb is not None,
                vehicle_armed=bool(hb is not None and hb.base_mode & px4.FLAG_SAFETY_ARMED),
                vehicle_mode=px4.mode_name(hb.base_mode, hb.custom_mode) if hb is not None else "",
                base_mode=hb.base_mode if hb is not None else 0,
                custom_mode=hb.custom_mode if hb is not None else 0,
                system_status=hb.system_status if hb is not None else 0,
                landed_state=MAV_LANDED_STATE.get(self._landed_state, str(self._landed_state)),
                arm_step=self._arming.step if self._arming is not None else "",
                rates_in=dict(self._rates.rates_in),
                rates_out=dict(self._rates.rates_out),
                setpoint_rate=sp_rate,
                setpoints_sent=self._setpoints_sent,
                would_send=self._would_send,
                held=self._held,
                clipped=self._clipped,
                rtt_ms=float(np.median(self._rtt)) if self._rtt else None,
                latency_ms=lat_ms,
                dropped=link.seq_gaps,
                peer=str(link.peer) if link.peer is not None else "",
                strangers=link.strangers,
                last_stranger=f"{stranger[0]}:{stranger[1]}" if stranger else "",
                clock_jumps=self._dec.clock_jumps,
                rejected=rejected,
                state_age=age,
                last_failsafe=self._last_failsafe,
                last_error=self._last_error,
                signing=self._key is not None,
                signing_note="" if self._key is not None else UNSIGNED_NOTE,
                statustext=self._statustext,
                time=self.time,
            )

    def drain_events(self) -> list[tuple[float, str, dict[str, Any]]]:
        """(t s, kind, params) of state changes since the last call (for the recording)."""
        with self._lock:
            out, self._events = self._events, []
        return out

    def drain_imu(self) -> list[tuple[float, np.ndarray, np.ndarray]]:
        """Accepted IMU samples (t s, specific force m/s^2 body FLU, gyro rad/s FLU) since the last call."""
        with self._lock:
            out, self._dec.imu_log = self._dec.imu_log, []
        return out

    def flush_logs(self) -> None:
        """Flush the tlogs to disk (they are complete on close anyway)."""
        for t in (self._tlog, self._would_tlog):
            if t is not None:
                t.flush()

    def reset_latency(self) -> None:
        """Forget latency samples (benchmarks measure a steady phase only)."""
        with self._lock:
            self._latency.clear()

    def wait_until(self, pred: Any, timeout: float) -> bool:
        """Poll ``pred(status)`` every 20 ms for up to ``timeout`` s (tests, CLI)."""
        deadline = self._clock.monotonic() + timeout
        while self._clock.monotonic() < deadline:
            if pred(self.status()):
                return True
            self._clock.sleep(0.02)
        return bool(pred(self.status()))

    # ---- internals (caller holds the lock unless noted) ---------------------------------------
    def _event(self, name: str, /, **params: Any) -> None:
        self._events.append((self.time, name, params))

    def _state_age(self, now: float) -> float | None:
        last = self._dec.last_state_t
        return None if last is None else now - last

    def _link_ok(self, now: float) -> bool:
        s = self.profile.safety
        age = self._state_age(now)
        hb_ok = self._last_hb_t is not None and now - self._last_hb_t <= s.heartbeat_timeout
        return hb_ok and age is not None and age <= s.link_timeout

    def _failsafe(self, kind: str, reason: str) -> None:
        if self._state in (LinkState.FAILSAFE, LinkState.KILLED, LinkState.CLOSED):
            return
        was_armed = self._state in (LinkState.ARMING, LinkState.ARMED)
        self._state = LinkState.FAILSAFE
        self._arming = None
        self._last_failsafe = Failsafe(self.time, kind, reason)
        self._event("failsafe", kind=kind, reason=reason)
        if was_armed and not self._dry_run and kind != "vehicle_mode":
            # streaming has stopped; the vehicle's own offboard-loss failsafe follows within
            # COM_OF_LOSS_T. Asking for LAND now is quicker, and harmless if the link is dead.
            main, sub = px4.MODES["AUTO.LAND"]
            threading.Thread(
                target=self._command_long,
                args=(MAV_CMD_DO_SET_MODE, float(px4.FLAG_CUSTOM_MODE_ENABLED), float(main), float(sub)),
                daemon=True,
            ).start()

    # ---- the I/O thread ----------------------------------------------------------------------
    def _io_loop(self) -> None:
        while not self._stop.is_set():
            link = self._link
            try:
                rx = link.poll(0.004)
            except (LinkError, OSError) as exc:
                with self._lock:
                    if self._state not in (LinkState.CONNECTING,):
                        self._failsafe("link_loss", f"link error: {exc}")
                self._clock.sleep(0.05)
                rx = []
            if rx:
                with self._cond:
                    seq0 = self._dec.seq
                    for r in rx:
                        try:
                            self._handle(r)
                        except Exception as exc:  # noqa: BLE001 - one odd message must not stop the link thread
                            self._rejected["handler_error"] += 1
                            self._last_error = f"{r.msg.get_type()} not understood: {exc!r}"[:200]
                    self._cond.notify_all()
                    cb = self._on_trigger if self._dec.seq != seq0 else None
                if cb is not None:
                    try:
                        cb()
                    except Exception as exc:  # noqa: BLE001 - a broken callback must not kill the link thread
                        with self._lock:
                            self._on_trigger = None
                            self._last_error = f"trigger callback failed: {exc!r}"
            try:
                self._periodic(self._clock.monotonic())
            except (LinkError, OSError):
                pass

    def _from_vehicle(self, m: Any) -> bool:
        p = self.profile
        return m.get_srcSystem() == p.target_system and (p.target_component == 0 or m.get_srcComponent() == p.target_component)

    def _handle(self, r: Received) -> None:
        m, kind = r.msg, r.msg.get_type()
        if kind == "HIL_ACTUATOR_CONTROLS":
            if self.world is not None:
                self.world.on_actuators(m, r.t)
            return
        if kind == "TIMESYNC":
            self._on_timesync(m, r.t)
            return
        if not self._from_vehicle(m):
            self._rejected["other_system"] += 1
            return
        if kind == "HEARTBEAT":
            self._on_heartbeat(m, r.t)
        elif kind in STATE_KINDS:
            self._dec.feed(kind, m, r.t)
        elif kind == "COMMAND_ACK":
            self._acks[m.command] = (m.result, r.t)
        elif kind == "EXTENDED_SYS_STATE":
            self._landed_state = m.landed_state
        elif kind in ("NAMED_VALUE_INT", "NAMED_VALUE_FLOAT"):
            name = m.name if isinstance(m.name, str) else m.name.decode(errors="replace")
            self._named[name] = (m.value, r.t)
        elif kind == "STATUSTEXT":
            self._statustext = m.text if isinstance(m.text, str) else m.text.decode(errors="replace")
            self._event("statustext", severity=m.severity, text=self._statustext)

    def _on_heartbeat(self, m: Any, t: float) -> None:
        if m.autopilot == MAV_AUTOPILOT_INVALID and self.profile.target_component == 0:
            return  # another GCS or companion on the same system id
        prev = self._hb
        self._hb = m
        self._last_hb_t = t
        if self._state == LinkState.CONNECTING:
            self._state = LinkState.CONNECTED
            self._connected_at = t
            self._event("connected", mode=px4.mode_name(m.base_mode, m.custom_mode))
        if prev is None or (prev.base_mode, prev.custom_mode) != (m.base_mode, m.custom_mode):
            self._event(
                "vehicle_mode", mode=px4.mode_name(m.base_mode, m.custom_mode), armed=bool(m.base_mode & px4.FLAG_SAFETY_ARMED)
            )

    def _on_timesync(self, m: Any, t: float) -> None:
        now_ns = int(t * 1e9)
        if m.tc1 == 0:  # a request: answer as the MAVLink timesync protocol says
            self._send(self._link.mod.MAVLink_timesync_message(now_ns, m.ts1))
        elif m.ts1 in self._ts_pending:
            sent = self._ts_pending.pop(m.ts1)
            self._rtt.append((t - sent) * 1e3)

    def _periodic(self, now: float) -> None:
        prof = self.profile
        mod = self._link.mod
        if now >= self._next_hb:
            self._next_hb = now + 1.0 / prof.rates.heartbeat
            self._send(
                mod.MAVLink_heartbeat_message(MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, 0, 0, MAV_STATE_ACTIVE, 3)
            )
        with self._lock:
            state = self._state
            peer = self._link.peer
            if peer is not None and peer != self._peer_seen:
                self._peer_seen = peer
                self._event("peer", peer=str(peer))
            if self._kills.due(now):
                self._send_kill()
            if state in (LinkState.CONNECTING, LinkState.CLOSED):
                self._update_rates(now)
                return
            if prof.rates.timesync > 0 and now >= self._next_ts:
                self._next_ts = now + 1.0 / prof.rates.timesync
                ts1 = int(now * 1e9)
                self._ts_pending = {k: v for k, v in self._ts_pending.items() if now - v < 5.0}
                self._ts_pending[ts1] = now
                self._send(mod.MAVLink_timesync_message(0, ts1))
            self._request_streams(now)
            if state not in (LinkState.FAILSAFE, LinkState.KILLED):
                self._check_link(now)
            if self._state == LinkState.ARMING:
                self._arming_step(now)
            elif self._state == LinkState.ARMED:
                self._watch_armed()
            self._update_rates(now)

    def _request_streams(self, now: float) -> None:
        if now < self._next_stream_req:
            return
        self._next_stream_req = now + 0.5
        mod = self._link.mod
        pr = self.profile
        for name, hz in pr.rates.streams.items():
            msg_id = getattr(mod, f"MAVLINK_MSG_ID_{name}", None)
            if msg_id is None or self._stream_tries[msg_id] >= 3:
                continue
            self._stream_tries[msg_id] += 1
            interval = -1.0 if hz <= 0 else 1e6 / hz  # -1 disables the stream
            self._send(
                mod.MAVLink_command_long_message(
                    pr.target_system, pr.target_component, MAV_CMD_SET_MESSAGE_INTERVAL, 0, float(msg_id), interval, 0, 0, 0, 0, 0
                )
            )

    def _check_link(self, now: float) -> None:
        s = self.profile.safety
        if self._last_hb_t is not None and now - self._last_hb_t > s.heartbeat_timeout:
            self._failsafe("link_loss", f"no HEARTBEAT for {now - self._last_hb_t:.2f} s (limit {s.heartbeat_timeout:g} s)")
            return
        if self._dec.last_state_t is not None:
            age = now - self._dec.last_state_t
            if age > s.link_timeout:
                self._failsafe("link_loss", f"no vehicle state for {age:.2f} s (limit {s.link_timeout:g} s)")
        elif self._connected_at is not None and now - self._connected_at > max(3.0, 4 * s.link_timeout):
            # heartbeats but never any state: not flyable; say so instead of waiting forever
            self._failsafe("stale_state", "the vehicle sends HEARTBEATs but no state (check the streams)")

    def _ack_after(self, command: int, since: float) -> int | None:
        a = self._acks.get(command)
        return a[0] if a is not None and a[1] >= since else None

    def _arming_fail(self, reason: str) -> None:
        self._state = LinkState.CONNECTED
        self._arming = None
        text = f"{reason}" + (f" (vehicle: {self._statustext})" if self._statustext else "")
        self._last_error = text
        self._event("arm_failed", reason=text)

    def _arming_step(self, now: float) -> None:
        """One step of the arming sequence (:mod:`.arming`): what it asks for is done here."""
        hb = self._hb
        streaming = self._last_sent_t is not None and now - self._last_sent_t < STREAM_GAP and self._stream_since is not None
        seen = Seen(
            streaming_since=self._stream_since if streaming else None,
            mode=px4.mode_name(hb.base_mode, hb.custom_mode) if hb is not None else "",
            armed=bool(hb is not None and hb.base_mode & px4.FLAG_SAFETY_ARMED),
            ack=self._ack_after,
        )
        step = self._arming.update(now, seen)
        if step.failed:
            self._arming_fail(step.failed)
        elif step.armed:
            self._state = LinkState.ARMED
            self._arming = None
            self._event("armed")
        elif step.request == MAV_CMD_DO_SET_MODE:
            main, sub = px4.MODES["OFFBOARD"]
            self._command_long(MAV_CMD_DO_SET_MODE, float(px4.FLAG_CUSTOM_MODE_ENABLED), float(main), float(sub))
        elif step.request == MAV_CMD_ARM_DISARM:
            self._command_long(MAV_CMD_ARM_DISARM, 1.0, 0.0)

    def _watch_armed(self) -> None:
        hb = self._hb
        mode = px4.mode_name(hb.base_mode, hb.custom_mode)
        if not hb.base_mode & px4.FLAG_SAFETY_ARMED:
            if self._dec.land.landed:
                self._state = LinkState.CONNECTED
                self._event("disarmed", reason="vehicle disarmed on the ground")
            else:
                self._failsafe("vehicle_disarmed", "the vehicle disarmed in flight")
        elif mode != "OFFBOARD":
            self._failsafe("vehicle_mode", f"the vehicle left offboard (now {mode})")

    def _update_rates(self, now: float) -> None:
        r = self._rates
        dt = now - r.last_t
        if dt < 1.0:
            return
        link = self._link
        rx, tx = Counter(link.rx_types), Counter(link.tx_types) + self._tx_stream
        r.rates_in = {k: (v - r.last_in.get(k, 0)) / dt for k, v in rx.items() if v - r.last_in.get(k, 0) > 0}
        r.rates_out = {k: (v - r.last_out.get(k, 0)) / dt for k, v in tx.items() if v - r.last_out.get(k, 0) > 0}
        r.last_in, r.last_out, r.last_t = rx, tx, now


class _Sink:
    """A file-like nothing: the dry-run codec packs frames that never go out."""

    def write(self, buf: bytes) -> None:  # noqa: D401 - file protocol
        pass


def yaw_of(msg_q: Any) -> float:
    """Heading (rad, ENU) of a MAVLink NED/FRD quaternion (helper for tests and tools)."""
    return quat_to_euler(quat_ned_frd_to_enu_flu(msg_q))[2]

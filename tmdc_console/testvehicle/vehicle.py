"""A PX4-style flight controller on a MAVLink link, for tests that need no hardware.

``python -m tmdc_console.testvehicle --link URL [--mode sim|hil]`` (or ``tmdc-console hil
vehicle``). No PX4 or ArduPilot SITL runs here, so this follows the MAVLink message definitions
(common.xml) and PX4's own rules (its commander and navigator source, its parameter reference);
what was checked against what, and what still differs from PX4, is in the README's HIL section.

Modes:

- ``sim``: its attitude loop (the emulated flight controller of
  :class:`~tmdc_console.plants.pybullet_plant.PyBulletPlant`) flies its own PyBullet vehicle,
  paced to the wall clock (x1). Telemetry comes from that vehicle (onboard EKF position,
  attitude, an IMU made from the truth with noise).
- ``hil``: no physics; its attitude loop runs on the HIL_SENSOR / HIL_STATE_QUATERNION the
  console's world sends and answers every HIL_SENSOR with HIL_ACTUATOR_CONTROLS (lockstep flag
  set, ``time_usec`` echoed), as PX4 SITL/HIL does.

What a PX4 user's MAVSDK or pymavlink script meets (the rules are PX4's, from its commander
and navigator; :mod:`.commander`, :mod:`.navigator`, :mod:`.params`):

- HEARTBEAT 1 Hz (boots in AUTO.LOITER = Hold; system status STANDBY / ACTIVE armed / CRITICAL
  in a failsafe); a COMMAND_ACK for every COMMAND_LONG and COMMAND_INT, to its sender, with the
  reason of a refusal as a STATUSTEXT; parameters a command leaves unset (NaN) are ignored the
  way PX4 ignores them;
- arming (400; param1 exactly 0 or 1, param2 = 21196 forces a disarm in the air), modes (176),
  AUTO.TAKEOFF (22, MIS_TAKEOFF_ALT), AUTO.LAND (21), AUTO.RTL (20 or the mode), Hold and
  DO_REPOSITION (192) flown by its own position controller; DO_SET_HOME (179), flight
  termination (185); PX4's offboard rule (a set point younger than COM_OF_LOSS_T) and its
  offboard-loss failsafe (COM_OBL_RC_ACT; ours defaults to Land); auto-disarm
  (COM_DISARM_PRFLT, COM_DISARM_LAND);
- offboard SET_ATTITUDE_TARGET (attitude + thrust) and SET_POSITION_TARGET_LOCAL_NED
  (position or velocity); non-finite set points are dropped, not flown;
- the parameter protocol (PARAM_REQUEST_LIST / _READ / PARAM_SET) for the parameters it models;
- streams (ATTITUDE, LOCAL_POSITION_NED, GLOBAL_POSITION_INT, GPS_RAW_INT, HIGHRES_IMU,
  EXTENDED_SYS_STATE, SYS_STATUS with health and pre-arm bits, BATTERY_STATUS, HOME_POSITION;
  ODOMETRY, SCALED_IMU, ATTITUDE_QUATERNION on request) with MAV_CMD_SET_MESSAGE_INTERVAL (511),
  MAV_CMD_REQUEST_MESSAGE (512) and AUTOPILOT_VERSION (520); TIMESYNC answers; optional signing;
- its world is PX4 SITL's: the ground and nothing else (no ceiling, no walls); a hard touchdown
  is reported once per contact ("crash: ..."), as a test aid.

No message kills the process: a handler that fails is logged and counted (``hdl_err``).

It obeys one GCS only (:mod:`tmdc_console.hil.peer`): on ``udpin`` the first that heartbeats (a GCS or
companion HEARTBEAT, not an autopilot's), or the one ``--gcs HOST:PORT`` names; ``--gcs-system``
narrows it to one system id (behind a router every system shares the router's address). Frames
from anyone else are dropped unread and counted (``strangers``), and it never sends them
anything. A learnt GCS that has been silent for ``--gcs-timeout`` s while the vehicle is
disarmed may be replaced by the next GCS that heartbeats (a console restarted on another port);
armed, never.

Test hooks (not PX4): MAV_CMD_USER_1 (31010) pushes the simulated vehicle with param1..3 (N,
world NED) for param4 s; MAV_CMD_USER_2 (31011) answers with NAMED_VALUE_INT counters
(``sp_rx``, ``cmd_rx``, ``badsig``, ``bad_data``, ``strangers``, ``arm_cnt``, ``armed``,
``hil_rx``, ``hil_gap``); ``--garbage-hz`` writes random bytes onto the link between frames.
"""

from __future__ import annotations

import argparse
import json
import math
import time
import traceback
from typing import Any

import numpy as np

from ..core.frames import euler_to_matrix, euler_to_quat, quat_to_euler, wrap_angle
from ..hil import px4
from ..hil.frames import (
    enu_to_ned,
    euler_enu_to_ned,
    flu_to_frd,
    geodetic_to_ned,
    mag_frd,
    ned_to_enu,
    pressure_hpa,
    quat_enu_flu_to_ned_frd,
    quat_ned_frd_to_enu_flu,
)
from ..hil.link import MavLink
from ..hil.peer import PeerRule
from ..hil.profile import load_key
from ..vehicle import load_vehicle
from . import messages as msgs
from .backends import HilBackend, SimBackend
from .commander import LOSS_PARAM, RES_ACCEPTED, RES_DENIED, RES_TEMP_REJECTED, RES_UNSUPPORTED, Commander, Result
from .messages import Battery
from .navigator import Navigator, Target
from .params import Params, param_name
from .params import encode as param_encode

MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4 = 2, 12
MAV_STATE_STANDBY, MAV_STATE_ACTIVE, MAV_STATE_CRITICAL = 3, 4, 5
LANDED_ON_GROUND, LANDED_IN_AIR, LANDED_TAKEOFF, LANDED_LANDING = 1, 2, 3, 4
CMD_RTL, CMD_LAND, CMD_TAKEOFF, CMD_SET_MODE, CMD_SET_HOME = 20, 21, 22, 176, 179
CMD_TERMINATE, CMD_REPOSITION, CMD_ARM = 185, 192, 400
CMD_SET_INTERVAL, CMD_REQUEST_MESSAGE, CMD_REQUEST_CAPABILITIES = 511, 512, 520
INT32_MAX = 2**31 - 1
HOME = (47.397742, 8.545594, 488.0)  # the local origin, PX4 SITL's default home (Zurich)

#: default stream rates (Hz), like PX4's "onboard" MAVLink mode; 0 = off until requested
DEFAULT_STREAMS = {
    "HEARTBEAT": 1.0,
    "ATTITUDE": 50.0,
    "LOCAL_POSITION_NED": 30.0,
    "GLOBAL_POSITION_INT": 10.0,
    "GPS_RAW_INT": 5.0,
    "HIGHRES_IMU": 50.0,
    "EXTENDED_SYS_STATE": 5.0,
    "SYS_STATUS": 1.0,
    "BATTERY_STATUS": 1.0,
    "HOME_POSITION": 0.5,
    "ATTITUDE_QUATERNION": 0.0,
    "ODOMETRY": 0.0,
    "SCALED_IMU": 0.0,
}
#: messages sent only when asked for (MAV_CMD_REQUEST_MESSAGE)
ONE_SHOT = ("AUTOPILOT_VERSION",)


def _geo_ok(lat: float | None, lon: float | None, alt: float | None = 0.0) -> bool:
    """A position a command may fly to: a real latitude / longitude, an altitude within +-100 km."""
    return lat is not None and lon is not None and abs(lat) <= 90.0 and abs(lon) <= 180.0 and alt is not None and abs(alt) < 1e5


def _num(x: float) -> float | None:
    """A command parameter, or None when it is unset (NaN) or not a number (inf)."""
    return float(x) if isinstance(x, int | float) and math.isfinite(x) else None


class TestVehicle:
    """The MAVLink side: telemetry, commands, parameters, set points, HIL, hooks."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.spec = load_vehicle(args.vehicle)
        key = load_key(args.signing_key) if args.signing_key else None
        gcs = PeerRule(args.gcs, args.gcs_system, None, heartbeat="gcs")
        self.link = MavLink(
            args.link,
            baud=args.baud,
            source_system=args.sysid,
            source_component=1,
            signing_key=key,
            signing_link_id=0,
            peer=gcs,
        )
        self.mod = self.link.mod
        self.backend: SimBackend | HilBackend = HilBackend(self.spec) if args.mode == "hil" else SimBackend(self.spec, args.seed)
        self.params = Params(self.spec.hover_thrust_pct / 100.0, hil=args.mode == "hil", loss_action=LOSS_PARAM[args.loss_action])
        self.params.find("COM_OF_LOSS_T").value = float(args.offboard_timeout)
        self.cmdr = Commander(self.params)
        self.nav = Navigator(self.params)
        self.battery = Battery(self.spec.rotors.radius)
        self.home_set = False
        self.offboard_target: Target | None = None  #: a position/velocity offboard set point (else attitude)
        self.t0 = time.monotonic()
        self.streams = {k: v for k, v in DEFAULT_STREAMS.items()}
        self.next_t = {k: 0.0 for k in self.streams}
        self.counters = {"sp_rx": 0, "cmd_rx": 0, "crashes": 0, "sp_bad": 0, "hdl_err": 0, "loop_err": 0}
        self.rng = np.random.default_rng(args.seed + 303)
        self.next_garbage = 0.0
        self._prev_mode = (self.cmdr.mode, self.cmdr.armed)
        self._last_tick: float | None = None
        self._warned: set[str] = set()
        self._text_t: dict[str, float] = {}
        self.running = True

    def log(self, **kv: Any) -> None:
        print(json.dumps({"t": round(time.monotonic() - self.t0, 3), **kv}), flush=True)

    def boot_ms(self, now: float) -> int:
        return int((now - self.t0) * 1000) & 0xFFFFFFFF

    def boot_us(self, now: float) -> int:
        return int((now - self.t0) * 1e6)

    # ---- main loop -----------------------------------------------------------------------------
    def run(self) -> None:
        self.log(event="start", link=str(self.link.url), mode=self.args.mode, signing=self.link.signing)
        if not self.link.signing:
            self.log(event="warning", text="unsigned link: sign it (--signing-key, the same key in the console's profile)")
        try:
            peer = self.link.peer
            while self.running:
                for r in self.link.poll(0.002):
                    self.handle(r.msg, r.t)
                if self.link.peer is not peer:
                    peer = self.link.peer
                    self.log(event="gcs", peer=str(peer) if peer is not None else None)
                now = time.monotonic()
                try:
                    self.backend.step(now)
                    self.control(now)
                    self.telemetry(now)
                except Exception as exc:  # noqa: BLE001 - the vehicle never dies: log, count, go on
                    self.counters["loop_err"] += 1
                    if self.counters["loop_err"] <= 20:
                        where = traceback.extract_tb(exc.__traceback__)[-3:]
                        self.log(event="loop_error", error=repr(exc)[:200], where=[f"{f.name}:{f.lineno}" for f in where])
                if self.args.garbage_hz > 0 and now >= self.next_garbage:
                    self.next_garbage = now + 1.0 / self.args.garbage_hz
                    self.link.send_raw(self.rng.integers(0, 256, int(self.rng.integers(2, 64)), dtype=np.uint8).tobytes())
        finally:
            self.log(event="stop")
            self.link.close()
            self.backend.close()

    def control(self, now: float) -> None:
        c, nav = self.cmdr, self.nav
        self.link.lock.relock_after = None if c.armed else self.args.gcs_timeout  # armed: its GCS only
        st = self.backend.state()
        c.update_land(now, st.p if st else None, st.v if st else None)
        was_armed = c.armed
        c.tick(now)
        dt = 0.0 if self._last_tick is None else min(now - self._last_tick, 0.05)
        self._last_tick = now
        if st is not None and not self.home_set:
            nav.home, self.home_set = st.p.copy(), True  # home where it booted, until the first arming
        if nav.done == "takeoff":
            c.set_mode(now, "AUTO.LOITER")  # PX4: a finished take-off becomes Hold
        if c.mode_changed and st is not None:
            c.mode_changed = False
            nav.enter(c.mode, st.p, st.rpy[2])
        for reason in getattr(self.backend, "crashes", ()):
            c.say(2, f"crash: {reason}"[:50])
            self.counters["crashes"] += 1
        if getattr(self.backend, "crashes", None):
            self.backend.crashes.clear()
        self.backend.set_armed(c.armed)
        if c.armed and st is not None:
            if c.mode == "OFFBOARD":
                if self.offboard_target is not None:
                    self.backend.set_attitude(*nav.ctl.update(dt, st.p, st.v, st.rpy, self.offboard_target))
                elif c.sp is not None:
                    self.backend.set_attitude(*c.sp)
            elif c.landed and c.mode != "AUTO.TAKEOFF":
                self.backend.set_attitude(0.0, 0.0, 0.0, 0.0)  # PX4: armed and landed in an auto mode = idle
            else:
                self.backend.set_attitude(*nav.update(now, dt, st.p, st.v, st.rpy, c.landed))
        self.battery.update(dt, self.backend.rotor_thrust())
        for sev, text in c.texts:
            self.text(sev, text)
        c.texts.clear()
        if (c.mode, c.armed) != self._prev_mode:
            self._prev_mode = (c.mode, c.armed)
            self.log(event="mode", mode=c.mode, armed=c.armed)
            self.next_t["HEARTBEAT"] = 0.0  # announce at once, as PX4 does on a mode change
            if c.armed and not was_armed and st is not None:
                nav.home = st.p.copy()  # PX4 sets home where it arms
                self.next_t["HOME_POSITION"] = 0.0
                self.send_stream("HOME_POSITION", now)

    def send(self, msg: Any) -> None:
        self.link.send(msg)

    def text(self, severity: int, text: str, quiet: float = 0.0) -> None:
        """A STATUSTEXT (and a log line); ``quiet`` s: the same text not again within that time."""
        now = time.monotonic()
        if quiet > 0 and now - self._text_t.get(text, -1e9) < quiet:
            return
        self._text_t[text] = now
        self.send(self.mod.MAVLink_statustext_message(severity, text.encode()[:50]))
        self.log(event="statustext", text=text)

    def warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.text(4, text)

    # ---- incoming ------------------------------------------------------------------------------
    def _for_me(self, m: Any) -> bool:
        """PX4's rule: addressed to this system (or broadcast) and to the autopilot (or all)."""
        return m.target_system in (0, self.args.sysid) and m.target_component in (0, 1)

    def handle(self, m: Any, t: float) -> None:
        try:
            self._handle(m, t)
        except Exception as exc:  # noqa: BLE001 - a message must never stop the vehicle: log it and go on
            self.counters["hdl_err"] += 1
            self.log(event="handler_error", msg=m.get_type(), error=repr(exc)[:200])

    def _handle(self, m: Any, t: float) -> None:
        kind = m.get_type()
        if kind == "SET_ATTITUDE_TARGET":
            if self._for_me(m):
                self.counters["sp_rx"] += 1
                self.on_attitude_target(m, t)
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            if self._for_me(m):
                self.counters["sp_rx"] += 1
                self.on_position_target(m, t)
        elif kind in ("COMMAND_LONG", "COMMAND_INT"):
            if self._for_me(m):
                self.counters["cmd_rx"] += 1
                self.on_command(m, t)
        elif kind in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
            if self._for_me(m):
                self.on_param(kind, m)
        elif kind == "HIL_SENSOR" and self.backend.hil:
            t_us, controls = self.backend.on_sensor(m)
            mode = px4.FLAG_CUSTOM_MODE_ENABLED | (px4.FLAG_SAFETY_ARMED if self.cmdr.armed else 0)
            self.send(self.mod.MAVLink_hil_actuator_controls_message(t_us, controls, mode, 1))
        elif kind == "HIL_STATE_QUATERNION" and self.backend.hil:
            self.backend.on_state(m)
        elif kind == "TIMESYNC" and m.tc1 == 0:
            self.send(self.mod.MAVLink_timesync_message(time.monotonic_ns(), m.ts1))

    def on_attitude_target(self, m: Any, now: float) -> None:
        mask = m.type_mask
        if mask & 128:  # attitude ignored: body-rate set points, which this test vehicle does not fly
            self.warn_once("rates", "test vehicle: rate set points unsupported")
            return
        q = np.asarray(m.q, dtype=float)
        nq = float(np.linalg.norm(q)) if np.all(np.isfinite(q)) else 0.0
        thrust_ok = bool(mask & 64) or math.isfinite(m.thrust)
        rate_ok = bool(mask & 4) or math.isfinite(m.body_yaw_rate)
        if nq < 0.5 or not thrust_ok or not rate_ok:  # not a set point anyone meant: not flown, no proof of life
            self.counters["sp_bad"] += 1
            return
        roll, pitch, yaw_sp = quat_to_euler(quat_ned_frd_to_enu_flu(q / nq))
        st = self.backend.state()
        if mask & 4:  # yaw rate ignored: track the quaternion's heading
            yaw_rate = 2.0 * wrap_angle(yaw_sp - st.rpy[2]) if st is not None else 0.0
        else:
            yaw_rate = -m.body_yaw_rate  # FRD z down -> FLU z up
        prev = self.cmdr.sp
        thrust = (prev[0] if prev else 0.0) if mask & 64 else 100.0 * min(max(m.thrust, 0.0), 1.0)
        self.offboard_target = None
        self.cmdr.on_setpoint(now, (thrust, roll, pitch, yaw_rate))

    def on_position_target(self, m: Any, now: float) -> None:
        """SET_POSITION_TARGET_LOCAL_NED: a position or a velocity (MAV_FRAME_LOCAL_NED), flown by
        the vehicle's own position controller; accelerations are not flown."""
        mask = m.type_mask
        if m.coordinate_frame != 1:
            self.warn_once("frame", f"test vehicle: position frame {m.coordinate_frame} unsupported")
            return
        use_p, use_v = not mask & 7, not mask & 56
        p = np.array([m.x, m.y, m.z], dtype=float)
        v = np.array([m.vx, m.vy, m.vz], dtype=float)
        yaw = None if mask & 1024 else m.yaw
        if (
            not (use_p or use_v)
            or (use_p and not np.all(np.isfinite(p)))
            or (use_v and not np.all(np.isfinite(v)))
            or (yaw is not None and not math.isfinite(yaw))
        ):
            self.counters["sp_bad"] += 1
            return
        st = self.backend.state()
        here = st.p if st is not None else np.zeros(3)
        tgt = Target(ned_to_enu(p) if use_p else here.copy(), None if yaw is None else math.pi / 2 - yaw)
        if not use_p:
            tgt.v = ned_to_enu(v)
        self.offboard_target = tgt
        self.cmdr.on_setpoint(now, None)

    def ack(self, m: Any, command: int, res: Result) -> None:
        """COMMAND_ACK to the sender; a refusal's reason (and a note on an accepted one) as a STATUSTEXT."""
        self.send(self.mod.MAVLink_command_ack_message(command, res.code, 0, 0, m.get_srcSystem(), m.get_srcComponent()))
        if res.reason:
            self.text(6 if res.code == RES_ACCEPTED else 4, res.reason, quiet=30.0 if res.quiet else 2.0)

    def on_command(self, m: Any, now: float) -> None:
        cmd = m.command
        self.ack(m, cmd, self.command(m, now))

    def command(self, m: Any, now: float) -> Result:
        """Run one COMMAND_LONG / COMMAND_INT. Parameters a PX4 command may leave unset are NaN
        (MAVLink: "reserved / unused"): read only through :func:`_num`, never rounded raw."""
        c, cmd = self.cmdr, m.command
        p1, p2, p3, p4 = m.param1, m.param2, m.param3, m.param4
        if m.get_type() == "COMMAND_INT":  # lat/lon as 1e-7 deg integers (INT32_MAX: unset), z float
            lat, lon, alt = (None if m.x == INT32_MAX else m.x * 1e-7), (None if m.y == INT32_MAX else m.y * 1e-7), _num(m.z)
        else:
            lat, lon, alt = _num(m.param5), _num(m.param6), _num(m.param7)
        st = self.backend.state()
        if cmd == CMD_ARM:
            a = _num(p1)
            if a not in (0.0, 1.0):
                return Result(RES_DENIED, f"Unsupported ARM_DISARM param: {p1:.3f}")
            forced = _num(p2) == px4.FORCE_DISARM_MAGIC
            return c.arm(now, a == 1.0, forced)
        if cmd == CMD_SET_MODE:
            if _num(p1) is None or _num(p2) is None or (_num(p3) is None and int(_num(p2)) & 0xFF == 4):
                return Result(RES_DENIED, "DO_SET_MODE: base/main/sub mode not set")
            return c.set_mode(now, px4.mode_from_command(p1, p2, _num(p3) or 0.0))
        if cmd == CMD_TAKEOFF:
            return self._takeoff(now, alt)
        if cmd == CMD_LAND:
            if lat is not None or lon is not None:
                if not _geo_ok(lat, lon):
                    return Result(RES_DENIED, "NAV_LAND: invalid latitude/longitude")
                self.nav.land_xy = ned_to_enu(geodetic_to_ned(lat, lon, HOME[2], HOME))[:2]
            return c.set_mode(now, "AUTO.LAND")
        if cmd == CMD_RTL:
            return c.set_mode(now, "AUTO.RTL")
        if cmd == CMD_REPOSITION:
            if not c.armed or c.landed or st is None:
                return Result(RES_TEMP_REJECTED, "Reposition denied: not flying")
            if int(_num(p2) or 0) & 1 and c.mode != "AUTO.LOITER":
                r = c.set_mode(now, "AUTO.LOITER")
                if r.code != RES_ACCEPTED:
                    return r
                self.nav.enter("AUTO.LOITER", st.p, st.rpy[2])
                c.mode_changed = False
            elif c.mode != "AUTO.LOITER":
                return Result(RES_TEMP_REJECTED, "Reposition denied: not in Hold")
            target = st.p.copy()
            if (lat is not None or lon is not None) and not _geo_ok(lat, lon):
                return Result(RES_DENIED, "DO_REPOSITION: invalid latitude/longitude")
            if alt is not None and abs(alt) >= 1e5:
                return Result(RES_DENIED, "DO_REPOSITION: invalid altitude")
            if lat is not None and lon is not None:
                target[:2] = ned_to_enu(geodetic_to_ned(lat, lon, HOME[2], HOME))[:2]
            if alt is not None:
                target[2] = alt - HOME[2]
            self.nav.reposition(target)
            return Result(RES_ACCEPTED)
        if cmd == CMD_SET_HOME:
            if _num(p1) == 1.0 and st is not None:
                self.nav.home = st.p.copy()
            elif _geo_ok(lat, lon, alt):
                self.nav.home = ned_to_enu(geodetic_to_ned(lat, lon, alt, HOME))
            else:
                return Result(RES_DENIED, "DO_SET_HOME: no position given")
            self.send_stream("HOME_POSITION", now)
            return Result(RES_ACCEPTED)
        if cmd == CMD_TERMINATE:
            if (_num(p1) or 0.0) < 0.5:
                return Result(RES_DENIED, "DO_FLIGHTTERMINATION: param1 must be 1")
            c.terminate()
            return Result(RES_ACCEPTED)
        if cmd == CMD_SET_INTERVAL:
            name = self._msg_name(_num(p1))
            iv = _num(p2)
            if name is None or name not in self.streams:
                return Result(RES_UNSUPPORTED, f"SET_MESSAGE_INTERVAL: message {p1:g} not streamed")
            if iv is None or iv < -1:
                return Result(RES_DENIED, f"SET_MESSAGE_INTERVAL: interval {p2:g} us")
            self.streams[name] = DEFAULT_STREAMS[name] if iv == 0 else 0.0 if iv < 0 else min(1e6 / max(iv, 1.0), 500.0)
            self.next_t[name] = 0.0
            return Result(RES_ACCEPTED)
        if cmd == CMD_REQUEST_MESSAGE:
            name = self._msg_name(_num(p1))
            if name is None or (name not in self.streams and name not in ONE_SHOT):
                return Result(RES_UNSUPPORTED, f"REQUEST_MESSAGE: message {p1:g} not available", quiet=True)
            self.send_stream(name, now)
            return Result(RES_ACCEPTED)
        if cmd == CMD_REQUEST_CAPABILITIES:
            if (_num(p1) or 0.0) < 1.0:
                return Result(RES_DENIED, "REQUEST_AUTOPILOT_CAPABILITIES: param1 must be 1")
            self.send_stream("AUTOPILOT_VERSION", now)
            return Result(RES_ACCEPTED)
        if cmd == px4.CMD_TEST_PUSH:
            f = [_num(x) for x in (p1, p2, p3, p4)]
            if any(x is None for x in f) or not 0.0 <= f[3] <= 60.0 or max(abs(x) for x in f[:3]) > 1000.0:
                return Result(RES_DENIED, "test push: force (N) and duration (s) must be finite and sane")
            f_enu = ned_to_enu(f[:3])
            ok = self.backend.push(f_enu, f[3])
            self.log(event="push", force_enu=[round(float(x), 2) for x in f_enu], duration=f[3], applied=ok)
            return Result(RES_ACCEPTED if ok else RES_UNSUPPORTED)
        if cmd == px4.CMD_TEST_STATS:
            for name, value in self.stats().items():
                v = max(-(2**31), min(2**31 - 1, int(value)))  # a counter past int32 saturates
                self.send(self.mod.MAVLink_named_value_int_message(self.boot_ms(now), name.encode()[:10], v))
            return Result(RES_ACCEPTED)
        return Result(RES_UNSUPPORTED, f"command {cmd} not supported by the test vehicle", quiet=True)

    def _takeoff(self, now: float, alt_amsl: float | None) -> Result:
        """MAV_CMD_NAV_TAKEOFF: param7 is AMSL; unset (NaN) or below home + MIS_TAKEOFF_ALT, the
        take-off goes to home + MIS_TAKEOFF_ALT (PX4 navigator, takeoff.cpp)."""
        home_alt = HOME[2] + float(self.nav.home[2])
        mis = self.params["MIS_TAKEOFF_ALT"]
        note = ""
        if alt_amsl is not None and abs(alt_amsl) >= 1e5:
            return Result(RES_DENIED, "NAV_TAKEOFF: invalid altitude")
        if alt_amsl is None:
            rel = mis
        elif alt_amsl < home_alt + mis - 0.1:
            rel, note = mis, f"Using minimum takeoff altitude: {mis:.2f} m"
        else:
            rel = alt_amsl - home_alt
        res = self.cmdr.set_mode(now, "AUTO.TAKEOFF")
        if res.code == RES_ACCEPTED:
            self.nav.takeoff_alt = rel
            if self.cmdr.mode == "AUTO.TAKEOFF" and not self.cmdr.mode_changed:
                self.cmdr.mode_changed = True  # a new take-off while in take-off: new target
            res.reason = note
        return res

    # ---- parameters ----------------------------------------------------------------------------
    def on_param(self, kind: str, m: Any) -> None:
        P = self.params
        if kind == "PARAM_REQUEST_LIST":
            for p in P.all():
                self.send_param(p)
            return
        if kind == "PARAM_REQUEST_READ":
            p = P.by_index(m.param_index) if m.param_index >= 0 else P.find(param_name(m.param_id))
            if p is not None:
                self.send_param(p)
            return
        name = param_name(m.param_id)
        p, err = P.set(name, m.param_value, m.param_type)
        if err:
            self.text(4, err, quiet=2.0)
        if p is not None:
            self.send_param(p)  # the value now in force (the old one after a refusal)
            if not err:
                self.log(event="param", name=name, value=p.value)

    def send_param(self, p: Any) -> None:
        i = self.params.index(p.name)
        self.send(self.mod.MAVLink_param_value_message(p.name.encode(), param_encode(p), p.mav_type, len(self.params), i))

    def stats(self) -> dict[str, int]:
        b = self.backend
        return {
            **self.counters,
            "badsig": int(self.link.rx_bad.get("signature", 0)),  # unsigned and wrongly signed frames refused
            "bad_data": int(sum(self.link.rx_bad.values())),
            "strangers": self.link.strangers,  # frames from anyone but its GCS, dropped
            "arm_cnt": self.cmdr.arm_count,
            "armed": int(self.cmdr.armed),
            "hil_rx": getattr(b, "sensor_rx", 0),
            "hil_gap": getattr(b, "sensor_gaps", 0),
        }

    def _msg_name(self, msg_id: float | None) -> str | None:
        if msg_id is None or not 0 <= msg_id < 1 << 24:
            return None
        cls = self.mod.mavlink_map.get(int(msg_id))
        return cls.msgname if cls is not None else None

    # ---- outgoing ------------------------------------------------------------------------------
    def telemetry(self, now: float) -> None:
        for name, hz in self.streams.items():
            if hz <= 0 or now < self.next_t[name]:
                continue
            nt = self.next_t[name] + 1.0 / hz
            self.next_t[name] = nt if nt > now - 1.0 / hz else now  # keep the grid; after a stall, restart it
            self.send_stream(name, now)

    def landed_state(self) -> int:
        c = self.cmdr
        if c.landed:
            return LANDED_ON_GROUND
        if c.mode == "AUTO.TAKEOFF":
            return LANDED_TAKEOFF
        if c.mode == "AUTO.LAND" or (c.mode == "AUTO.RTL" and self.nav.phase == "land"):
            return LANDED_LANDING
        return LANDED_IN_AIR

    def send_stream(self, name: str, now: float) -> None:
        c, mod = self.cmdr, self.mod
        if name == "HEARTBEAT":
            # PX4: STANDBY disarmed, ACTIVE armed, CRITICAL while a failsafe is active
            status = MAV_STATE_STANDBY if not c.armed else MAV_STATE_CRITICAL if c.failsafe else MAV_STATE_ACTIVE
            base = px4.base_mode_flags(c.mode, c.armed, self.backend.hil)
            self.send(
                mod.MAVLink_heartbeat_message(MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, base, px4.custom_mode(c.mode), status, 3)
            )
            return
        if name == "EXTENDED_SYS_STATE":
            self.send(mod.MAVLink_extended_sys_state_message(0, self.landed_state()))
            return
        if name == "SYS_STATUS":
            self.send(msgs.sys_status(mod, self.battery, not c.arming_blocker(now)))
            return
        if name == "BATTERY_STATUS":
            self.send(msgs.battery_status(mod, self.battery))
            return
        if name == "AUTOPILOT_VERSION":
            self.send(msgs.autopilot_version(mod, self.args.sysid))
            return
        if name == "HOME_POSITION":
            self.send(msgs.home_position(mod, self.boot_us(now), self.nav.home, HOME))
            return
        st = self.backend.state()
        if st is None:
            return
        if name == "GLOBAL_POSITION_INT":
            self.send(msgs.global_position_int(mod, self.boot_ms(now), st.p, st.v, st.rpy[2], self.nav.home, HOME))
        elif name == "GPS_RAW_INT":
            self.send(msgs.gps_raw_int(mod, self.boot_us(now), st.p, st.v, HOME))
        elif name == "ATTITUDE":
            r, p, y = euler_enu_to_ned(*st.rpy)
            w = flu_to_frd(st.omega)
            self.send(mod.MAVLink_attitude_message(self.boot_ms(now), r, p, y, *map(float, w)))
        elif name == "ATTITUDE_QUATERNION":
            q = quat_enu_flu_to_ned_frd(_quat(st.rpy))
            w = flu_to_frd(st.omega)
            self.send(mod.MAVLink_attitude_quaternion_message(self.boot_ms(now), *map(float, q), *map(float, w), [0.0] * 4))
        elif name == "LOCAL_POSITION_NED":
            p, v = enu_to_ned(st.p), enu_to_ned(st.v)
            self.send(mod.MAVLink_local_position_ned_message(self.boot_ms(now), *map(float, p), *map(float, v)))
        elif name == "ODOMETRY":
            p, v = enu_to_ned(st.p), enu_to_ned(st.v)
            q = quat_enu_flu_to_ned_frd(_quat(st.rpy))
            w = flu_to_frd(st.omega)
            nan = [float("nan")] + [0.0] * 20
            self.send(
                mod.MAVLink_odometry_message(
                    self.boot_us(now),
                    1,
                    1,
                    *map(float, p),
                    [float(x) for x in q],
                    *map(float, v),
                    *map(float, w),
                    nan,
                    nan,
                    0,
                    0,
                    100,
                )
            )
        elif name in ("HIGHRES_IMU", "SCALED_IMU"):
            self.backend.sample_imu()
            st = self.backend.state()
            f, g = st.f_frd, st.gyro_frd
            alt = HOME[2] + float(st.p[2])
            mag = mag_frd(euler_to_matrix(*st.rpy))
            if name == "HIGHRES_IMU":
                self.send(
                    mod.MAVLink_highres_imu_message(
                        self.boot_us(now),
                        *map(float, f),
                        *map(float, g),
                        *map(float, mag),
                        pressure_hpa(alt),
                        0.0,
                        alt,
                        25.0,
                        0x1FFF,
                        0,
                    )
                )
            else:
                mg = [int(round(x / 9.80665e-3)) for x in f]
                mr = [int(round(x * 1e3)) for x in g]
                mgauss = [int(round(x * 1e3)) for x in mag]
                self.send(mod.MAVLink_scaled_imu_message(self.boot_ms(now), *mg, *mr, *mgauss, 2500))


def _quat(rpy: tuple[float, float, float]) -> np.ndarray:
    return euler_to_quat(*rpy)

"""A PX4-style flight controller on a MAVLink link, for tests that need no hardware.

``python -m tmdc_console.testvehicle --link URL [--mode sim|hil]`` (or ``tmdc-console hil
vehicle``). No PX4 or ArduPilot SITL runs here, so this follows the MAVLink message definitions
(common.xml) and PX4's own rules (its commander and navigator source, its parameter reference);
what was checked against what, and what still differs from PX4, is in ``docs/test-vehicle.md``.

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
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from ..core.frames import quat_to_euler, wrap_angle
from ..hil import px4
from ..hil.clock import SYSTEM_CLOCK, Clock
from ..hil.frames import ned_to_enu, quat_ned_frd_to_enu_flu
from ..hil.link import MavLink
from ..hil.peer import PeerRule
from ..hil.profile import load_key
from ..vehicle import load_vehicle
from .backends import HilBackend, SimBackend
from .commander import LOSS_PARAM, Commander
from .commands import Commands
from .messages import Battery
from .navigator import Navigator, Target
from .params import Params, param_name
from .params import encode as param_encode
from .telemetry import DEFAULT_STREAMS, Telemetry


class TestVehicle(Commands, Telemetry):
    """The MAVLink side: telemetry, commands, parameters, set points, HIL, hooks. Its loop, its
    link and its commander's timers run on ``clock`` (:mod:`tmdc_console.hil.clock`)."""

    def __init__(self, args: argparse.Namespace, clock: Clock = SYSTEM_CLOCK) -> None:
        self.args = args
        self.clock = clock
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
            clock=clock,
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
        self.t0 = self.clock.monotonic()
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
        print(json.dumps({"t": round(self.clock.monotonic() - self.t0, 3), **kv}), flush=True)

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
                now = self.clock.monotonic()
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
        now = self.clock.monotonic()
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
        handler = self.MESSAGES.get(m.get_type())
        if handler is not None:
            handler(self, m, t)

    def _on_attitude_target(self, m: Any, t: float) -> None:
        if self._for_me(m):
            self.counters["sp_rx"] += 1
            self.on_attitude_target(m, t)

    def _on_position_target(self, m: Any, t: float) -> None:
        if self._for_me(m):
            self.counters["sp_rx"] += 1
            self.on_position_target(m, t)

    def _on_command(self, m: Any, t: float) -> None:
        if self._for_me(m):
            self.counters["cmd_rx"] += 1
            self.on_command(m, t)

    def _on_hil_sensor(self, m: Any, t: float) -> None:
        if self.backend.hil:
            t_us, controls = self.backend.on_sensor(m)
            mode = px4.FLAG_CUSTOM_MODE_ENABLED | (px4.FLAG_SAFETY_ARMED if self.cmdr.armed else 0)
            self.send(self.mod.MAVLink_hil_actuator_controls_message(t_us, controls, mode, 1))

    def _on_hil_state(self, m: Any, t: float) -> None:
        if self.backend.hil:
            self.backend.on_state(m)

    def _on_timesync(self, m: Any, t: float) -> None:
        if m.tc1 == 0:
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

    # ---- parameters ----------------------------------------------------------------------------
    def _on_param_request_list(self, m: Any, t: float) -> None:
        if self._for_me(m):
            for p in self.params.all():
                self.send_param(p)

    def _on_param_request_read(self, m: Any, t: float) -> None:
        if self._for_me(m):
            P = self.params
            p = P.by_index(m.param_index) if m.param_index >= 0 else P.find(param_name(m.param_id))
            if p is not None:
                self.send_param(p)

    def _on_param_set(self, m: Any, t: float) -> None:
        if not self._for_me(m):
            return
        name = param_name(m.param_id)
        p, err = self.params.set(name, m.param_value, m.param_type)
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

    #: MAVLink message name -> handler(self, msg, t): what the vehicle reads (anything else is ignored)
    MESSAGES: ClassVar[dict[str, Callable[[Any, Any, float], None]]] = {
        "SET_ATTITUDE_TARGET": _on_attitude_target,
        "SET_POSITION_TARGET_LOCAL_NED": _on_position_target,
        "COMMAND_LONG": _on_command,
        "COMMAND_INT": _on_command,
        "PARAM_REQUEST_LIST": _on_param_request_list,
        "PARAM_REQUEST_READ": _on_param_request_read,
        "PARAM_SET": _on_param_set,
        "HIL_SENSOR": _on_hil_sensor,
        "HIL_STATE_QUATERNION": _on_hil_state,
        "TIMESYNC": _on_timesync,
    }

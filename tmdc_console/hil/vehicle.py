"""A PX4-style flight controller on a MAVLink link, for tests that need no hardware.

``python -m tmdc_console.hil.vehicle --link URL [--mode sim|hil]`` (or ``tmdc-console hil
vehicle``). No PX4 or ArduPilot SITL runs here, so this follows the MAVLink message definitions
(common.xml) and PX4's documented offboard rules (docs.px4.io "Offboard Mode", commander
parameters); what was checked against what is listed in the README's HIL section.

Modes:

- ``sim``: its attitude loop (the emulated flight controller of
  :class:`~tmdc_console.plants.pybullet_plant.PyBulletPlant`) flies its own PyBullet vehicle,
  paced to the wall clock (x1). Telemetry comes from that vehicle (onboard EKF position,
  attitude, an IMU made from the truth with noise).
- ``hil``: no physics; its attitude loop runs on the HIL_SENSOR / HIL_STATE_QUATERNION the
  console's world sends and answers every HIL_SENSOR with HIL_ACTUATOR_CONTROLS (lockstep flag
  set, ``time_usec`` echoed), as PX4 SITL/HIL does.

Behaviour (PX4 rules): HEARTBEAT 1 Hz with base_mode/custom_mode (boots in AUTO.LOITER);
MAV_CMD_DO_SET_MODE (176) to OFFBOARD only after > 1 s of set points at > 2 Hz; arming with
MAV_CMD_COMPONENT_ARM_DISARM (400), disarm refused in the air unless param2 = 21196; COMMAND_ACK
for every command; offboard loss after COM_OF_LOSS_T = 1 s -> ``--loss-action`` (AUTO.LAND by
default; PX4's default COM_OBL_RC_ACT is Position mode); auto-disarm COM_DISARM_PRFLT 10 s
without take-off and COM_DISARM_LAND 2 s after landing; streams (ATTITUDE, LOCAL_POSITION_NED,
HIGHRES_IMU, EXTENDED_SYS_STATE, SYS_STATUS; ODOMETRY, SCALED_IMU, ATTITUDE_QUATERNION on
request) with MAV_CMD_SET_MESSAGE_INTERVAL (511); TIMESYNC answers; optional signing.

Test hooks (not PX4): MAV_CMD_USER_1 (31010) pushes the simulated vehicle with param1..3 (N,
world NED) for param4 s; MAV_CMD_USER_2 (31011) answers with NAMED_VALUE_INT counters
(``sp_rx``, ``cmd_rx``, ``badsig``, ``bad_data``, ``arm_cnt``, ``armed``, ``hil_rx``,
``hil_gap``); ``--garbage-hz`` writes random bytes onto the link between frames.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.frames import euler_to_matrix, euler_to_quat, quat_to_euler, wrap_angle
from ..core.gains import GRAVITY
from ..estimation.vibration import RotorVibration
from ..plants.flight_controller import FlightController
from ..plants.pybullet_plant import PyBulletPlant
from ..vehicle import VehicleSpec, load_vehicle
from . import px4
from .frames import (
    enu_to_ned,
    euler_enu_to_ned,
    flu_to_frd,
    frd_to_flu,
    geodetic_to_ned,
    mag_frd,
    ned_to_enu,
    pressure_hpa,
    quat_enu_flu_to_ned_frd,
    quat_mul,
    quat_ned_frd_to_enu_flu,
)
from .link import MavLink
from .profile import load_key
from .sensors import ImuModel

MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4 = 2, 12
MAV_STATE_STANDBY, MAV_STATE_ACTIVE, MAV_STATE_CRITICAL = 3, 4, 5
RES_ACCEPTED, RES_TEMP_REJECTED, RES_DENIED, RES_UNSUPPORTED = 0, 1, 2, 3
LANDED_ON_GROUND, LANDED_IN_AIR = 1, 2
CMD_SET_MODE, CMD_ARM, CMD_SET_INTERVAL, CMD_REQUEST_MESSAGE = 176, 400, 511, 512
HOME = (47.397742, 8.545594, 488.0)  # PX4 SITL's default home (Zurich)

#: default stream rates (Hz), like PX4's "onboard" MAVLink mode; 0 = off until requested
DEFAULT_STREAMS = {
    "HEARTBEAT": 1.0,
    "ATTITUDE": 50.0,
    "LOCAL_POSITION_NED": 30.0,
    "HIGHRES_IMU": 50.0,
    "EXTENDED_SYS_STATE": 5.0,
    "SYS_STATUS": 1.0,
    "ATTITUDE_QUATERNION": 0.0,
    "ODOMETRY": 0.0,
    "SCALED_IMU": 0.0,
}


@dataclass
class VState:
    """The vehicle's own estimate, ENU/FLU: position m, velocity m/s, ZYX rad, rates rad/s,
    plus the latest accelerometer / gyro (body FRD) for the IMU streams."""

    p: np.ndarray
    v: np.ndarray
    rpy: tuple[float, float, float]
    omega: np.ndarray
    f_frd: np.ndarray
    gyro_frd: np.ndarray


# ---- backends ----------------------------------------------------------------------------------
class SimBackend:
    """Own PyBullet vehicle; its emulated flight controller takes the attitude set points."""

    hil = False

    def __init__(self, spec: VehicleSpec, seed: int) -> None:
        self.spec = spec
        self.plant = PyBulletPlant(spec, seed=seed)
        self.plant.fc.armed = False
        vib = RotorVibration.for_vehicle(spec, np.random.default_rng((seed, 101)))  # own stream: noise unchanged
        self.imu = ImuModel(np.random.default_rng(seed + 101), vibration=vib)
        self.rng = np.random.default_rng(seed + 202)
        self._t0: float | None = None
        self._f = np.array([0.0, 0.0, -GRAVITY])
        self._g = np.zeros(3)
        self.crashes: list[str] = []

    def step(self, now: float) -> None:
        """Physics up to the wall clock; after a stall (SIGSTOP, a busy machine) resume without
        catching up, as a real vehicle's physics would not have paused."""
        pl = self.plant
        if self._t0 is None:
            self._t0 = now
        if pl.crash is not None:  # a hard touchdown or a wall: report it, but time goes on
            self.crashes.append(pl.crash.reason)
            pl.crash = None
        n = int((now - self._t0 - pl.time) / pl.dt)
        if n > 100:
            self._t0 = now - pl.time
            n = 1
        if n > 0:
            pl.advance(pl.time + n * pl.dt)

    def state(self) -> VState:
        tr = self.plant.truth()
        x = self.plant.ekf.x
        rpy = tuple(float(a + n) for a, n in zip(tr.rpy, self.rng.normal(0.0, 0.003, 3), strict=True))
        return VState(x[0:3].copy(), x[3:6].copy(), rpy, tr.omega + self.rng.normal(0.0, 0.005, 3), self._f, self._g)

    def sample_imu(self) -> None:
        """A new IMU sample (delta-velocity mean since the last one), for HIGHRES_IMU."""
        self.imu.vibration.amplitude = self.plant.vibration.amplitude  # the file's, or a sensor event's
        self._f, self._g = self.imu.sample(self.plant.truth())

    def set_attitude(self, thrust: float, roll: float, pitch: float, yaw_rate: float) -> None:
        self.plant.fc.set_command(thrust, roll, pitch, yaw_rate)

    def set_armed(self, armed: bool) -> None:
        fc = self.plant.fc
        if armed and not fc.armed:
            fc.reset()  # fresh integrators at every arming (reset() arms the emulated FC)
        fc.armed = armed
        if not armed:
            fc.set_command(0.0, 0.0, 0.0, 0.0)

    def push(self, force_enu: np.ndarray, duration: float) -> bool:
        self.plant.push(tuple(float(x) for x in force_enu), duration)
        return True

    def close(self) -> None:
        self.plant.close()


class HilBackend:
    """No physics: the flight controller runs on the console's HIL sensor stream."""

    hil = True

    def __init__(self, spec: VehicleSpec) -> None:
        self.spec = spec
        self.fc = FlightController(spec)
        self.fc.armed = False
        self.f_max = spec.rotors.max_thrust
        self.q: np.ndarray | None = None  # ENU/FLU attitude, propagated with the gyro between HIL_STATE_QUATERNION
        self.p: np.ndarray | None = None
        self.v = np.zeros(3)
        self.home: tuple[float, float, float] | None = None
        self._f = np.array([0.0, 0.0, -GRAVITY])
        self._g = np.zeros(3)
        self._t_us: int | None = None
        self.sensor_rx = 0
        self.sensor_gaps = 0
        self._period_us: int | None = None

    def step(self, now: float) -> None:
        pass  # driven by HIL_SENSOR

    def on_state(self, m: Any) -> None:
        lat, lon, alt = m.lat * 1e-7, m.lon * 1e-7, m.alt * 1e-3
        if self.home is None:
            self.home = (lat, lon, alt)  # local origin where the simulation starts (at rest)
        self.p = ned_to_enu(geodetic_to_ned(lat, lon, alt, self.home))
        self.v = ned_to_enu((m.vx * 0.01, m.vy * 0.01, m.vz * 0.01))
        self.q = quat_ned_frd_to_enu_flu(m.attitude_quaternion)

    def on_sensor(self, m: Any) -> tuple[int, list[float]]:
        """One flight-controller iteration; returns (time_usec, controls[16]) to answer with."""
        self.sensor_rx += 1
        t_us = m.time_usec
        if self._t_us is not None:
            d = t_us - self._t_us
            if self._period_us is None or 0 < d < self._period_us:
                self._period_us = d
            if self._period_us and d > 1.5 * self._period_us:
                self.sensor_gaps += round(d / self._period_us) - 1
        dt = 0.004 if self._t_us is None else min(max((t_us - self._t_us) * 1e-6, 5e-4), 0.02)
        self._t_us = t_us
        self._f = np.array([m.xacc, m.yacc, m.zacc])
        self._g = np.array([m.xgyro, m.ygyro, m.zgyro])
        omega = frd_to_flu(self._g)
        if self.q is not None:  # attitude propagation with the gyro (body rates, FLU)
            half = 0.5 * dt * omega
            dq = np.array([1.0, half[0], half[1], half[2]])
            q = quat_mul(self.q, dq)
            self.q = q / np.linalg.norm(q)
        controls = [0.0] * 16
        if self.q is not None and self.fc.armed:
            roll, pitch, _ = quat_to_euler(self.q)
            self.fc.dt = dt
            motors = self.fc.step(roll, pitch, tuple(omega), self.fc.setpoint[0] > 10.0)
            for i, f in enumerate(motors):
                controls[i] = min(max(f / self.f_max, 0.0), 1.0)
        return t_us, controls

    def state(self) -> VState | None:
        if self.q is None or self.p is None:
            return None
        return VState(self.p.copy(), self.v.copy(), quat_to_euler(self.q), frd_to_flu(self._g), self._f, self._g)

    def sample_imu(self) -> None:
        pass  # HIGHRES_IMU forwards the latest HIL_SENSOR

    def set_attitude(self, thrust: float, roll: float, pitch: float, yaw_rate: float) -> None:
        self.fc.set_command(thrust, roll, pitch, yaw_rate)

    def set_armed(self, armed: bool) -> None:
        if armed and not self.fc.armed:
            self.fc.reset()
        self.fc.armed = armed
        if not armed:
            self.fc.set_command(0.0, 0.0, 0.0, 0.0)

    def push(self, force_enu: np.ndarray, duration: float) -> bool:
        return False  # the world (and its physics) is the console's

    def close(self) -> None:
        pass


# ---- the vehicle's own position controller (HOLD and LAND) -------------------------------------
class AutoPilot:
    """Position hold / landing for the failsafe modes, on the vehicle's own estimate. Knows its
    hover thrust (PX4's MPC_THR_HOVER) from the vehicle file."""

    LAND_SPEED = 0.3  # m/s (PX4's MPC_LAND_SPEED is 0.7; the simulated skids take 0.5 at most)

    def __init__(self, spec: VehicleSpec) -> None:
        self.hover = spec.hover_thrust_pct
        self.hold = np.zeros(3)
        self.i_z = 0.0

    def reset(self, p: np.ndarray) -> None:
        self.hold = np.array(p, dtype=float)
        self.i_z = 0.0

    def update(self, dt: float, st: VState, land: bool) -> tuple[float, float, float, float]:
        e = self.hold - st.p
        v_sp = np.clip(1.0 * e, -0.5, 0.5)
        if land:
            v_sp[2] = -self.LAND_SPEED
        a = 2.0 * (v_sp - st.v)
        self.i_z = float(np.clip(self.i_z + 2.0 * (v_sp[2] - st.v[2]) * dt, -3.0, 3.0))
        roll, pitch, yaw = st.rpy
        tilt = max(math.cos(roll) * math.cos(pitch), 0.7)
        thrust = self.hover * (1.0 + (4.0 * (v_sp[2] - st.v[2]) + self.i_z) / GRAVITY) / tilt
        c, s = math.cos(yaw), math.sin(yaw)
        ax, ay = c * a[0] + s * a[1], -s * a[0] + c * a[1]
        return thrust, float(np.clip(-ay / GRAVITY, -0.3, 0.3)), float(np.clip(ax / GRAVITY, -0.3, 0.3)), 0.0


# ---- PX4's commander rules ---------------------------------------------------------------------
class Commander:
    """Arming, modes, offboard proof of life and loss, land detection, auto-disarm."""

    def __init__(self, loss_timeout: float = px4.COM_OF_LOSS_T, loss_action: str = "AUTO.LAND") -> None:
        self.loss_timeout = loss_timeout
        self.loss_action = loss_action
        self.armed = False
        self.mode = "AUTO.LOITER"
        self.sp: tuple[float, float, float, float] | None = None
        self.sp_t: float | None = None
        self.stream_since: float | None = None
        self.landed = True
        self.took_off = False
        self.armed_at = 0.0
        self._low_since: float | None = None
        self.arm_count = 0
        self.texts: list[tuple[int, str]] = []

    def say(self, severity: int, text: str) -> None:
        self.texts.append((severity, text))

    def on_setpoint(self, now: float, sp: tuple[float, float, float, float]) -> None:
        if self.sp_t is None or now - self.sp_t > 1.0 / px4.OFFBOARD_MIN_RATE:
            self.stream_since = now
        self.sp, self.sp_t = sp, now

    def offboard_signal(self, now: float) -> bool:
        return (
            self.sp_t is not None
            and now - self.sp_t <= 1.0 / px4.OFFBOARD_MIN_RATE
            and self.stream_since is not None
            and now - self.stream_since >= px4.OFFBOARD_PROOF_OF_LIFE
        )

    def set_mode(self, now: float, name: str | None) -> int:
        if name is None or name not in ("OFFBOARD", "AUTO.LAND", "AUTO.LOITER", "POSCTL", "ALTCTL", "STABILIZED"):
            return RES_UNSUPPORTED
        if name == "OFFBOARD" and not self.offboard_signal(now):
            self.say(4, "Switching to Offboard is currently not available")
            return RES_TEMP_REJECTED
        if name != self.mode:
            self.mode = name
            self.say(6, f"Mode: {name}")
        return RES_ACCEPTED

    def arm(self, now: float, arm: bool, forced: bool) -> int:
        if arm:
            if self.armed:
                return RES_ACCEPTED
            if not self.landed:
                self.say(4, "Arming denied: not landed")
                return RES_TEMP_REJECTED
            if self.mode == "OFFBOARD" and not self.offboard_signal(now):
                self.say(4, "Arming denied: no offboard signal")
                return RES_TEMP_REJECTED
            self.armed, self.armed_at, self.took_off = True, now, False
            self.arm_count += 1
            self.say(6, "Armed by external command")
            return RES_ACCEPTED
        if not self.armed:
            return RES_ACCEPTED
        if not self.landed and not forced:
            self.say(4, "Disarming denied: not landed")
            return RES_TEMP_REJECTED
        self.armed = False
        self.say(6, "Disarmed by external command" + (" (forced)" if forced else ""))
        return RES_ACCEPTED

    def update_land(self, now: float, st: VState | None) -> None:
        if st is None:
            return
        low = st.p[2] < 0.06 and float(np.linalg.norm(st.v)) < 0.15
        if st.p[2] > 0.10:
            if self.landed and self.armed:
                self.took_off = True
            self.landed = False
            self._low_since = None
        elif low:
            self._low_since = now if self._low_since is None else self._low_since
            if now - self._low_since >= 0.5:
                self.landed = True
        else:
            self._low_since = None

    def tick(self, now: float) -> None:
        """Failsafes and auto-disarm (COM_OF_LOSS_T, COM_DISARM_PRFLT, COM_DISARM_LAND)."""
        if not self.armed:
            return
        if self.mode == "OFFBOARD" and (self.sp_t is None or now - self.sp_t > self.loss_timeout):
            self.say(2, f"Failsafe: offboard signal lost, {self.loss_action}")
            if self.loss_action == "DISARM":
                self.armed = False
                return
            self.mode = self.loss_action
        if not self.took_off and now - self.armed_at > px4.COM_DISARM_PRFLT:
            self.armed = False
            self.say(6, "Disarmed: no take-off")
        elif self.took_off and self.landed and self._low_since is not None and now - self._low_since >= 0.5 + px4.COM_DISARM_LAND:
            self.armed = False
            self.say(6, "Disarmed: landed")


# ---- the vehicle process -----------------------------------------------------------------------
class TestVehicle:
    """The MAVLink side: telemetry, commands, set points, HIL, hooks."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.spec = load_vehicle(args.vehicle)
        key = load_key(args.signing_key) if args.signing_key else None
        self.link = MavLink(
            args.link, baud=args.baud, source_system=args.sysid, source_component=1, signing_key=key, signing_link_id=0
        )
        self.mod = self.link.mod
        self.backend: SimBackend | HilBackend = HilBackend(self.spec) if args.mode == "hil" else SimBackend(self.spec, args.seed)
        self.cmdr = Commander(args.offboard_timeout, args.loss_action)
        self.auto = AutoPilot(self.spec)
        self.t0 = time.monotonic()
        self.streams = {k: v for k, v in DEFAULT_STREAMS.items()}
        self.next_t = {k: 0.0 for k in self.streams}
        self.counters = {"sp_rx": 0, "cmd_rx": 0, "crashes": 0}
        self.rng = np.random.default_rng(args.seed + 303)
        self.next_garbage = 0.0
        self._prev_mode = (self.cmdr.mode, self.cmdr.armed)
        self._last_tick: float | None = None
        self._warned_rates = False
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
        try:
            while self.running:
                for r in self.link.poll(0.002):
                    self.handle(r.msg, r.t)
                now = time.monotonic()
                self.backend.step(now)
                self.control(now)
                self.telemetry(now)
                if self.args.garbage_hz > 0 and now >= self.next_garbage:
                    self.next_garbage = now + 1.0 / self.args.garbage_hz
                    self.link.send_raw(self.rng.integers(0, 256, int(self.rng.integers(2, 64)), dtype=np.uint8).tobytes())
        finally:
            self.log(event="stop")
            self.link.close()
            self.backend.close()

    def control(self, now: float) -> None:
        c = self.cmdr
        st = self.backend.state()
        c.update_land(now, st)
        was_mode = c.mode
        c.tick(now)
        dt = 0.0 if self._last_tick is None else now - self._last_tick
        self._last_tick = now
        if c.mode != was_mode and c.mode in ("AUTO.LAND", "AUTO.LOITER") and st is not None:
            self.auto.reset(st.p)
        for reason in getattr(self.backend, "crashes", ()):
            c.say(2, f"crash: {reason}"[:50])
            self.counters["crashes"] += 1
        if getattr(self.backend, "crashes", None):
            self.backend.crashes.clear()
        self.backend.set_armed(c.armed)
        if c.armed:
            if c.mode == "OFFBOARD" and c.sp is not None:
                self.backend.set_attitude(*c.sp)
            elif st is not None:
                self.backend.set_attitude(*self.auto.update(dt, st, land=c.mode == "AUTO.LAND"))
        for sev, text in c.texts:
            self.send(self.mod.MAVLink_statustext_message(sev, text.encode()[:50]))
            self.log(event="statustext", text=text)
        c.texts.clear()
        if (c.mode, c.armed) != self._prev_mode:
            self._prev_mode = (c.mode, c.armed)
            self.log(event="mode", mode=c.mode, armed=c.armed)
            self.next_t["HEARTBEAT"] = 0.0  # announce at once, as PX4 does on a mode change

    def send(self, msg: Any) -> None:
        self.link.send(msg)

    # ---- incoming ------------------------------------------------------------------------------
    def handle(self, m: Any, t: float) -> None:
        kind = m.get_type()
        if kind == "SET_ATTITUDE_TARGET":
            if m.target_system not in (0, self.args.sysid):
                return
            self.counters["sp_rx"] += 1
            self.on_attitude_target(m, t)
        elif kind == "COMMAND_LONG":
            if m.target_system not in (0, self.args.sysid):
                return
            self.counters["cmd_rx"] += 1
            self.on_command(m, t)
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
            if not self._warned_rates:
                self._warned_rates = True
                self.cmdr.say(4, "test vehicle: rate set points unsupported")
            return
        roll, pitch, yaw_sp = quat_to_euler(quat_ned_frd_to_enu_flu(m.q))
        st = self.backend.state()
        if mask & 4:  # yaw rate ignored: track the quaternion's heading
            yaw_rate = 2.0 * wrap_angle(yaw_sp - st.rpy[2]) if st is not None else 0.0
        else:
            yaw_rate = -m.body_yaw_rate  # FRD z down -> FLU z up
        prev = self.cmdr.sp
        thrust = (prev[0] if prev else 0.0) if mask & 64 else 100.0 * m.thrust
        self.cmdr.on_setpoint(now, (thrust, roll, pitch, yaw_rate))

    def ack(self, command: int, result: int) -> None:
        self.send(self.mod.MAVLink_command_ack_message(command, result, 0, 0, 0, 0))

    def on_command(self, m: Any, now: float) -> None:
        c, cmd = self.cmdr, m.command
        if cmd == CMD_ARM:
            forced = round(m.param2) == px4.FORCE_DISARM_MAGIC
            self.ack(cmd, c.arm(now, m.param1 > 0.5, forced))
        elif cmd == CMD_SET_MODE:
            self.ack(cmd, c.set_mode(now, px4.mode_from_command(m.param1, m.param2, m.param3)))
        elif cmd == CMD_SET_INTERVAL:
            name = self._msg_name(int(m.param1))
            if name is None or name not in self.streams:
                self.ack(cmd, RES_UNSUPPORTED)
                return
            iv = m.param2
            self.streams[name] = DEFAULT_STREAMS[name] if iv == 0 else 0.0 if iv < 0 else 1e6 / iv
            self.next_t[name] = 0.0
            self.ack(cmd, RES_ACCEPTED)
        elif cmd == CMD_REQUEST_MESSAGE:
            name = self._msg_name(int(m.param1))
            self.ack(cmd, RES_ACCEPTED if name in self.streams else RES_UNSUPPORTED)
            if name in self.streams:
                self.send_stream(name, now)
        elif cmd == px4.CMD_TEST_PUSH:
            f_enu = ned_to_enu((m.param1, m.param2, m.param3))
            ok = self.backend.push(f_enu, float(m.param4))
            self.log(event="push", force_enu=[round(float(x), 2) for x in f_enu], duration=m.param4, applied=ok)
            self.ack(cmd, RES_ACCEPTED if ok else RES_UNSUPPORTED)
        elif cmd == px4.CMD_TEST_STATS:
            self.ack(cmd, RES_ACCEPTED)
            for name, value in self.stats().items():
                self.send(self.mod.MAVLink_named_value_int_message(self.boot_ms(now), name.encode()[:10], int(value)))
        else:
            self.ack(cmd, RES_UNSUPPORTED)

    def stats(self) -> dict[str, int]:
        b = self.backend
        return {
            **self.counters,
            "badsig": int(self.link.rx_bad.get("signature", 0)),  # unsigned and wrongly signed frames refused
            "bad_data": int(sum(self.link.rx_bad.values())),
            "arm_cnt": self.cmdr.arm_count,
            "armed": int(self.cmdr.armed),
            "hil_rx": getattr(b, "sensor_rx", 0),
            "hil_gap": getattr(b, "sensor_gaps", 0),
        }

    def _msg_name(self, msg_id: int) -> str | None:
        cls = self.mod.mavlink_map.get(msg_id)
        return cls.msgname if cls is not None else None

    # ---- outgoing ------------------------------------------------------------------------------
    def telemetry(self, now: float) -> None:
        for name, hz in self.streams.items():
            if hz <= 0 or now < self.next_t[name]:
                continue
            nt = self.next_t[name] + 1.0 / hz
            self.next_t[name] = nt if nt > now - 1.0 / hz else now  # keep the grid; after a stall, restart it
            self.send_stream(name, now)

    def send_stream(self, name: str, now: float) -> None:
        c, mod = self.cmdr, self.mod
        if name == "HEARTBEAT":
            status = (
                MAV_STATE_CRITICAL if c.armed and c.mode != "OFFBOARD" else MAV_STATE_ACTIVE if c.armed else MAV_STATE_STANDBY
            )
            base = px4.base_mode_flags(c.mode, c.armed, self.backend.hil)
            self.send(
                mod.MAVLink_heartbeat_message(MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, base, px4.custom_mode(c.mode), status, 3)
            )
            return
        if name == "EXTENDED_SYS_STATE":
            self.send(mod.MAVLink_extended_sys_state_message(0, LANDED_ON_GROUND if c.landed else LANDED_IN_AIR))
            return
        if name == "SYS_STATUS":
            sensors = 0b1111111  # gyro, accel, mag, abs/diff pressure, gps, optical flow bits (present/enabled/healthy)
            self.send(mod.MAVLink_sys_status_message(sensors, sensors, sensors, 150, 16200, 1200, 90, 0, 0, 0, 0, 0, 0))
            return
        st = self.backend.state()
        if st is None:
            return
        if name == "ATTITUDE":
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


def build_parser(prog: str = "python -m tmdc_console.hil.vehicle") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description="A PX4-style MAVLink test vehicle (no hardware needed).")
    add_arguments(p)
    return p


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--link", required=True, help="link URL: udpin:/udpout:/tcp:/tcpin:HOST:PORT or /dev/ttyX")
    p.add_argument(
        "--mode", choices=("sim", "hil"), default="sim", help="sim: fly its own PyBullet vehicle; hil: run on HIL_SENSOR"
    )
    p.add_argument("--baud", type=int, default=921600)
    p.add_argument("--sysid", type=int, default=1)
    p.add_argument(
        "--vehicle", default="paper_quad", help="vehicle file (sim: what flies; hil: what the attitude loop is tuned for)"
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--signing-key", default=None, help="MAVLink 2 signing key file (unsigned frames are then refused)")
    p.add_argument("--offboard-timeout", type=float, default=px4.COM_OF_LOSS_T, help="COM_OF_LOSS_T (s)")
    p.add_argument("--loss-action", choices=("AUTO.LAND", "AUTO.LOITER", "DISARM"), default="AUTO.LAND")
    p.add_argument("--garbage-hz", type=float, default=0.0, help="test hook: random byte bursts per second on the link")


def run(args: argparse.Namespace) -> int:
    veh = TestVehicle(args)

    def _stop(*_: Any) -> None:
        veh.running = False

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    veh.run()
    return 0


def main(argv: list[str] | None = None) -> int:
    return run(build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())

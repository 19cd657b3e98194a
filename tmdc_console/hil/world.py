"""HIL simulation mode: the PyBullet vehicle is the world of a real flight controller.

The flight controller's firmware runs its own estimator and attitude loop on sensor data we
make from the simulation's ground truth, and its motor outputs drive the simulated rotors:

- out, every ``1/sensor_hz`` s (250 Hz): HIL_SENSOR (specific force and rates body FRD, mag,
  baro; all fields updated, ``id`` 0 = the primary IMU whose time PX4 takes as its clock);
  HIL_STATE_QUATERNION at ``state_hz`` and HIL_GPS at ``gps_hz`` (NED, about ``home``);
- in: HIL_ACTUATOR_CONTROLS, ``controls[motor_map[i]]`` in 0..1 = rotor i's share of its
  maximum thrust (PX4 SITL copies its actuator outputs, motors 0..1, zeros while disarmed).

Lockstep (PX4 docs, "Gazebo Classic > Lockstep"; SimulatorMavlink.cpp): when the vehicle's
HIL_ACTUATOR_CONTROLS carry ``HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP`` the world sends one
HIL_SENSOR, waits for the actuators that answer it (up to ``lockstep_timeout``), then steps
physics by one sensor period. Until the first answer it "freewheels" (streams without waiting),
as PX4 expects at start-up. The world is paced to the wall clock (x1), since the offboard side
(TMDC) and the vehicle's timeouts run on wall time.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any

import numpy as np

from ..core.frames import quat_to_matrix
from ..core.gains import GRAVITY
from ..estimation.vibration import RotorVibration
from ..loop.runner import apply_event
from ..plants.base import TruthState
from ..plants.pybullet_plant import PyBulletPlant, Workspace
from ..scenarios.model import Event
from ..vehicle import load_vehicle
from .frames import enu_to_ned, flu_to_frd, ned_to_geodetic, pressure_hpa, quat_enu_flu_to_ned_frd
from .profile import HilOptions
from .sensors import ImuModel

#: PX4 SITL's world: the ground and nothing else (the simulator's default workspace has a 2.5 m
#: ceiling, which a flight controller flying its own take-off to 2.5 m would hit at ~2.2 m)
OPEN_WORLD = Workspace(kind="open", ceiling=0.0, bounds=(1e9, 1e9, 1e9))
HIL_SENSOR_ALL_FIELDS = 0x1FFF  # acc, gyro, mag, abs/diff pressure, pressure_alt, temperature
LOCKSTEP_FLAG = 1  # HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP


def _unit(x: float) -> float:
    """An actuator output clamped to 0..1; NaN (or inf) is 0: a rotor never gets a non-finite force."""
    x = float(x)
    return min(max(x, 0.0), 1.0) if math.isfinite(x) else 0.0


class HilWorld:
    """A PyBullet vehicle fed by a flight controller's HIL_ACTUATOR_CONTROLS. Owned by a
    :class:`~.plant.MavlinkPlant` (``MavlinkPlant(profile, world=HilWorld(profile.hil))``),
    whose link it shares; runs its own thread."""

    def __init__(self, opts: HilOptions | None = None) -> None:
        self.opts = opts or HilOptions()
        spec = load_vehicle(self.opts.vehicle)
        self.spec = spec
        self.plant = PyBulletPlant(spec, workspace=OPEN_WORLD, seed=self.opts.seed)
        self.plant.open_loop_motors = [0.0, 0.0, 0.0, 0.0]  # the flight controller's motors, not the emulated FC's
        self.motor_map = tuple(self.opts.motor_map) if self.opts.motor_map else (0, 1, 2, 3)
        if sorted(self.motor_map) != list(range(len(self.motor_map))) or len(self.motor_map) != 4:
            raise ValueError(f"hil.motor_map must be a permutation of 0..3, got {self.motor_map}")
        vib = RotorVibration.for_vehicle(spec, np.random.default_rng((self.opts.seed, 17)))  # own stream: noise unchanged
        self.imu = ImuModel(np.random.default_rng(self.opts.seed + 17), vibration=vib)
        self._lock = threading.Lock()  # guards the PyBullet plant (physics thread vs truth()/push())
        self._cond = threading.Condition()
        self._owner: Any = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.t_sim = 0.0
        self.sensors_sent = self.gps_sent = self.state_sent = 0
        self.actuators_rx = self.matched = self.lockstep_timeouts = 0
        self.lockstep = False  # the vehicle's last actuator message had the LOCKSTEP flag
        self._controls: list[float] = [0.0] * 16
        self._last_act_us = -1
        self._sent_at_first: int | None = None

    # ---- wiring --------------------------------------------------------------------------------
    def attach(self, owner: Any) -> None:
        self._owner = owner

    def start(self) -> None:
        self._thread = threading.Thread(target=self._loop, name="hil-world", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        with self._cond:
            self._cond.notify_all()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        with self._lock:
            self.plant.close()

    # ---- called from other threads ---------------------------------------------------------
    def on_actuators(self, m: Any, t_rx: float) -> None:
        """HIL_ACTUATOR_CONTROLS from the link (the plant's I/O thread)."""
        with self._cond:
            self.actuators_rx += 1
            self._controls = list(m.controls)
            self.lockstep = bool(m.flags & LOCKSTEP_FLAG)
            if m.time_usec > self._last_act_us:  # one answer per sensor sample (PX4 echoes its time)
                if self.matched == 0:
                    self._sent_at_first = self.sensors_sent  # freewheeling ends with the first answer
                self.matched += 1
                self._last_act_us = m.time_usec
            self._cond.notify_all()

    def push(self, force: tuple[float, float, float], duration: float) -> None:
        """External force (N, world ENU) for ``duration`` s."""
        with self._lock:
            self.plant.push(force, duration)

    def apply(self, ev: Event) -> None:
        """A scenario event in this world (grasp, release, fan, gusts, battery, sensor, push):
        the simulator's own :func:`~tmdc_console.loop.runner.apply_event`, under the physics lock.
        ValueError if it cannot be (a rates event: the vehicle's loops are not the console's)."""
        if ev.kind == "rates":
            raise ValueError("a rates event changes the simulator's own loops: a HIL vehicle runs its own")
        with self._lock:
            apply_event(ev, self.plant)

    def truth(self) -> TruthState | None:
        with self._lock:
            if self.plant.client is None:
                return None
            return self.plant.truth()

    @property
    def crash(self) -> Any:
        return self.plant.crash

    def stats(self) -> dict[str, Any]:
        """Counters: HIL messages sent (``hil_sensor_answerable``: since the vehicle's first
        answer, i.e. after start-up freewheeling), actuator answers (one per sensor sample,
        by echoed time stamp), lockstep timeouts, simulated time (s), and the crash that ended
        the flight ("REASON at T s", plant time; None while there is none)."""
        with self._cond:  # one consistent snapshot (the counters move in two threads)
            return self._stats()

    def _stats(self) -> dict[str, Any]:
        first = self._sent_at_first
        return {
            "hil_sensor_answerable": 0 if first is None else self.sensors_sent - first + 1,
            "t_sim": self.t_sim,
            "hil_sensor": self.sensors_sent,
            "hil_gps": self.gps_sent,
            "hil_state_quaternion": self.state_sent,
            "hil_actuator_controls": self.actuators_rx,
            "answered": self.matched,
            "lockstep": self.lockstep,
            "lockstep_timeouts": self.lockstep_timeouts,
            "crash": None if (c := self.plant.crash) is None else f"{c.reason} at {c.t:.3f} s",
        }

    # ---- the world loop ----------------------------------------------------------------------
    def _loop(self) -> None:
        o = self.opts
        period = 1.0 / o.sensor_hz
        every_state = max(1, round(o.sensor_hz / o.state_hz))
        every_gps = max(1, round(o.sensor_hz / o.gps_hz))
        f_max = self.spec.rotors.max_thrust
        k = 0
        t_wall0 = time.monotonic()
        while not self._stop.is_set():
            k += 1
            self.t_sim = k * period
            t_us = int(round(self.t_sim * 1e6))  # strictly increasing: PX4 sets its clock from it
            with self._lock:
                tr = self.plant.truth()
                self.imu.vibration.amplitude = self.plant.vibration.amplitude  # the file's, or a sensor event's
                f, g = self.imu.sample(tr)
                mag = self.imu.mag(tr)
            self._send_sensor(t_us, tr, f, g, mag)
            if k % every_state == 0:
                self._send_state(t_us, tr)
            if k % every_gps == 0:
                self._send_gps(t_us, tr)
            self._await_actuators(t_us)
            with self._cond:
                c = self._controls
            motors = [f_max * _unit(c[self.motor_map[i]]) for i in range(4)]
            with self._lock:
                self.plant.open_loop_motors = motors
                self.plant.advance(self.plant.time + period)
            target = t_wall0 + k * period
            now = time.monotonic()
            if now < target:
                time.sleep(target - now)
            elif now - target > 0.5:  # stalled for long (debugger, SIGSTOP): resume, do not catch up
                t_wall0 = now - k * period

    def _await_actuators(self, t_us: int) -> None:
        if not (self.opts.lockstep and self.lockstep):
            return
        deadline = time.monotonic() + self.opts.lockstep_timeout
        with self._cond:
            while self._last_act_us < t_us and not self._stop.is_set():
                left = deadline - time.monotonic()
                if left <= 0:
                    self.lockstep_timeouts += 1
                    return
                self._cond.wait(left)

    def _send(self, msg: Any) -> None:
        if self._owner is not None:
            self._owner.send_message(msg)

    def _mod(self) -> Any:
        return self._owner.link.mod

    def _geo(self, tr: TruthState) -> tuple[float, float, float]:
        return ned_to_geodetic(enu_to_ned(tr.p), self.opts.home)

    def _send_sensor(self, t_us: int, tr: TruthState, f: np.ndarray, g: np.ndarray, mag: np.ndarray) -> None:
        alt = self.opts.home[2] + float(tr.p[2])
        msg = self._mod().MAVLink_hil_sensor_message(
            t_us, *map(float, f), *map(float, g), *map(float, mag), pressure_hpa(alt), 0.0, alt, 20.0, HIL_SENSOR_ALL_FIELDS, 0
        )
        with self._cond:
            self.sensors_sent += 1  # counted before it leaves, so an answer never outruns its count
        self._send(msg)

    def _send_state(self, t_us: int, tr: TruthState) -> None:
        q = quat_enu_flu_to_ned_frd(tr.quat)
        lat, lon, alt = self._geo(tr)
        v = enu_to_ned(tr.v) * 100.0
        w = flu_to_frd(tr.omega)
        acc_mg = flu_to_frd(quat_to_matrix(tr.quat).T @ (tr.a + (0.0, 0.0, GRAVITY))) / 9.80665e-3  # specific force, mG
        speed = int(min(np.linalg.norm(v), 65535))

        def i16(x: float) -> int:
            return int(max(-32768, min(32767, round(x))))

        msg = self._mod().MAVLink_hil_state_quaternion_message(
            t_us,
            [float(x) for x in q],
            *map(float, w),
            int(round(lat * 1e7)),
            int(round(lon * 1e7)),
            int(round(alt * 1000)),
            *(i16(x) for x in v),
            speed,
            speed,
            *(i16(x) for x in acc_mg),
        )
        self._send(msg)
        self.state_sent += 1

    def _send_gps(self, t_us: int, tr: TruthState) -> None:
        lat, lon, alt = self._geo(tr)
        v = enu_to_ned(tr.v) * 100.0
        gs = float(np.hypot(v[0], v[1]))
        msg = self._mod().MAVLink_hil_gps_message(
            t_us,
            3,
            int(round(lat * 1e7)),
            int(round(lon * 1e7)),
            int(round(alt * 1000)),
            30,
            40,
            int(gs),
            *(int(max(-32768, min(32767, round(x)))) for x in v),
            65535,
            12,
            0,
            0,
        )
        self._send(msg)
        self.gps_sent += 1

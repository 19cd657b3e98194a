"""The test vehicle's two backends: what flies (``sim``: its own PyBullet vehicle) or what its
attitude loop runs on (``hil``: the console's HIL_SENSOR / HIL_STATE_QUATERNION stream)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.frames import quat_to_euler
from ..core.gains import GRAVITY
from ..estimation.vibration import RotorVibration
from ..hil.frames import frd_to_flu, geodetic_to_ned, ned_to_enu, quat_mul, quat_ned_frd_to_enu_flu
from ..hil.sensors import ImuModel
from ..hil.world import OPEN_WORLD
from ..plants.flight_controller import FlightController
from ..plants.pybullet_plant import PyBulletPlant
from ..vehicle import VehicleSpec

CRASH_QUIET = 1.0  # s: a crash of the same kind within this of the last one is the same contact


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


class SimBackend:
    """Own PyBullet vehicle; its emulated flight controller takes the attitude set points."""

    hil = False

    def __init__(self, spec: VehicleSpec, seed: int) -> None:
        self.spec = spec
        # PX4 SITL's world: no ceiling, no walls, no workspace bounds (only the ground)
        self.plant = PyBulletPlant(spec, workspace=OPEN_WORLD, seed=seed)
        self.plant.fc.armed = False
        vib = RotorVibration.for_vehicle(spec, np.random.default_rng((seed, 101)))  # own stream: noise unchanged
        self.imu = ImuModel(np.random.default_rng(seed + 101), vibration=vib)
        self.rng = np.random.default_rng(seed + 202)
        self._t0: float | None = None
        self._f = np.array([0.0, 0.0, -GRAVITY])
        self._g = np.zeros(3)
        self.crashes: list[str] = []
        self._crash_last: dict[str, float] = {}  # kind -> plant time it was last seen

    def step(self, now: float) -> None:
        """Physics up to the wall clock; after a stall (SIGSTOP, a busy machine) resume without
        catching up, as a real vehicle's physics would not have paused."""
        pl = self.plant
        if self._t0 is None:
            self._t0 = now
        if pl.crash is not None:  # a hard touchdown: report it, but time goes on
            kind = pl.crash.reason.split(" at ")[0]
            last = self._crash_last.get(kind)
            if last is None or pl.time - last > CRASH_QUIET:  # one text per contact, not one per 5 ms check
                self.crashes.append(pl.crash.reason)
            self._crash_last[kind] = pl.time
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

    def rotor_thrust(self) -> list[float]:
        return list(self.plant.rotor_thrust)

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
        self._controls = [0.0] * 16

    def step(self, now: float) -> None:
        pass  # driven by HIL_SENSOR

    def on_state(self, m: Any) -> None:
        q = np.asarray(m.attitude_quaternion, dtype=float)
        if not (abs(m.lat) <= 900_000_000 and abs(m.lon) <= 1_800_000_000) or not np.all(np.isfinite(q)):
            return  # not a state: keep the last one
        nq = float(np.linalg.norm(q))
        if nq < 0.5:
            return
        lat, lon, alt = m.lat * 1e-7, m.lon * 1e-7, m.alt * 1e-3
        if self.home is None:
            self.home = (lat, lon, alt)  # local origin where the simulation starts (at rest)
        self.p = ned_to_enu(geodetic_to_ned(lat, lon, alt, self.home))
        self.v = ned_to_enu((m.vx * 0.01, m.vy * 0.01, m.vz * 0.01))
        self.q = quat_ned_frd_to_enu_flu(q / nq)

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
        f, g = np.array([m.xacc, m.yacc, m.zacc], dtype=float), np.array([m.xgyro, m.ygyro, m.zgyro], dtype=float)
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(g))):
            return t_us, list(self._controls)  # answer (lockstep waits for it) with the last outputs
        self._f, self._g = f, g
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
            for i, f_i in enumerate(motors):
                controls[i] = min(max(f_i / self.f_max, 0.0), 1.0)
        self._controls = controls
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

    def rotor_thrust(self) -> list[float]:
        return [c * self.f_max for c in self._controls[:4]]

    def close(self) -> None:
        pass

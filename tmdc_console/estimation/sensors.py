"""Simulated onboard sensors: an IMU, the flight controller's attitude, slow SLAM position.

Noise and biases are drawn from the generator the caller passes, so a seed fixes them. After
the biases, the noise is standard normals taken in order from blocks drawn ahead (a generator
gives the same sequence in one call as in many): accelerometer then gyro, attitude, position,
each scaled by its standard deviation -- the same numbers as one ``normal(0, sd, 3)`` per triple. Frames: IMU in body FLU and measures specific force (a
resting vehicle reads +g on z); position in the world frame (ENU), as the SLAM system reports
the body origin. Vectors in and out are 3 floats; rotations 9 floats, row-major, body to world.

Written in Cython's pure Python mode (see :mod:`tmdc_console.compiled`).
"""

from __future__ import annotations

from collections.abc import Sequence

import cython
import numpy as np

from ..core.gains import GRAVITY
from ..vehicle import Sensors

_BLOCK = 1024  # standard normals drawn at a time (about 8 s of an 80 Hz IMU's noise)


class SensorSuite:
    """Noise models with per-flight constant biases (drawn once at construction)."""

    def __init__(self, spec: Sensors, rng: np.random.Generator) -> None:
        self.spec = spec
        self.rng = rng
        self.accel_bias = rng.normal(0.0, spec.accel_bias, 3)
        self.gyro_bias = rng.normal(0.0, spec.gyro_bias, 3)
        self._ab = [float(x) for x in self.accel_bias]
        self._gb = [float(x) for x in self.gyro_bias]
        self.position_latency = spec.position_latency
        self.dropout_until = -1.0  # position samples lost until this time (s)
        self._noise: list[float] = []
        self._next = 0

    def _normals(self, n: int) -> list[float]:
        """The next ``n`` standard normals of the stream."""
        i = self._next
        if i + n > len(self._noise):
            self._noise = self._noise[i:] + self.rng.standard_normal(_BLOCK).tolist()
            i = 0
        self._next = i + n
        return self._noise[i : i + n]

    def imu(self, a_world: Sequence[float], omega_body: Sequence[float], r: Sequence[float]) -> tuple[tuple, tuple]:
        """(specific force in body FLU m/s^2, gyro rad/s) for the true acceleration (world,
        gravity removed), the true body rates and the body-to-world rotation ``r``."""
        ax: cython.double = a_world[0]
        ay: cython.double = a_world[1]
        az: cython.double = a_world[2] + GRAVITY
        sa: cython.double = self.spec.accel_noise
        sg: cython.double = self.spec.gyro_noise
        n = self._normals(6)
        ab = self._ab
        gb = self._gb
        acc = (
            (r[0] * ax + r[3] * ay + r[6] * az) + ab[0] + sa * n[0],
            (r[1] * ax + r[4] * ay + r[7] * az) + ab[1] + sa * n[1],
            (r[2] * ax + r[5] * ay + r[8] * az) + ab[2] + sa * n[2],
        )
        gyr = (omega_body[0] + gb[0] + sg * n[3], omega_body[1] + gb[1] + sg * n[4], omega_body[2] + gb[2] + sg * n[5])
        return acc, gyr

    def attitude(self, rpy: Sequence[float]) -> tuple[float, float, float]:
        """The flight controller's own attitude estimate (rad): truth plus small noise."""
        s: cython.double = self.spec.attitude_noise
        n = self._normals(3)
        return (rpy[0] + s * n[0], rpy[1] + s * n[1], rpy[2] + s * n[2])

    def position(self, p: Sequence[float], t: float) -> tuple[float, float, float] | None:
        """A SLAM fix (m, world) or None while a dropout lasts."""
        if t < self.dropout_until:
            return None
        s: cython.double = self.spec.position_noise
        n = self._normals(3)
        return (p[0] + s * n[0], p[1] + s * n[1], p[2] + s * n[2])

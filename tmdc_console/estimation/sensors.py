"""Simulated onboard sensors: an IMU, the flight controller's attitude, slow SLAM position.

Noise and biases are drawn from the generator the caller passes, so a seed fixes them.
Frames: IMU in body FLU and measures specific force (a resting vehicle reads +g on z);
position in the world frame (ENU), as the SLAM system reports the body origin.
"""

from __future__ import annotations

import numpy as np

from ..core.gains import GRAVITY
from ..vehicle import Sensors


class SensorSuite:
    """Noise models with per-flight constant biases (drawn once at construction)."""

    def __init__(self, spec: Sensors, rng: np.random.Generator) -> None:
        self.spec = spec
        self.rng = rng
        self.accel_bias = rng.normal(0.0, spec.accel_bias, 3)
        self.gyro_bias = rng.normal(0.0, spec.gyro_bias, 3)
        self.position_latency = spec.position_latency
        self.dropout_until = -1.0  # position samples lost until this time (s)

    def imu(self, a_world: np.ndarray, omega_body: np.ndarray, r_body_to_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(specific force in body FLU m/s^2, gyro rad/s) for the true acceleration and rates."""
        f_body = r_body_to_world.T @ (a_world + np.array([0.0, 0.0, GRAVITY]))
        acc = f_body + self.accel_bias + self.rng.normal(0.0, self.spec.accel_noise, 3)
        gyr = omega_body + self.gyro_bias + self.rng.normal(0.0, self.spec.gyro_noise, 3)
        return acc, gyr

    def attitude(self, rpy: tuple[float, float, float]) -> tuple[float, float, float]:
        """The flight controller's own attitude estimate (rad): truth plus small noise."""
        n = self.rng.normal(0.0, self.spec.attitude_noise, 3)
        return (rpy[0] + n[0], rpy[1] + n[1], rpy[2] + n[2])

    def position(self, p: np.ndarray, t: float) -> np.ndarray | None:
        """A SLAM fix (m, world) or None while a dropout lasts."""
        if t < self.dropout_until:
            return None
        return p + self.rng.normal(0.0, self.spec.position_noise, 3)

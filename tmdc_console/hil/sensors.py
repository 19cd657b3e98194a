"""Sensor readings made from a PyBullet vehicle's ground truth, in MAVLink's frames.

Used by the HIL world (HIL_SENSOR / HIL_GPS / HIL_STATE_QUATERNION to a flight controller) and
by the test vehicle's telemetry (HIGHRES_IMU). Like a real IMU's anti-aliasing, an accelerometer
sample is the mean acceleration since the previous sample (its delta-velocity), not one physics
step's, so ground-contact impulses average out.
"""

from __future__ import annotations

import numpy as np

from ..core.frames import quat_to_matrix
from ..estimation.vibration import RotorVibration
from ..plants.base import TruthState
from .frames import flu_to_frd, mag_frd, specific_force_frd


class ImuModel:
    """Accelerometer + gyro with white noise and a per-session constant bias (body FRD).

    accel_noise, accel_bias: m/s^2 (1-sigma); gyro_noise, gyro_bias: rad/s. The defaults are
    the simulated vehicle's (``sim/vehicles/paper_quad.yaml``). ``vibration``: the rotors'
    imbalance on the accelerometer, averaged over each sample window like the motion."""

    def __init__(
        self,
        rng: np.random.Generator,
        accel_noise: float = 0.08,
        accel_bias: float = 0.05,
        gyro_noise: float = 0.005,
        gyro_bias: float = 0.002,
        vibration: RotorVibration | None = None,
    ) -> None:
        self.rng = rng
        self.vibration = vibration
        self.accel_noise, self.gyro_noise = accel_noise, gyro_noise
        self.accel_bias = rng.normal(0.0, accel_bias, 3)
        self.gyro_bias = rng.normal(0.0, gyro_bias, 3)
        self._v: np.ndarray | None = None
        self._t = 0.0

    def sample(self, tr: TruthState) -> tuple[np.ndarray, np.ndarray]:
        """(specific force m/s^2, rates rad/s), both body FRD, for the truth at ``tr.t``."""
        span = 0.0 if self._v is None else tr.t - self._t
        a = np.asarray(tr.a, dtype=float) if span <= 0 else (tr.v - self._v) / span
        self._v, self._t = np.array(tr.v, dtype=float), tr.t
        f = specific_force_frd(a, tr.quat) + self.accel_bias + self.rng.normal(0.0, self.accel_noise, 3)
        vib = self.vibration
        if vib is not None and vib.amplitude > 0 and span > 0:
            f = f + flu_to_frd(vib.window_mean(tr.rotor_thrust, span))
        g = flu_to_frd(tr.omega) + self.gyro_bias + self.rng.normal(0.0, self.gyro_noise, 3)
        return f, g

    def mag(self, tr: TruthState) -> np.ndarray:
        """Magnetometer (gauss, body FRD) with 2 mG noise."""
        return mag_frd(quat_to_matrix(tr.quat)) + self.rng.normal(0.0, 0.002, 3)

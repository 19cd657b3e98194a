"""A vehicle file's rotor vibration reaches the flight controller's IMU in HIL too (HIL_SENSOR and
the test vehicle's HIGHRES_IMU are made by the same IMU model), not only the console's own EKF."""

from __future__ import annotations

import numpy as np

from tmdc_console.core.gains import GRAVITY
from tmdc_console.estimation.vibration import RotorVibration
from tmdc_console.hil.sensors import ImuModel
from tmdc_console.plants.pybullet_plant import PyBulletPlant
from tmdc_console.vehicle import load_vehicle


def imu_x_rms(vibration: float, sensor_hz: float = 250.0, seconds: float = 2.0) -> float:
    base = load_vehicle("paper_quad")
    spec = base.model_copy(update={"sensors": base.sensors.model_copy(update={"vibration": vibration})})
    plant = PyBulletPlant(spec, seed=3)
    try:
        plant.reset(start=(0.0, 0.0, 1.0))
        plant.fc.set_command(100 * spec.mass * GRAVITY / spec.max_total_thrust, 0.0, 0.0, 0.0)
        plant.advance(0.5)  # rotors up to speed
        imu = ImuModel(np.random.default_rng(0), vibration=RotorVibration.for_vehicle(spec, np.random.default_rng(1)))
        samples = []
        for k in range(int(seconds * sensor_hz)):
            plant.advance(0.5 + (k + 1) / sensor_hz)
            samples.append(imu.sample(plant.truth())[0])
        return float(np.asarray(samples)[:, 0].std())
    finally:
        plant.close()


def test_the_hil_imu_shakes_with_the_vehicle_files_rotor_vibration():
    quiet, shaken = imu_x_rms(0.0), imu_x_rms(4.0)
    print(f"\nHIL IMU x at 250 Hz, open-loop hover: {quiet:.3f} m/s^2 RMS balanced, {shaken:.3f} with 4 m/s^2 rotors")
    # at 250 Hz a 4 ms window keeps most of a 65 Hz vibration: about 4 x 0.87 / sqrt(2) per rotor
    assert shaken > 10 * quiet
    assert 1.0 < shaken < 8.0

"""Small plants for core tests: the demo's vertical point mass and a planar tilt-driven mass.

They stand in for "a user's own simulator": the controller is never told their mass.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tmdc_console.core import Estimate
from tmdc_console.core.frames import euler_to_matrix
from tmdc_console.core.gains import GRAVITY as G
from tmdc_console.demo import VerticalPointMass, fly


@dataclass
class PlanarTiltMass:
    """A mass in the horizontal plane whose acceleration is g * tan(tilt) along the tilt.

    Attitude follows the command with a first-order lag; yaw is fixed. Checks DMC's signs by
    physics (z_B pointing toward +x accelerates toward +x), not by reading the code.
    """

    yaw: float = 0.0
    att_tau: float = 0.05
    roll: float = 0.0
    pitch: float = 0.0
    p: np.ndarray = field(default_factory=lambda: np.zeros(3))
    v: np.ndarray = field(default_factory=lambda: np.zeros(3))
    a: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def step(self, roll_sp: float, pitch_sp: float, dt: float) -> None:
        k = dt / (self.att_tau + dt)
        self.roll += (roll_sp - self.roll) * k
        self.pitch += (pitch_sp - self.pitch) * k
        z_b = euler_to_matrix(self.roll, self.pitch, self.yaw)[:, 2]
        # thrust balances gravity vertically; its horizontal part accelerates the mass
        self.a = np.array([z_b[0], z_b[1], 0.0]) * G / z_b[2]
        self.v = self.v + self.a * dt
        self.p = self.p + self.v * dt

    def estimate(self, t: float, z: float = 0.5) -> Estimate:
        return Estimate(t=t, p=(self.p[0], self.p[1], z), v=self.v, a=self.a, roll=self.roll, pitch=self.pitch, yaw=self.yaw)


__all__ = ["G", "PlanarTiltMass", "VerticalPointMass", "fly"]

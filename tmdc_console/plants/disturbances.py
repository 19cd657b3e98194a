"""External forces the scenarios inject: pushes, an overhead fan, wind gusts (N, world frame)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


class GaussMarkov:
    """A first-order Gauss-Markov process per axis: the time-domain form of the Dryden
    longitudinal gust filter H(s) = sigma sqrt(2 tau) / (1 + tau s), sampled exactly.

    rms: stationary standard deviation per axis (N). tau: correlation time (s).
    """

    def __init__(self, rms: np.ndarray | float, tau: float, rng: np.random.Generator) -> None:
        self.rms = np.broadcast_to(np.asarray(rms, dtype=float), (3,)).copy()
        self.tau = max(tau, 1e-3)
        self.rng = rng
        self.x = self.rng.normal(0.0, 1.0, 3) * self.rms
        self._dt = -1.0

    def step(self, dt: float) -> np.ndarray:
        if dt != self._dt:
            self._phi = math.exp(-dt / self.tau)
            self._s = math.sqrt(1.0 - self._phi**2)
            self._dt = dt
        self.x = self._phi * self.x + self._s * self.rms * self.rng.normal(0.0, 1.0, 3)
        return self.x


@dataclass
class Push:
    """A constant force (N, world) from ``start`` for ``duration`` seconds."""

    force: np.ndarray
    start: float
    duration: float

    def active(self, t: float) -> bool:
        return self.start <= t < self.start + self.duration


class Fan:
    """An overhead fan blowing down on a vertical cylinder of air.

    Inside the cylinder (centre xy, radius, up to the fan) the vehicle is pushed down with
    ``strength`` N on average plus turbulence; the force fades over ``edge`` m at the rim.
    """

    def __init__(
        self,
        center: tuple[float, float],
        radius: float,
        strength: float,
        turbulence: float,
        rng: np.random.Generator,
        edge: float = 0.3,
        height: float = 2.4,
    ) -> None:
        self.center = np.asarray(center, dtype=float)
        self.radius, self.strength, self.edge, self.height = radius, strength, edge, height
        self.turb = GaussMarkov(np.array([0.3, 0.3, 1.0]) * turbulence, 0.25, rng)
        self.on = True

    def weight(self, p: np.ndarray) -> float:
        """0 outside, 1 well inside the jet."""
        if not self.on or p[2] > self.height:
            return 0.0
        r = math.hypot(p[0] - self.center[0], p[1] - self.center[1])
        if r >= self.radius + self.edge:
            return 0.0
        if r <= self.radius:
            return 1.0
        return 1.0 - (r - self.radius) / self.edge

    def force(self, p: np.ndarray, dt: float) -> np.ndarray:
        turb = self.turb.step(dt)
        w = self.weight(p)
        if w == 0.0:
            return np.zeros(3)
        return w * (np.array([0.0, 0.0, -self.strength]) + turb)


def ground_effect_factor(height: float, radius: float) -> float:
    """Cheeseman-Bennett: T_IGE / T_OGE = 1 / (1 - (R / 4h)^2), for rotor height h (m).

    Capped at h = R/2 (factor 4/3), below which the formula is no longer physical.
    """
    h = max(height, 0.5 * radius)
    return 1.0 / (1.0 - (radius / (4.0 * h)) ** 2)

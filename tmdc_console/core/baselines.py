"""The thrust laws the paper compares TMAF against, on the same interface as :class:`TmafLaw`.

- DA, direct acceleration feedback (Hamandi, Tognon, Franchi, ICRA 2020):
  f = mu (a* + g e_z) + lambda * integral(e_a dt), with an optional low-lag accelerometer filter.
- MI, model inversion: f = m_nominal (a* + g e_z), converted to % with the nominal max thrust.

Both return a force vector in % of max thrust (world frame). Under DMC only its z is used.
"""

from __future__ import annotations

import numpy as np

from .filters import LowPass
from .gains import GRAVITY, Gains

E_Z = np.array([0.0, 0.0, 1.0])


class DaLaw:
    """DA: a PI on the acceleration error with gravity compensation."""

    name = "da"

    def __init__(self, axes: int, gains: Gains) -> None:
        self.axes = axes
        self.integral = np.zeros(3)
        self.lowpass = LowPass(3, gains.da.accel_cutoff_hz)
        self.last_e = np.zeros(3)
        self.last_step = np.zeros(3)
        self._last_f = np.zeros(3)

    def reset(self, gains: Gains) -> None:
        self.integral = np.zeros(3)
        self.lowpass.reset()
        self.last_step = np.zeros(3)
        self._last_f = np.zeros(3)

    def _feedforward(self, q: np.ndarray, gains: Gains) -> np.ndarray:
        return gains.da.mu * (q + GRAVITY * E_Z)

    def seed(self, force: np.ndarray, q: np.ndarray, gains: Gains) -> np.ndarray:
        """Bumpless start: set the integral so that the output equals ``force`` (%)."""
        force, q = np.asarray(force, dtype=float), np.asarray(q, dtype=float)
        lim = gains.da.integral_max
        self.integral = np.clip(force - self._feedforward(q, gains), -lim, lim)
        if self.axes == 1:
            self.integral[:2] = 0.0
        self._last_f = self._feedforward(q, gains) + self.integral
        return np.zeros(3)

    def retune(self, old: Gains, new: Gains, q: np.ndarray) -> None:
        """Absorb a change of mu into the integral (no thrust step on a gain change)."""
        delta = (old.da.mu - new.da.mu) * (np.asarray(q, dtype=float) + GRAVITY * E_Z)
        lim = new.da.integral_max
        self.integral = np.clip(self.integral + delta, -lim, lim)
        if self.axes == 1:
            self.integral[:2] = 0.0

    def tick(self, q: np.ndarray, a: np.ndarray, dt: float, gains: Gains, fz_max: float, spool: bool) -> np.ndarray:
        d = gains.da
        if gains.options.da_accel_filter:
            self.lowpass.cutoff_hz = d.accel_cutoff_hz
            a = self.lowpass(a, dt)
        q, a = np.asarray(q, dtype=float), np.asarray(a, dtype=float)
        e = q - a
        inc = np.array(gains.vectors.lam) * e * dt
        if self.axes == 1 or spool:
            inc[:2] = 0.0
        ff = self._feedforward(q, gains)
        integral = np.minimum(np.maximum(self.integral + inc, -d.integral_max), d.integral_max)
        # Anti-windup: stop integrating upward at the thrust ceiling, downward at the floor.
        fz = ff[2] + integral[2]
        if (fz > fz_max and inc[2] > 0) or (fz < gains.limits.thrust_min and inc[2] < 0):
            integral[2] = self.integral[2]
        self.integral = integral
        f = ff + self.integral
        if self.axes == 1:
            f[:2] = 0.0
        f[2] = min(max(f[2], gains.limits.thrust_min), fz_max)
        self.last_e, self.last_step, self._last_f = e, f - self._last_f, f
        return f


class MiLaw:
    """MI: the classic open-loop model inversion with a nominal mass and max thrust."""

    name = "mi"

    def __init__(self, axes: int, gains: Gains) -> None:
        self.axes = axes
        self.last_e = np.zeros(3)
        self.last_step = np.zeros(3)
        self._last_f = np.zeros(3)

    def reset(self, gains: Gains) -> None:
        self.last_step = np.zeros(3)
        self._last_f = np.zeros(3)

    def _force(self, q: np.ndarray, gains: Gains) -> np.ndarray:
        return 100.0 * gains.mi.mass * (q + GRAVITY * E_Z) / gains.mi.thrust_max

    def seed(self, force: np.ndarray, q: np.ndarray, gains: Gains) -> np.ndarray:
        """MI has no state: return the change of a* (m/s^2) that would make it output ``force``.

        The controller shifts the velocity loop's integral by that much (bumpless transfer).
        """
        force, q = np.asarray(force, dtype=float), np.asarray(q, dtype=float)
        q_needed = force * gains.mi.thrust_max / (100.0 * gains.mi.mass) - GRAVITY * E_Z
        shift = q_needed - q
        if self.axes == 1:
            shift[:2] = 0.0
        self._last_f = force.copy()
        return shift

    def tick(self, q: np.ndarray, a: np.ndarray, dt: float, gains: Gains, fz_max: float, spool: bool) -> np.ndarray:
        q, a = np.asarray(q, dtype=float), np.asarray(a, dtype=float)
        f = self._force(q, gains)
        if self.axes == 1:
            f[:2] = 0.0
        f[2] = min(max(f[2], gains.limits.thrust_min), fz_max)
        self.last_e, self.last_step, self._last_f = q - a, f - self._last_f, f
        return f

"""Filters the controller's derivative terms and DA's accelerometer input pass through."""

from __future__ import annotations

import math

import numpy as np


def cosine_weights(window: int = 4, zeta_m_deg: float = 80.0) -> np.ndarray:
    """The paper's weights w_i = cos(i * zeta), zeta = zeta_m / window, i = 0 the newest.

    Normalised to sum to one. With the defaults: cos(0, 20, 40, 60 deg) / 3.206.
    """
    if window < 1:
        raise ValueError(f"filter window must be >= 1 sample, got {window}")
    zeta = math.radians(zeta_m_deg) / window
    w = np.cos(np.arange(window) * zeta)
    return w / w.sum()


class CosineAverage:
    """Cosine-weighted moving average over the last ``window`` samples of a vector signal.

    Before the window has filled, the weights of the samples present are renormalised, so
    the first output equals the first input (no start-up transient towards zero).
    """

    def __init__(self, dim: int, window: int = 4, zeta_m_deg: float = 80.0) -> None:
        self.dim = dim
        self._ring = np.zeros((0, dim))
        self._n = 0
        self.configure(window, zeta_m_deg)

    def configure(self, window: int, zeta_m_deg: float) -> None:
        """Change the window or spread; keeps the newest samples that still fit."""
        self.window = int(window)
        w = cosine_weights(self.window, zeta_m_deg)
        # weights for a partly filled window, renormalised once here rather than per sample
        self._w_by_n = [w[:n] / w[:n].sum() for n in range(1, self.window + 1)]
        ring = np.zeros((self.window, self.dim))
        keep = min(self._n, self.window)
        ring[:keep] = self._ring[:keep]
        self._ring, self._n = ring, keep

    def reset(self) -> None:
        """Forget every sample."""
        self._n = 0

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Push a sample (newest) and return the weighted average."""
        ring = self._ring
        ring[1:] = ring[:-1]  # row 0 is the newest sample and takes w[0]
        ring[0] = x
        if self._n < self.window:
            self._n += 1
        return self._w_by_n[self._n - 1] @ ring[: self._n]


class BackwardDerivative:
    """Euler backward difference (x_k - x_{k-1}) / dt, then the cosine average.

    dt (s) comes from the caller's timestamps. The first sample has no predecessor: it gives
    a zero derivative and does not enter the average (no artificial zero in the window).
    """

    def __init__(self, dim: int, window: int = 4, zeta_m_deg: float = 80.0) -> None:
        self.avg = CosineAverage(dim, window, zeta_m_deg)
        self._prev: np.ndarray | None = None

    def reset(self, x: np.ndarray | None = None) -> None:
        """Restart; ``x`` (if given) becomes the previous sample, so the next output is small."""
        self.avg.reset()
        self._prev = None if x is None else np.asarray(x, dtype=float).copy()

    def __call__(self, x: np.ndarray, dt: float) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if self._prev is None:
            self._prev = x.copy()
            return np.zeros_like(x)
        d = (x - self._prev) / dt
        self._prev = x.copy()
        return self.avg(d)


class LowPass:
    """First-order low-pass, discretised with the sample's own dt (s): cut-off in Hz."""

    def __init__(self, dim: int, cutoff_hz: float) -> None:
        self.dim = dim
        self.cutoff_hz = cutoff_hz
        self._y: np.ndarray | None = None

    def reset(self) -> None:
        self._y = None

    def __call__(self, x: np.ndarray, dt: float) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if self._y is None:
            self._y = x.copy()
            return self._y.copy()
        tau = 1.0 / (2.0 * math.pi * self.cutoff_hz)
        k = dt / (tau + dt)
        self._y = self._y + k * (x - self._y)
        return self._y.copy()

"""Filters the controller's derivative terms and DA's accelerometer input pass through."""

from __future__ import annotations

import math
from collections.abc import Sequence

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


def pairwise_sum(terms: list[float]) -> float:
    """Sum of ``terms`` in pairs, (t0 + t1) + (t2 + t3) ...: the order in which numpy's matrix
    product summed a window of vector samples when the filter ran on arrays -- kept so every
    recorded result reproduces to the last bit."""
    while len(terms) > 1:
        n = len(terms)
        terms = [terms[i] + terms[i + 1] if i + 1 < n else terms[i] for i in range(0, n, 2)]
    return terms[0]


class CosineAverage:
    """Cosine-weighted moving average over the last ``window`` samples of a vector signal.

    Before the window has filled, the weights of the samples present are renormalised, so
    the first output equals the first input (no start-up transient towards zero). Samples and
    outputs are lists of ``dim`` Python floats (any sequence is taken): the controller's
    vectors have three components, where numpy's per-call overhead would outweigh the work.
    """

    def __init__(self, dim: int, window: int = 4, zeta_m_deg: float = 80.0) -> None:
        self.dim = dim
        self._ring: list[list[float]] = []  # newest sample first
        self.configure(window, zeta_m_deg)

    def configure(self, window: int, zeta_m_deg: float) -> None:
        """Change the window or spread; keeps the newest samples that still fit."""
        self.window = int(window)
        w = cosine_weights(self.window, zeta_m_deg)
        # weights for a partly filled window, renormalised once here rather than per sample
        self._w_by_n = [(w[:n] / w[:n].sum()).tolist() for n in range(1, self.window + 1)]
        del self._ring[self.window :]

    def reset(self) -> None:
        """Forget every sample."""
        self._ring = []

    def __call__(self, x: Sequence[float]) -> list[float]:
        """Push a sample (newest) and return the weighted average."""
        ring = self._ring
        ring.insert(0, [float(v) for v in x])  # row 0 is the newest sample and takes w[0]
        if len(ring) > self.window:
            ring.pop()
        w = self._w_by_n[len(ring) - 1]
        if self.dim == 1:  # a scalar signal was a plain dot product in numpy: summed in order
            total = 0.0
            for wk, r in zip(w, ring, strict=True):
                total += wk * r[0]
            return [total]
        if len(ring) == 4:  # the paper's window, unrolled
            r0, r1, r2, r3 = ring
            w0, w1, w2, w3 = w
            return [(w0 * r0[i] + w1 * r1[i]) + (w2 * r2[i] + w3 * r3[i]) for i in range(self.dim)]
        return [pairwise_sum([wk * r[i] for wk, r in zip(w, ring, strict=True)]) for i in range(self.dim)]


class BackwardDerivative:
    """Euler backward difference (x_k - x_{k-1}) / dt, then the cosine average.

    dt (s) comes from the caller's timestamps. The first sample has no predecessor: it gives
    a zero derivative and does not enter the average (no artificial zero in the window).
    Samples and outputs: sequences of floats, lists out.
    """

    def __init__(self, dim: int, window: int = 4, zeta_m_deg: float = 80.0) -> None:
        self.avg = CosineAverage(dim, window, zeta_m_deg)
        self._prev: list[float] | None = None

    def reset(self, x: Sequence[float] | None = None) -> None:
        """Restart; ``x`` (if given) becomes the previous sample, so the next output is small."""
        self.avg.reset()
        self._prev = None if x is None else [float(v) for v in x]

    def __call__(self, x: Sequence[float], dt: float) -> list[float]:
        x = [float(v) for v in x]
        prev = self._prev
        self._prev = x
        if prev is None:
            return [0.0] * len(x)
        return self.avg([(xi - pi) / dt for xi, pi in zip(x, prev, strict=True)])


class LowPass:
    """First-order low-pass, discretised with the sample's own dt (s): cut-off in Hz.
    Samples and outputs: sequences of floats, lists out."""

    def __init__(self, dim: int, cutoff_hz: float) -> None:
        self.dim = dim
        self.cutoff_hz = cutoff_hz
        self._y: list[float] | None = None

    def reset(self) -> None:
        self._y = None

    def __call__(self, x: Sequence[float], dt: float) -> list[float]:
        x = [float(v) for v in x]
        if self._y is None:
            self._y = x
            return list(x)
        tau = 1.0 / (2.0 * math.pi * self.cutoff_hz)
        k = dt / (tau + dt)
        self._y = [y + k * (xi - y) for y, xi in zip(self._y, x, strict=True)]
        return list(self._y)

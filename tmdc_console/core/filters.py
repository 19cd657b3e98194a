"""Filters the controller's derivative terms and DA's accelerometer input pass through."""

from __future__ import annotations

import math
from collections.abc import Sequence

import cython
import numpy as np

MAX_DIM = 3  #: components of a filtered vector
MAX_WINDOW = 8  #: samples in the cosine window (the gain's upper bound)


def cosine_weights(window: int = 4, zeta_m_deg: float = 80.0) -> np.ndarray:
    """The paper's weights w_i = cos(i * zeta), zeta = zeta_m / window, i = 0 the newest.

    Normalised to sum to one. With the defaults: cos(0, 20, 40, 60 deg) / 3.206.
    """
    if window < 1:
        raise ValueError(f"filter window must be >= 1 sample, got {window}")
    zeta = math.radians(zeta_m_deg) / window
    w = np.cos(np.arange(window) * zeta)
    return w / w.sum()


@cython.cclass
class CosineAverage:
    """Cosine-weighted moving average over the last ``window`` samples of a vector signal.

    Before the window has filled, the weights of the samples present are renormalised, so
    the first output equals the first input (no start-up transient towards zero). Samples are
    sequences of ``dim`` floats (dim <= 3), outputs lists of Python floats.

    The sums run in the order numpy's matrix product used when the filter ran on arrays --
    pairwise, (t0 + t1) + (t2 + t3), for vectors; in sequence for a scalar signal -- so every
    recorded result reproduces to the last bit.
    """

    dim = cython.declare(cython.int, visibility="readonly")
    window = cython.declare(cython.int, visibility="readonly")
    _n = cython.declare(cython.int)  # samples held
    _w: cython.double[64]  # row n-1 (offset 8 (n-1)): the weights for n samples held
    _ring: cython.double[24]  # sample j (0 = newest) at offset 3 j
    _out: cython.double[3]

    def __init__(self, dim: int, window: int = 4, zeta_m_deg: float = 80.0) -> None:
        if not 1 <= dim <= MAX_DIM:
            raise ValueError(f"a filtered vector has 1 to {MAX_DIM} components, got {dim}")
        self.dim = dim
        self._n = 0
        self._w = [0.0] * 64
        self._ring = [0.0] * 24
        self._out = [0.0, 0.0, 0.0]
        self.configure(window, zeta_m_deg)

    def configure(self, window: int, zeta_m_deg: float) -> None:
        """Change the window or spread; keeps the newest samples that still fit."""
        if not 1 <= int(window) <= MAX_WINDOW:
            raise ValueError(f"filter window must be 1 to {MAX_WINDOW} samples, got {window}")
        self.window = int(window)
        w = cosine_weights(self.window, zeta_m_deg)
        # weights for a partly filled window, renormalised once here rather than per sample
        for n in range(1, self.window + 1):
            wn = (w[:n] / w[:n].sum()).tolist()
            for j in range(n):
                self._w[8 * (n - 1) + j] = wn[j]
        self._n = min(self._n, self.window)

    def reset(self) -> None:
        """Forget every sample."""
        self._n = 0

    @cython.cfunc
    def _push(self) -> cython.void:
        """Average after the sample written at ring[0..dim) (the older ones already shifted)."""
        i: cython.int
        j: cython.int
        k: cython.int
        m: cython.int
        n: cython.int = self._n
        base: cython.int = 8 * (n - 1)
        total: cython.double
        t: cython.double[8] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        if self.dim == 1:
            total = 0.0
            for j in range(n):
                total += self._w[base + j] * self._ring[3 * j]
            self._out[0] = total
            return
        for i in range(self.dim):
            for j in range(n):
                t[j] = self._w[base + j] * self._ring[3 * j + i]
            m = n
            while m > 1:
                k = 0
                for j in range(0, m - 1, 2):
                    t[k] = t[j] + t[j + 1]
                    k += 1
                if m % 2 == 1:
                    t[k] = t[m - 1]
                    k += 1
                m = k
            self._out[i] = t[0]

    @cython.cfunc
    def _shift_in(self, x0: cython.double, x1: cython.double, x2: cython.double) -> cython.void:
        j: cython.int
        if self._n < self.window:
            self._n += 1
        for j in range(3 * (self._n - 1) - 1, -1, -1):  # row 0 is the newest sample and takes w[0]
            self._ring[j + 3] = self._ring[j]
        self._ring[0] = x0
        self._ring[1] = x1
        self._ring[2] = x2
        self._push()

    def __call__(self, x: Sequence[float]) -> list[float]:
        """Push a sample (newest) and return the weighted average."""
        d: cython.int = self.dim
        self._shift_in(x[0], x[1] if d > 1 else 0.0, x[2] if d > 2 else 0.0)
        return [self._out[i] for i in range(d)]


@cython.cclass
class BackwardDerivative:
    """Euler backward difference (x_k - x_{k-1}) / dt, then the cosine average.

    dt (s) comes from the caller's timestamps. The first sample has no predecessor: it gives
    a zero derivative and does not enter the average (no artificial zero in the window).
    Samples: sequences of floats; outputs: lists.
    """

    avg = cython.declare(CosineAverage, visibility="readonly")
    _has_prev = cython.declare(cython.bint)
    _prev: cython.double[3]

    def __init__(self, dim: int, window: int = 4, zeta_m_deg: float = 80.0) -> None:
        self.avg = CosineAverage(dim, window, zeta_m_deg)
        self._has_prev = False
        self._prev = [0.0, 0.0, 0.0]

    def reset(self, x: Sequence[float] | None = None) -> None:
        """Restart; ``x`` (if given) becomes the previous sample, so the next output is small."""
        self.avg.reset()
        self._has_prev = x is not None
        if x is not None:
            for i in range(self.avg.dim):
                self._prev[i] = float(x[i])

    @cython.cfunc
    def _step(self, x0: cython.double, x1: cython.double, x2: cython.double, dt: cython.double) -> cython.bint:
        """One sample (unused components 0); False (zero derivative) for the first one, else
        the average is in ``self.avg._out``."""
        if not self._has_prev:
            self._prev[0], self._prev[1], self._prev[2] = x0, x1, x2
            self._has_prev = True
            return False
        d0: cython.double = (x0 - self._prev[0]) / dt
        d1: cython.double = (x1 - self._prev[1]) / dt
        d2: cython.double = (x2 - self._prev[2]) / dt
        self._prev[0], self._prev[1], self._prev[2] = x0, x1, x2
        self.avg._shift_in(d0, d1, d2)  # noqa: SLF001 - a cdef member of a class in this compiled module, read directly in C
        return True

    def __call__(self, x: Sequence[float], dt: float) -> list[float]:
        d: cython.int = self.avg.dim
        if not self._step(x[0], x[1] if d > 1 else 0.0, x[2] if d > 2 else 0.0, dt):
            return [0.0] * d
        return [self.avg._out[i] for i in range(d)]  # noqa: SLF001 - a cdef member of a class in this compiled module, read directly in C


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

"""Small numpy filters for the detectors: run-length runs, centred moving averages, rolling medians.

Plain numpy on purpose: reading and reviewing a log must not pay scipy's import (about a second
for ``scipy.ndimage`` or ``scipy.signal`` on a small machine) for a few moving windows.
Edges repeat the first/last sample (scipy's ``mode="nearest"``); NaN gaps are bridged linearly.
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

_BLOCK = 32768  # rows per median call: np.median copies its windows


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) index pairs, end exclusive, of the True runs of ``mask``."""
    if not len(mask):
        return []
    d = np.diff(np.r_[0, np.asarray(mask, dtype=np.int8), 0])
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(), strict=True))


def fill_gaps(x: np.ndarray) -> np.ndarray:
    """``x`` (N,) or (N,k) with NaNs bridged linearly per column (all-NaN columns stay NaN)."""
    x = np.asarray(x, dtype=float)
    two = x.reshape(len(x), -1).copy()
    idx = np.arange(len(x))
    for k in range(two.shape[1]):
        good = np.isfinite(two[:, k])
        if good.any() and not good.all():
            two[:, k] = np.interp(idx, idx[good], two[good, k])
    return two.reshape(x.shape)


def moving_average(x: np.ndarray, n: int) -> np.ndarray:
    """Centred mean over ``n`` samples (made odd), along the first axis, NaNs bridged first."""
    x = fill_gaps(x)
    n = max(int(n), 1) | 1
    if n == 1 or len(x) == 0:
        return x
    h = n // 2
    pad = np.concatenate([np.repeat(x[:1], h, axis=0), x, np.repeat(x[-1:], h, axis=0)])
    c = np.cumsum(pad, axis=0, dtype=float)
    c = np.concatenate([np.zeros((1, *x.shape[1:])), c])
    return (c[n:] - c[:-n]) / n


def rolling_median(x: np.ndarray, n: int, step: int = 1) -> np.ndarray:
    """Centred median over ``n`` samples (made odd) of (N,) or (N,k) ``x``; with ``step`` > 1 the
    medians are taken on every ``step``-th sample (over ``n // step`` of them) and interpolated
    back: a cheap baseline for windows much longer than the signal's detail."""
    x = fill_gaps(x)
    if len(x) == 0:
        return x
    two = x.reshape(len(x), -1)
    step = max(int(step), 1)
    idx = np.arange(0, len(x), step)
    m = max(int(n) // step, 1) | 1
    sub = two[idx]
    h = m // 2
    pad = np.concatenate([np.repeat(sub[:1], h, axis=0), sub, np.repeat(sub[-1:], h, axis=0)])
    win = sliding_window_view(pad, m, axis=0)
    med = np.concatenate([np.median(win[i : i + _BLOCK], axis=-1) for i in range(0, len(win), _BLOCK)])
    if step == 1:
        return med.reshape(x.shape)
    out = np.column_stack([np.interp(np.arange(len(x)), idx, med[:, k]) for k in range(med.shape[1])])
    return out.reshape(x.shape)


def mad_sigma(x: np.ndarray) -> float:
    """A robust standard deviation: 1.4826 x the median absolute deviation (0 if empty)."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(1.4826 * np.median(np.abs(x - np.median(x)))) if x.size else 0.0

"""A fixed-size ring of telemetry rows, written by the loop thread, read by any number of
publishers (plots, websocket clients) without ever blocking the writer for long."""

from __future__ import annotations

import threading

import numpy as np

#: One row per controller call. Units: s, m, m/s, %, m/s^2, rad, deg. ``t`` is the sim clock,
#: ``t_flight`` the same instant counted from the latest arming (NaN before the first).
FIELDS: tuple[str, ...] = (
    "t",
    "x",
    "y",
    "z",
    "x_sp",
    "y_sp",
    "z_sp",
    "vz",
    "z_est",
    "thrust",
    "gamma",
    "d_gamma",
    "e_a",
    "a_sp_z",
    "roll",
    "pitch",
    "yaw",
    "roll_cmd",
    "pitch_cmd",
    "yaw_sp",
    "tilt_deg",
    "pos_x",
    "pos_y",
    "pos_z",
    "flying",
    "t_flight",
)
INDEX = {name: i for i, name in enumerate(FIELDS)}


#: rows the ring keeps: about 20 minutes of flight at the ~100 controller calls a second (25 MB),
#: so a kept A/B reference holds a whole console flight
CAPACITY = 100 * 60 * 20


class TelemetryRing:
    """The last ``capacity`` rows, each with a sequence number (1, 2, ...)."""

    def __init__(self, capacity: int = CAPACITY) -> None:
        self.capacity = capacity
        self._data = np.full((capacity, len(FIELDS)), np.nan)
        self._seq = 0
        self._lock = threading.Lock()

    @property
    def seq(self) -> int:
        """Sequence number of the newest row (0 before any)."""
        return self._seq

    def clear(self) -> None:
        with self._lock:
            self._data[:] = np.nan
            self._seq = 0

    def append(self, row: tuple[float, ...]) -> None:
        with self._lock:
            self._data[self._seq % self.capacity] = row
            self._seq += 1

    def since(self, seq: int, limit: int | None = None) -> tuple[int, np.ndarray]:
        """Rows newer than ``seq`` (oldest first; at most the ring's capacity, or ``limit``
        newest) and the newest sequence number."""
        with self._lock:
            newest = self._seq
            n = min(newest - seq, self.capacity, newest)
            if limit is not None:
                n = min(n, limit)
            if n <= 0:
                return newest, np.empty((0, len(FIELDS)))
            idx = np.arange(newest - n, newest) % self.capacity
            return newest, self._data[idx].copy()

    def newer_than(self, t0: float) -> np.ndarray:
        """Rows with a sim time after ``t0`` (oldest first), copying only the newest rows."""
        k = 512
        while True:
            seq = self._seq
            _, rows = self.since(max(seq - k, 0))
            if rows.shape[0] == 0 or rows[0, 0] <= t0 or k >= min(seq, self.capacity):
                return rows[rows[:, 0] > t0]
            k *= 4

    def newest_t(self) -> float | None:
        with self._lock:
            return None if self._seq == 0 else float(self._data[(self._seq - 1) % self.capacity, 0])

    def window(self, seconds: float) -> np.ndarray:
        """Rows of the last ``seconds`` of plant time (oldest first)."""
        t = self.newest_t()
        if t is None:
            return np.empty((0, len(FIELDS)))
        return self.newer_than(t - seconds - 1e-9)

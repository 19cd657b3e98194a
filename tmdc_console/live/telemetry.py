"""A fixed-size ring of telemetry rows, written by the loop thread, read by any number of
publishers (plots, websocket clients) without ever blocking the writer for long."""

from __future__ import annotations

import math
import threading
from typing import NamedTuple

import numpy as np

from ..core.types import AxisMode, Command, Estimate, Setpoint
from ..plants.base import TruthState


class TelemetryRow(NamedTuple):
    """One row per controller call. Units: s, m, m/s, %, m/s^2, rad, deg; flags 1.0 / 0.0.
    ``t`` is the sim clock, ``t_flight`` the same instant counted from the latest arming (NaN
    before the first). Built by :func:`telemetry_row`; the ring stores it as a float row, so
    readers index columns by :data:`INDEX` (a field is added here and nowhere else)."""

    t: float
    x: float
    y: float
    z: float
    x_sp: float  # NaN when the axis is not in position hold
    y_sp: float
    z_sp: float
    vz: float
    z_est: float
    thrust: float  # what the motors give: 0 after KILL, a crash or disarming
    gamma: float
    d_gamma: float
    e_a: float
    a_sp_z: float
    roll: float
    pitch: float
    yaw: float
    roll_cmd: float
    pitch_cmd: float
    yaw_sp: float
    tilt_deg: float
    pos_x: float  # 1.0: the axis is in position hold
    pos_y: float
    pos_z: float
    flying: float
    t_flight: float


FIELDS: tuple[str, ...] = TelemetryRow._fields


def telemetry_row(
    tr: TruthState, est: Estimate, sp: Setpoint, cmd: Command, motors_on: bool, flight_t: float | None
) -> TelemetryRow:
    """The row of one controller call: what the console shows (``tr``: the truth, or the
    estimate on hardware), the estimate, set point and command; ``flight_t`` s since arming."""
    roll, pitch, yaw = tr.rpy
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch)))))
    pos = [m is AxisMode.POSITION for m in sp.modes]
    d = cmd.diag
    return TelemetryRow(
        t=tr.t,
        x=tr.p[0],
        y=tr.p[1],
        z=tr.p[2],
        x_sp=sp.p[0] if pos[0] else math.nan,
        y_sp=sp.p[1] if pos[1] else math.nan,
        z_sp=sp.p[2] if pos[2] else math.nan,
        vz=tr.v[2],
        z_est=est.p[2],
        thrust=cmd.thrust if motors_on else 0.0,
        gamma=d.gamma,
        d_gamma=d.d_gamma,
        e_a=float(d.e_a[2]),
        a_sp_z=float(d.a_sp[2]),
        roll=roll,
        pitch=pitch,
        yaw=yaw,
        roll_cmd=cmd.roll,
        pitch_cmd=cmd.pitch,
        yaw_sp=sp.yaw,
        tilt_deg=tilt,
        pos_x=float(pos[0]),
        pos_y=float(pos[1]),
        pos_z=float(pos[2]),
        flying=float(not est.on_ground),
        t_flight=math.nan if flight_t is None else flight_t,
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

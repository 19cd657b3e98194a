"""The normalised flight log: what every importer returns and every review tool takes.

Time: seconds on the log's common clock, 0 at the first sample used (``t0_ns`` holds that
instant on the source clock, ns). Frames: world ENU (z up), body FLU, quaternions (w, x, y, z)
body to world, SI units, thrust in % of the vehicle's maximum.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

#: The roles a log's topics can fill, and the signals each role's series carries.
ROLE_SIGNALS: dict[str, tuple[str, ...]] = {
    "pose": ("p", "quat", "v"),  # p m world; quat body->world; v m/s world (odometry only)
    "velocity": ("v",),  # m/s world
    "attitude": ("quat",),  # body->world
    "imu": ("accel", "gyro", "quat"),  # specific force m/s^2 body (reads +9.81 z at rest); rad/s body
    "attitude_setpoint": ("thrust", "quat", "body_rate"),  # thrust %; desired attitude
    "position_setpoint": ("p", "v", "yaw", "quat", "pos_mode"),  # m, m/s world; yaw rad ENU; pos_mode (N,3) bool
    "velocity_setpoint": ("v",),  # m/s world (merged into position_setpoint)
    "setpoint_modes": ("mode_x", "mode_y", "mode_z"),  # 0 = position, 1 = velocity (merged into position_setpoint)
    "thrust": ("thrust",),  # % of max total thrust
    "rc": ("channels",),  # raw channel values (us, or -1..1 for joysticks)
    "state": ("armed", "mode"),
    "events": ("kind", "params"),  # events logged by the vehicle or the console
}


@dataclass
class Series:
    """One role's samples. ``t`` (N,) s on the common clock; ``data`` signal -> (N,) or (N,k) array
    (lists for text); ``topic``/``msgtype`` say where it came from, ``frames`` what was converted."""

    t: np.ndarray
    data: dict[str, Any]
    topic: str
    msgtype: str
    frames: str = "enu/flu"

    def __len__(self) -> int:
        return len(self.t)

    def __getitem__(self, signal: str) -> Any:
        return self.data[signal]

    def __contains__(self, signal: str) -> bool:
        return signal in self.data

    @property
    def rate_hz(self) -> float:
        """Median sample rate (Hz), 0 for fewer than two samples."""
        if len(self.t) < 2:
            return 0.0
        dt = float(np.median(np.diff(self.t)))
        return 1.0 / dt if dt > 0 else 0.0


@dataclass
class TopicStat:
    """A topic (or ULog message) in the file: name, type, message count, rate (Hz), role used for."""

    topic: str
    msgtype: str
    count: int
    first_s: float | None = None
    last_s: float | None = None
    role: str | None = None

    @property
    def rate_hz(self) -> float:
        if self.count < 2 or self.first_s is None or self.last_s is None or self.last_s <= self.first_s:
            return 0.0
        return (self.count - 1) / (self.last_s - self.first_s)


@dataclass
class Phase:
    """A flown phase: ``kind`` (ground, takeoff, hover, move, land), its index among phases of that
    kind, start/end (s), the mean position held (m, world) and, for hover, when it settled (s)."""

    kind: str
    index: int
    start: float
    end: float
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    reached: float | None = None

    def as_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "index": self.index,
            "start_s": self.start,
            "end_s": self.end,
            "target": list(self.target),
            "reached_s": self.reached,
        }


@dataclass
class LogEvent:
    """Something that happened at ``t`` (s): detected (grasp, push) or logged (arm, mode, ...)."""

    kind: str
    t: float
    params: dict[str, Any] = field(default_factory=dict)
    source: str = "detected"

    def as_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "t_s": self.t, "params": self.params, "source": self.source}


@dataclass
class FlightLog:
    """A flight log, normalised (see the module docstring for time, frames and units).

    series: role -> :class:`Series` (see :data:`ROLE_SIGNALS`). topics: every topic in the file.
    phases / events: detected by :mod:`.phases` (filled by :func:`~tmdc_console.logio.load_log`).
    notes: what the importer decided or dropped (clock offsets, skipped topics, ...).
    """

    path: Path
    format: str  # "ros1", "ros2-mcap", "ros2-sqlite3", "ulog"
    t0_ns: int
    duration: float
    topics: list[TopicStat]
    series: dict[str, Series]
    phases: list[Phase] = field(default_factory=list)
    events: list[LogEvent] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)
    cache: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)  # derived data (grids)

    def has(self, role: str) -> bool:
        return role in self.series and len(self.series[role]) > 0

    def __getitem__(self, role: str) -> Series:
        return self.series[role]

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics)

    def phase(self, kind: str, index: int = 0) -> Phase:
        for ph in self.phases:
            if ph.kind == kind and ph.index == index:
                return ph
        raise KeyError(f"no {kind}[{index}] phase detected in {self.path}")

    def summary(self) -> dict[str, Any]:
        """A JSON-ready overview: format, duration, roles and their topics, phases, events, notes."""
        return {
            "file": str(self.path),
            "format": self.format,
            "duration_s": self.duration,
            "messages": self.message_count,
            "roles": {
                r: {"topic": s.topic, "type": s.msgtype, "samples": len(s), "rate_hz": s.rate_hz} for r, s in self.series.items()
            },
            "phases": [p.as_dict() for p in self.phases],
            "events": [e.as_dict() for e in self.events],
            "notes": list(self.notes),
        }

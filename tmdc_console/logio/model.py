"""The normalised flight log: what every importer returns and every review tool takes.

Time: seconds on the log's common clock, 0 at the first pose sample (the first sample of any
role if there is no pose; ``t0_ns`` holds that instant on the source clock, ns, and
``FlightLog.clock`` says which clock that is). Frames: world ENU (z up), body FLU, quaternions (w, x, y, z)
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
    "motors": ("outputs", "level"),  # outputs as logged (PWM us or -1..1); level: mean motor output 0..1
    "state": ("armed", "mode", "arming_state"),  # armed 1/0; arming_state: PX4's (2 = armed)
    "landed": ("landed", "landed_state"),  # landed 1/0 (NaN unknown); landed_state: MAVLink MAV_LANDED_STATE
    "events": ("kind", "params"),  # events logged by the vehicle or the console
    "hover_estimate": ("thrust", "valid"),  # the autopilot's own hover-thrust estimate, %; valid 1/0 (PX4 hover_thrust_estimate)
}


@dataclass
class Series:
    """One role's samples. ``t`` (N,) s on the common clock; ``data`` signal -> (N,) or (N,k) array
    (lists for text); ``topic``/``msgtype`` say where it came from, ``frames`` what was converted,
    ``meta`` what the importer knew of it (motors: ``range``, the output range the mapping or the
    log gave, or None)."""

    t: np.ndarray
    data: dict[str, Any]
    topic: str
    msgtype: str
    frames: str = "enu/flu"
    meta: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.t)

    def __getitem__(self, signal: str) -> Any:
        return self.data[signal]

    def __contains__(self, signal: str) -> bool:
        return signal in self.data

    @property
    def rate_hz(self) -> float:
        """Mean sample rate (Hz) over the series' span, as :func:`mean_rate`."""
        return mean_rate(len(self.t), float(self.t[0]), float(self.t[-1])) if len(self.t) else 0.0


def mean_rate(count: int, first: float | None, last: float | None) -> float:
    """The one rate every report uses: (count - 1) / (last - first) in Hz; 0 for fewer than two
    samples or no time span (what ``rostopic hz`` and ``ros2 bag info`` show is this mean too)."""
    if count < 2 or first is None or last is None or not last > first:
        return 0.0
    return (count - 1) / (last - first)


@dataclass
class TopicStat:
    """A topic (or ULog message) in the file: name, type, message count, first/last time (s on the
    log's clock, see :attr:`FlightLog.clock`), role used for, and ``stamps``: where its times come
    from ("bag" receive time, "header", "ulog"); "unusable" when the file's own times are constant
    (e.g. PX4 topics logged with timestamp 0), whose rate is then the count over the log's span."""

    topic: str
    msgtype: str
    count: int
    first_s: float | None = None
    last_s: float | None = None
    role: str | None = None
    stamps: str = "bag"
    span_s: float | None = None  # the log's span, for a topic whose own times are unusable

    @property
    def rate_hz(self) -> float:
        if self.stamps == "unusable":
            return self.count / self.span_s if self.span_s else 0.0
        return mean_rate(self.count, self.first_s, self.last_s)

    def as_dict(self) -> dict[str, Any]:
        return {
            "topic": self.topic,
            "type": self.msgtype,
            "count": self.count,
            "first_s": self.first_s,
            "last_s": self.last_s,
            "rate_hz": self.rate_hz,
            "stamps": self.stamps,
            "role": self.role,
        }


@dataclass
class Phase:
    """A flown phase: ``kind`` (ground, takeoff, hover, move, land), its index among phases of that
    kind, start/end (s; a phase ends where the next starts: the phases partition the log), the
    median position held (m, world), for hover when it settled (s), and ``source``: what decided
    the ground/airborne boundaries around it (see :mod:`.phases`)."""

    kind: str
    index: int
    start: float
    end: float
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    reached: float | None = None
    source: str = ""

    def as_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "index": self.index,
            "start_s": self.start,
            "end_s": self.end,
            "target": list(self.target),
            "reached_s": self.reached,
            "source": self.source,
        }


@dataclass
class LogEvent:
    """Something that happened at ``t`` (s): detected (grasp, release, push, touchdown) or logged
    (arm, mode, ...). ``confidence`` (0..1): how much of the evidence its kind leaves was found
    (logged events: 1); ``params`` hold the evidence."""

    kind: str
    t: float
    params: dict[str, Any] = field(default_factory=dict)
    source: str = "detected"
    confidence: float = 1.0

    def as_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "t_s": self.t, "params": self.params, "source": self.source, "confidence": self.confidence}


@dataclass
class FlightLog:
    """A flight log, normalised (see the module docstring for time, frames and units).

    series: role -> :class:`Series` (see :data:`ROLE_SIGNALS`). topics: every topic in the file.
    phases / events: detected by :mod:`.phases` (filled by :func:`~tmdc_console.logio.load_log`);
    candidates: detected events below the confidence threshold (kept for review, never used).
    clock: which clock the times are on, in words. notes: what the importer decided or dropped
    (clock offsets, skipped topics, ...). info: the detectors' findings (phase source, the
    fallback detector's take-offs and landings where they disagree with the log's own state).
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
    clock: str = ""
    candidates: list[LogEvent] = field(default_factory=list)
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
        stats = {t.topic: t for t in self.topics}
        return {
            "file": str(self.path),
            "format": self.format,
            "clock": self.clock,
            "duration_s": self.duration,
            "messages": self.message_count,
            "roles": {
                r: {
                    "topic": s.topic,
                    "type": s.msgtype,
                    "samples": len(s),
                    "rate_hz": stats[s.topic].rate_hz if s.topic in stats else s.rate_hz,
                }
                for r, s in self.series.items()
            },
            "phases": [p.as_dict() for p in self.phases],
            "phase_source": self.info.get("phase_source"),
            "disagreements": self.info.get("disagreements", []),
            "levels": self.info.get("levels"),
            "events": [e.as_dict() for e in self.events],
            "candidates": [e.as_dict() for e in self.candidates],
            "notes": list(self.notes),
        }

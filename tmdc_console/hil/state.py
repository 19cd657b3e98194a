"""Vehicle state from MAVLink telemetry, in the project's frames: shared by the live plant and
the tlog replay, so a replayed session sees exactly what the console saw.

ATTITUDE (NED/FRD Euler, body rates), LOCAL_POSITION_NED or ODOMETRY, HIGHRES_IMU or SCALED_IMU
become ENU/FLU samples (:mod:`.frames`); each stream is checked by :class:`~.safety.Freshness`
(out-of-order and delayed samples refused). :meth:`StateDecoder.estimate` builds the
controller's :class:`~tmdc_console.core.types.Estimate`: position relative to the world origin
(fixed at take-off), velocity, attitude, body rates, and the IMU's specific force rotated to the
world with gravity removed; ``on_ground`` from the same land detector as the simulator's.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..core.frames import euler_to_matrix, quat_to_euler, quat_to_matrix
from ..core.types import Command, Estimate
from ..estimation import LandDetector
from ..plants.base import Plant
from .frames import euler_ned_to_enu, frd_to_flu, linear_accel_enu, ned_to_enu, quat_ned_frd_to_enu_flu
from .link import read_tlog
from .profile import LinkProfile, resolve_profile
from .safety import Freshness

#: the telemetry the console can fly on
STATE_KINDS = ("ATTITUDE", "LOCAL_POSITION_NED", "ODOMETRY", "HIGHRES_IMU", "SCALED_IMU")
MAV_FRAME_LOCAL_NED, MAV_FRAME_BODY_FRD, MAV_FRAME_BODY_NED = 1, 12, 8
MG = 9.80665e-3  # m/s^2 per milli-g (SCALED_IMU)


@dataclass
class Att:
    t: float
    rpy: tuple[float, float, float]  #: ENU/FLU ZYX, rad
    omega: np.ndarray  #: FLU rad/s


@dataclass
class Pos:
    t: float
    p: np.ndarray  #: ENU m, the vehicle's local origin
    v: np.ndarray  #: ENU m/s


@dataclass
class Imu:
    t: float
    f_frd: np.ndarray  #: specific force m/s^2, body FRD
    gyro_frd: np.ndarray  #: rad/s, body FRD


class StateDecoder:
    """Telemetry -> state samples -> estimates. Not thread-safe (the plant holds its lock).

    ``clock`` maps arrival times (the caller's, s) to plant time for the IMU log."""

    def __init__(self, profile: LinkProfile, clock: Callable[[float], float] = lambda t: t) -> None:
        self.profile = profile
        self.clock = clock
        s = profile.safety
        self.fresh = {k: Freshness(s.stale_after) for k in STATE_KINDS}
        self.rejected: Counter[str] = Counter()
        self.att: Att | None = None
        self.pos: Pos | None = None
        self.imu: Imu | None = None
        self.last_state_t: float | None = None
        self.trigger_t: float | None = None
        self.seq = 0  #: accepted trigger samples so far
        self.origin = np.zeros(3)
        self.land = LandDetector()
        self.imu_log: list[tuple[float, np.ndarray, np.ndarray]] = []

    def feed(self, kind: str, m: Any, t: float) -> bool:
        """One state message arrived at ``t`` (s). True if accepted (fresh, in order, used)."""
        if not _finite_sample(kind, m):  # what PX4 sends for "unknown" (NaN) is never flown on
            self.rejected["non_finite"] += 1
            return False
        tv = (m.time_usec * 1e-6) if hasattr(m, "time_usec") else m.time_boot_ms * 1e-3
        why = self.fresh[kind].check(tv, t)
        if why is not None:
            self.rejected[why] += 1
            return False
        prof = self.profile
        if kind == "ATTITUDE":
            self.att = Att(t, euler_ned_to_enu(m.roll, m.pitch, m.yaw), frd_to_flu((m.rollspeed, m.pitchspeed, m.yawspeed)))
        elif kind == prof.position == "LOCAL_POSITION_NED":
            self.pos = Pos(t, ned_to_enu((m.x, m.y, m.z)), ned_to_enu((m.vx, m.vy, m.vz)))
        elif kind == prof.position == "ODOMETRY":
            if m.frame_id != MAV_FRAME_LOCAL_NED or m.child_frame_id not in (
                MAV_FRAME_LOCAL_NED,
                MAV_FRAME_BODY_FRD,
                MAV_FRAME_BODY_NED,
            ):
                self.rejected["odometry_frame"] += 1
                return False
            v = np.array([m.vx, m.vy, m.vz], dtype=float)
            if m.child_frame_id != MAV_FRAME_LOCAL_NED:  # body FRD twist -> NED with the pose's attitude
                v = quat_to_matrix(m.q) @ v
            self.pos = Pos(t, ned_to_enu((m.x, m.y, m.z)), ned_to_enu(v))
            if self.att is None or prof.trigger == "ODOMETRY":
                rpy = quat_to_euler(quat_ned_frd_to_enu_flu(m.q))
                self.att = Att(t, rpy, frd_to_flu((m.rollspeed, m.pitchspeed, m.yawspeed)))
        elif kind == prof.imu == "HIGHRES_IMU":
            self.imu = Imu(t, np.array([m.xacc, m.yacc, m.zacc], dtype=float), np.array([m.xgyro, m.ygyro, m.zgyro], dtype=float))
        elif kind == prof.imu == "SCALED_IMU":
            self.imu = Imu(t, np.array([m.xacc, m.yacc, m.zacc]) * MG, np.array([m.xgyro, m.ygyro, m.zgyro]) * 1e-3)
        else:
            return False  # a stream this profile does not fly on
        if kind == prof.imu:
            self.imu_log.append((self.clock(t), frd_to_flu(self.imu.f_frd), frd_to_flu(self.imu.gyro_frd)))
            if len(self.imu_log) > 10000:  # nobody drains: keep the newest
                del self.imu_log[:5000]
        self.last_state_t = t
        if kind == prof.trigger:
            self.trigger_t = t
            self.seq += 1
        return True

    @property
    def clock_jumps(self) -> int:
        """Jumps of the vehicle's clock followed so far, over every state stream."""
        return sum(f.jumps for f in self.fresh.values())

    @property
    def ready(self) -> bool:
        return self.att is not None and self.pos is not None

    def position(self) -> np.ndarray | None:
        """Latest position (m, world ENU, relative to the origin), or None."""
        return None if self.pos is None else self.pos.p - self.origin

    def yaw(self) -> float:
        return self.att.rpy[2] if self.att is not None else 0.0

    def zero_origin(self) -> None:
        """The world origin is where the vehicle is now (take-off)."""
        if self.pos is not None:
            self.origin = self.pos.p.copy()
            self.land.reset()

    def estimate(self, t: float) -> Estimate:
        """The controller's estimate at plant time ``t`` (zeros, on the ground, before any state)."""
        att, pos, imu = self.att, self.pos, self.imu
        if att is None or pos is None:
            return Estimate(t=t, on_ground=True)
        p = pos.p - self.origin
        on_ground = self.land.update(t, float(p[2]), float(pos.v[2]))
        roll, pitch, yaw = att.rpy
        a = linear_accel_enu(imu.f_frd, euler_to_matrix(roll, pitch, yaw)) if imu is not None else np.zeros(3)
        return Estimate(t=t, p=p, v=pos.v, a=a, roll=roll, pitch=pitch, yaw=yaw, omega=att.omega, on_ground=on_ground)


#: the fields each state message is used for (all must be finite for the sample to count)
USED_FIELDS = {
    "ATTITUDE": ("roll", "pitch", "yaw", "rollspeed", "pitchspeed", "yawspeed"),
    "LOCAL_POSITION_NED": ("x", "y", "z", "vx", "vy", "vz"),
    "ODOMETRY": ("x", "y", "z", "vx", "vy", "vz", "rollspeed", "pitchspeed", "yawspeed"),
    "HIGHRES_IMU": ("xacc", "yacc", "zacc", "xgyro", "ygyro", "zgyro"),
    "SCALED_IMU": (),
}


def _finite_sample(kind: str, m: Any) -> bool:
    try:
        vals = [float(getattr(m, f)) for f in USED_FIELDS[kind]]
        if kind == "ODOMETRY":
            q = [float(x) for x in m.q]
            if not 0.5 < math.sqrt(sum(x * x for x in q)) < 1.5:
                return False
            vals += q
    except (TypeError, ValueError, OverflowError):
        return False
    return all(math.isfinite(v) for v in vals)


class TlogReplay(Plant):
    """A recorded session's ``session.tlog`` as a plant: time is the log's (s from its first
    record), the vehicle's telemetry goes through the same :class:`StateDecoder` as live, and
    commands are collected instead of sent. Re-fly a controller on recorded telemetry with the
    usual loop (advance, estimate, command).

    ``profile``: the session's profile (stream choices, ids), default a plain URL profile."""

    kind = "tlog"

    def __init__(self, path: str | Path, profile: LinkProfile | str | None = None) -> None:
        self.profile = resolve_profile(profile) if profile is not None else resolve_profile("udpin:0.0.0.0:0")
        p = self.profile
        frames = []
        for t, m in read_tlog(path, p.dialect):
            src = (m.get_srcSystem(), m.get_srcComponent())
            if src[0] == p.target_system and (p.target_component == 0 or src[1] == p.target_component):
                frames.append((t, m))
            elif src == (p.source_system, p.source_component) and m.get_type() == "COMMAND_LONG":
                frames.append((t, m))  # the console's own commands: its OFFBOARD request marks take-off
        if not frames:
            raise ValueError(f"{path}: no frames from system {p.target_system} in this tlog")
        self._t0 = frames[0][0]
        self._frames = [(t - self._t0, m) for t, m in frames]
        self._i = 0
        self._t = 0.0
        self.dec = StateDecoder(p)
        self.commands: list[Command] = []
        self._zeroed = False
        self.heartbeats: list[tuple[float, Any]] = []

    @property
    def time(self) -> float:
        return self._t

    @property
    def duration(self) -> float:
        return self._frames[-1][0]

    @property
    def done(self) -> bool:
        return self._i >= len(self._frames)

    def advance(self, t: float) -> None:
        fr = self._frames
        while self._i < len(fr) and fr[self._i][0] <= t:
            tf, m = fr[self._i]
            kind = m.get_type()
            if kind in STATE_KINDS:
                self.dec.feed(kind, m, tf)
            elif kind == "HEARTBEAT":
                self.heartbeats.append((tf, m))
            elif kind == "COMMAND_LONG" and m.command == 176 and not self._zeroed and self.profile.zero_origin:
                self._zeroed = True  # the live console fixed its world origin when arming began
                self.dec.zero_origin()
            self._i += 1
        self._t = max(self._t, t)

    def estimate(self) -> Estimate:
        return self.dec.estimate(self._t)

    def command(self, cmd: Command) -> None:
        self.dec.land.command(cmd.thrust, cmd.diag.v_sp[2])
        self.commands.append(cmd)

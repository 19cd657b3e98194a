"""Synthetic flights in the shapes other teams log, for the readers and the log-review table (``docs/flight-logs.md``).

A :class:`Mission` is a path through knots (t, x, y, z) with minimum-jerk moves between them,
flown by an ideal vehicle: p, v, a exact at 1 kHz, the attitude that produces the horizontal
acceleration, the thrust that produces the vertical one (hover thrust ``hover_pct``), and the
autopilot's own state as PX4 reports it: armed from ``armed[0]`` to ``armed[1]``, its land
detector saying airborne ``detector_lag`` s after lift-off and landed ``detector_lag`` s after
touchdown. A grasp (thrust x ``grasp_ratio`` from ``t_grasp`` on, with its sag) is optional.

The writers turn a mission into the messages mavros (ROS 1 or 2) and PX4's uXRCE-DDS bridge
publish (:func:`mavros_messages`, :func:`px4_messages`), with the real message types.
Frames ENU/FLU here; the PX4 writer converts to NED/FRD by hand.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tmdc_console.core.frames import euler_to_matrix, euler_to_quat

from . import writers as W

G = 9.81
DT = 0.001


def _smoothstep(s: np.ndarray) -> np.ndarray:
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


@dataclass
class Mission:
    """A flight through ``knots`` [(t, x, y, z)] (s, m ENU): each knot is reached at its time by a
    minimum-jerk move from the previous one. ``ground``: the ground's z (m); airborne where z is
    above it. Times in s from the log's first sample."""

    knots: list[tuple[float, float, float, float]]
    duration: float
    hover_pct: float = 55.0
    ground: float = 0.0
    armed: tuple[float, float] = (0.0, np.inf)
    detector_lag: float = 0.4
    t_grasp: float | None = None
    grasp_ratio: float = 1.15
    orbit: tuple[float, float, float, float] | None = None  # (t0, t1, radius m, period s): circling between
    yaw: float = 0.3
    name: str = "mission"
    t: np.ndarray = field(init=False, repr=False)
    p: np.ndarray = field(init=False, repr=False)
    v: np.ndarray = field(init=False, repr=False)
    a: np.ndarray = field(init=False, repr=False)
    rpy: np.ndarray = field(init=False, repr=False)
    thrust: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        t = self.t = np.arange(0.0, self.duration, DT)
        k = np.array(self.knots, dtype=float)
        p = np.tile(k[0, 1:], (len(t), 1))
        for (t0, *p0), (t1, *p1) in zip(k[:-1], k[1:], strict=True):
            s = _smoothstep((t - t0) / (t1 - t0)) if t1 > t0 else (t >= t1).astype(float)
            p = p + np.outer(s, np.subtract(p1, p0))
        if self.orbit is not None:  # never still: a circle faded in and out over 4 s
            o0, o1, radius, period = self.orbit
            fade = _smoothstep((t - o0) / 4.0) * (1 - _smoothstep((t - (o1 - 4.0)) / 4.0))
            ph = 2 * np.pi * (t - o0) / period
            p[:, 0] += fade * radius * np.sin(ph)
            p[:, 1] += fade * radius * (1 - np.cos(ph))
        d = np.zeros(len(t))  # the grasp's sag: an extra downward acceleration, damped by the loop
        if self.t_grasp is not None:
            after = t >= self.t_grasp
            d[after] = -G * (1 - 1 / self.grasp_ratio) * np.exp(-(t[after] - self.t_grasp) / 0.25)
        e = np.zeros(len(t))
        ev = np.zeros(len(t))
        for i in range(1, len(t)):  # a damped position loop's response to the sag
            ea = d[i - 1] - 4.8 * ev[i - 1] - 9.0 * e[i - 1]
            ev[i] = ev[i - 1] + ea * DT
            e[i] = e[i - 1] + ev[i] * DT
        p[:, 2] += e
        self.p = p
        self.v = np.gradient(p, DT, axis=0)
        self.a = np.gradient(self.v, DT, axis=0)
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        pitch = (self.a[:, 0] * c + self.a[:, 1] * s) / G
        roll = -(-self.a[:, 0] * s + self.a[:, 1] * c) / G
        self.rpy = np.stack([roll, pitch, np.full(len(t), self.yaw)], axis=1)
        ratio = np.where(t >= self.t_grasp, self.grasp_ratio, 1.0) if self.t_grasp is not None else np.ones(len(t))
        air = self.airborne_at(t)
        self.thrust = np.where(air, self.hover_pct * ratio * (1 + (self.a[:, 2] - d) / G), 0.0)
        spool = self.is_armed(t) & ~air
        self.thrust[spool] = 8.0  # armed on the ground: the motors idle

    # ---- truth ----------------------------------------------------------------------------------
    def airborne_at(self, t: np.ndarray) -> np.ndarray:
        idx = np.clip(np.round(np.asarray(t) / DT).astype(int), 0, len(self.t) - 1)
        return self.p[idx, 2] > self.ground + 0.005

    def is_armed(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t)
        return (t >= self.armed[0]) & (t < self.armed[1])

    def flights(self) -> list[tuple[float | None, float | None]]:
        """(lift-off, touchdown) per flight: None where the log starts or ends airborne."""
        air = self.airborne_at(self.t)
        d = np.diff(np.r_[0, air.astype(np.int8), 0])
        out = []
        for a, b in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True):
            out.append((None if a == 0 else float(self.t[a]), None if b == len(air) else float(self.t[b - 1])))
        return out

    def landed_state(self, t: np.ndarray) -> np.ndarray:
        """MAV_LANDED_STATE as PX4's land detector reports it: 1 on the ground, 2 in the air,
        each ``detector_lag`` s after the fact."""
        lagged = self.airborne_at(np.maximum(np.asarray(t) - self.detector_lag, 0.0))
        return np.where(lagged & self.is_armed(t), 2, 1)

    def detector_flights(self) -> list[tuple[float | None, float | None]]:
        """The land detector's flights (what the log itself says): the truth of the log-review table."""
        return [
            (None if a is None else round(a + self.detector_lag, 3), None if b is None else round(b + self.detector_lag, 3))
            for a, b in self.flights()
        ]

    def at(self, times: np.ndarray) -> dict[str, np.ndarray]:
        idx = np.clip(np.round(np.asarray(times) / DT).astype(int), 0, len(self.t) - 1)
        out = {k: getattr(self, k)[idx] for k in ("p", "v", "a", "rpy", "thrust")}
        out["quat"] = np.array([euler_to_quat(*r) for r in out["rpy"]])
        out["f_body"] = np.array([euler_to_matrix(*r).T @ (a + (0, 0, G)) for r, a in zip(out["rpy"], out["a"], strict=True)])
        return out


def _times(m: Mission, rate: float) -> np.ndarray:
    return np.arange(0.0, m.duration - 0.01, 1.0 / rate)


def mavros_messages(
    m: Mission,
    ts: Any,
    ros1: bool = False,
    pose_topic: str = "/mavros/local_position/pose",
    attitude_topic: str = "/mavros/setpoint_raw/attitude",
    seed: int = 1,
    setpoints: bool = False,
) -> W.Msgs:
    """What mavros publishes for the mission: pose (PoseStamped on ``pose_topic``, e.g. a vision
    pose), IMU, AttitudeTarget (thrust 0..1) on ``attitude_topic``, State (armed),
    ExtendedState (landed_state), RCOut (PWM 1000-2000 us, 900 disarmed); with ``setpoints``
    the planner's PositionTarget on /mavros/setpoint_raw/local (the path itself: position and
    velocity at 20 Hz while armed)."""
    rng = np.random.default_rng(seed)
    T = ts.types
    H, Tm = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    P, Q, V = T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"], T["geometry_msgs/msg/Vector3"]
    seq = [0]

    def hdr(t: float, frame: str) -> Any:
        ns = int(round((W.EPOCH + t) * 1e9))
        st = Tm(sec=ns // 10**9, nanosec=ns % 10**9)
        seq[0] += 1
        return H(seq=seq[0], stamp=st, frame_id=frame) if ros1 else H(stamp=st, frame_id=frame)

    def bag(t: float) -> int:
        return int(round((W.EPOCH + t + 0.004 + rng.uniform(0, 0.004)) * 1e9))

    quat = lambda q: Q(x=q[1], y=q[2], z=q[3], w=q[0])  # noqa: E731
    out: W.Msgs = []
    t = _times(m, 50.0)
    s = m.at(t)
    PS, Pose = T["geometry_msgs/msg/PoseStamped"], T["geometry_msgs/msg/Pose"]
    pn = s["p"] + rng.normal(0, 0.002, s["p"].shape)
    out.append(
        (
            pose_topic,
            PS.__msgtype__,
            [(bag(ti), PS(hdr(ti, "map"), Pose(P(*p), quat(q)))) for ti, p, q in zip(t, pn, s["quat"], strict=True)],
        )
    )
    ti_ = _times(m, 100.0)
    si = m.at(ti_)
    vib = np.outer(np.sin(2 * np.pi * 87.0 * ti_), (0.5, 0.4, 0.8)) * m.airborne_at(ti_)[:, None]
    acc = si["f_body"] + rng.normal(0, 0.08, si["f_body"].shape) + vib
    gyro = rng.normal(0, 0.01, acc.shape)
    Imu, cov = T["sensor_msgs/msg/Imu"], np.zeros(9)
    out.append(
        (
            "/mavros/imu/data",
            Imu.__msgtype__,
            [
                (bag(x), Imu(hdr(x, "base_link"), quat(q), cov, V(*g), cov, V(*a), cov))
                for x, q, g, a in zip(ti_, si["quat"], gyro, acc, strict=True)
            ],
        )
    )
    AT = T["mavros_msgs/msg/AttitudeTarget"]
    t = _times(m, 50.0)
    s = m.at(t)
    out.append(
        (
            attitude_topic,
            AT.__msgtype__,
            [
                (
                    bag(x),
                    AT(
                        hdr(x, "base_link"),
                        AT.IGNORE_ROLL_RATE | AT.IGNORE_PITCH_RATE | AT.IGNORE_YAW_RATE,
                        quat(q),
                        V(0.0, 0.0, 0.0),
                        th / 100,
                    ),
                )
                for x, q, th in zip(t, s["quat"], s["thrust"], strict=True)
            ],
        )
    )
    State, Ext, RCOut = T["mavros_msgs/msg/State"], T["mavros_msgs/msg/ExtendedState"], T["mavros_msgs/msg/RCOut"]
    t = _times(m, 2.0)
    armed = m.is_armed(t)
    out.append(
        (
            "/mavros/state",
            State.__msgtype__,
            [(bag(x), State(hdr(x, ""), True, bool(a), True, False, "OFFBOARD", 4)) for x, a in zip(t, armed, strict=True)],
        )
    )
    t = _times(m, 10.0)
    ls = m.landed_state(t)
    out.append(
        ("/mavros/extended_state", Ext.__msgtype__, [(bag(x), Ext(hdr(x, ""), 0, int(v))) for x, v in zip(t, ls, strict=True)])
    )
    if setpoints:
        PT = T["mavros_msgs/msg/PositionTarget"]
        t = _times(m, 20.0)
        t = t[m.is_armed(t)]
        s = m.at(t)
        mask = PT.IGNORE_AFX | PT.IGNORE_AFY | PT.IGNORE_AFZ | PT.IGNORE_YAW_RATE
        out.append(
            (
                "/mavros/setpoint_raw/local",
                PT.__msgtype__,
                [
                    (bag(x), PT(hdr(x, "map"), PT.FRAME_LOCAL_NED, mask, P(*p), V(*v), V(0.0, 0.0, 0.0), m.yaw, 0.0))
                    for x, p, v in zip(t, s["p"], s["v"], strict=True)
                ],
            )
        )
    t = _times(m, 20.0)
    th = m.at(t)["thrust"]
    pwm = np.where(m.is_armed(t), 1000 + 10 * th, 900)
    out.append(
        (
            "/mavros/rc/out",
            RCOut.__msgtype__,
            [
                (bag(x), RCOut(hdr(x, ""), np.array([p] * 4 + [1500, 1500, 900, 900], dtype=np.uint16)))
                for x, p in zip(t, pwm, strict=True)
            ],
        )
    )
    return out


def px4_messages(m: Mission, ts: Any, seed: int = 2) -> W.Msgs:
    """What PX4's uXRCE-DDS bridge publishes for the mission (px4_msgs, NED/FRD, us of boot):
    vehicle_odometry, sensor_combined, vehicle_status, vehicle_land_detected,
    vehicle_thrust_setpoint and actuator_motors (NaN = stopped)."""
    rng = np.random.default_rng(seed)
    T = ts.types

    def us(t: float) -> int:
        return int(round((W.BOOT + t) * 1e6))

    def bag(t: float) -> int:
        return int(round((W.EPOCH + t + 0.006 + rng.uniform(0, 0.003)) * 1e9))

    f32 = lambda *x: np.array(x, dtype=np.float32)  # noqa: E731
    out: W.Msgs = []
    t = _times(m, 50.0)
    s = m.at(t)
    Odo = T["px4_msgs/msg/VehicleOdometry"]
    z3 = f32(0, 0, 0)
    msgs = []
    for x, p, v, r in zip(t, s["p"] + rng.normal(0, 0.002, s["p"].shape), s["v"], s["rpy"], strict=True):
        q = euler_to_quat(r[0], -r[1], np.pi / 2 - r[2])  # FLU/ENU -> FRD/NED: pitch negated, yaw from north
        msgs.append(
            (bag(x), Odo(us(x), us(x), 1, f32(p[1], p[0], -p[2]), f32(*q), 1, f32(v[1], v[0], -v[2]), z3, z3, z3, z3, 0, 100))
        )
    out.append(("/fmu/out/vehicle_odometry", Odo.__msgtype__, msgs))
    ti_ = _times(m, 100.0)
    si = m.at(ti_)
    acc = si["f_body"] + rng.normal(0, 0.08, si["f_body"].shape)
    SC = T["px4_msgs/msg/SensorCombined"]
    out.append(
        (
            "/fmu/out/sensor_combined",
            SC.__msgtype__,
            [
                (bag(x), SC(us(x), f32(0, 0, 0), 5000, 0, f32(a[0], -a[1], -a[2]), 5000, 0, 0, 1, 1))
                for x, a in zip(ti_, acc, strict=True)
            ],
        )
    )
    VS = T["px4_msgs/msg/VehicleStatus"]
    rest = {f: 0 for f in VS.__dataclass_fields__ if f not in ("timestamp", "arming_state")}  # every other field zero
    t = _times(m, 5.0)
    status = [(bag(x), VS(timestamp=us(x), arming_state=2 if a else 1, **rest)) for x, a in zip(t, m.is_armed(t), strict=True)]
    out.append(("/fmu/out/vehicle_status", VS.__msgtype__, status))
    LD = T["px4_msgs/msg/VehicleLandDetected"]
    t = _times(m, 5.0)
    ls = m.landed_state(t)
    out.append(
        (
            "/fmu/out/vehicle_land_detected",
            LD.__msgtype__,
            [
                (
                    bag(x),
                    LD(us(x), False, False, bool(v == 1), bool(v == 1), False, False, False, False, False, False, bool(v == 1)),
                )
                for x, v in zip(t, ls, strict=True)
            ],
        )
    )
    TS, AM = T["px4_msgs/msg/VehicleThrustSetpoint"], T["px4_msgs/msg/ActuatorMotors"]
    t = _times(m, 50.0)
    s = m.at(t)
    armed = m.is_armed(t)
    out.append(
        (
            "/fmu/in/vehicle_thrust_setpoint",
            TS.__msgtype__,
            [(bag(x), TS(us(x), us(x), f32(0, 0, -th / 100))) for x, th in zip(t, s["thrust"], strict=True)],
        )
    )
    motors = []
    for x, th, a in zip(t, s["thrust"], armed, strict=True):
        c = np.full(12, np.nan, dtype=np.float32)
        if a:
            c[:4] = th / 100
        motors.append((bag(x), AM(us(x), us(x), 0, c)))
    out.append(("/fmu/out/actuator_motors", AM.__msgtype__, motors))
    return out


#: the shapes the review must hold on, each with what the log itself says (its land detector)
def missions() -> dict[str, Mission]:
    return {
        # vision pose, airborne the whole log (z 0.43-2.54 m), never on the ground
        "mavros-vision-airborne": Mission(
            [(0.0, 0.0, 0.0, 0.43), (6.0, 0.0, 0.0, 0.43), (14.0, 1.0, 0.5, 2.54), (24.0, 1.0, 0.5, 2.54), (32.0, 0.0, 0.0, 0.8)],
            40.0,
            hover_pct=57.2,
            ground=-1.0,
            name="vision",
        ),
        # one take-off at ~13 s and a landing at ~34 s
        "mavros-one-flight": Mission(
            [
                (0.0, 0.0, 0.0, 0.0),
                (13.0, 0.0, 0.0, 0.0),
                (17.0, 0.0, 0.0, 1.0),
                (24.0, 0.0, 0.0, 1.0),
                (26.0, 1.0, 0.0, 1.0),
                (30.0, 1.0, 0.0, 1.0),
                (34.0, 1.0, 0.0, 0.0),
            ],
            40.0,
            armed=(5.0, 37.0),
            hover_pct=48.0,
            name="one",
        ),
        # a long mission at 1.2-3.5 m that never stops for long (no hover of 1 s)
        "mavros-long-mission": Mission(
            [(0.0, 0, 0, 0.0), (3.0, 0, 0, 0.0), (6.0, 0, 0, 1.2)]
            + [(6.0 + 8.0 * k, 0.0, 0.0, 1.2 + 2.3 * (k % 2)) for k in range(1, 11)]
            + [(90.0, 0.0, 0.0, 1.2), (95.0, 0.0, 0.0, 0.0)],
            99.0,
            orbit=(6.0, 90.0, 3.0, 20.0),
            armed=(1.0, 98.0),
            hover_pct=61.0,
            name="long",
        ),
        # PX4 over the uXRCE-DDS bridge, with a grasp in the hover
        "px4-grasp": Mission(
            [(0.0, 0, 0, 0.0), (4.0, 0, 0, 0.0), (8.0, 0, 0, 1.0), (24.0, 0, 0, 1.0), (28.0, 0, 0, 0.0)],
            32.0,
            armed=(2.0, 30.0),
            hover_pct=50.0,
            t_grasp=14.0,
            name="px4",
        ),
    }

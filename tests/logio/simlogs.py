"""Flights recorded in the simulator, written out the ways other teams' logs differ.

:func:`fly` flies a scenario headless and keeps what a log would hold (:class:`SimFlight`: the
truth pose, the estimate's attitude, the IMU, the commanded thrust), with ``pad`` s of a disarmed
vehicle sitting on the ground before and after. The writers turn it into:

- :func:`to_ulog` -- a PX4 ULog (NED/FRD, us since boot) with the motor outputs in any PWM or
  normalised range (with or without PWM_MAIN_MIN/MAX), a land detector that is there, late or
  missing, PX4's ``hover_thrust_estimate`` (the hover-thrust law of PX4's estimator: a scalar
  Kalman filter on a_z = g (T / T_hover - 1) while airborne), ``MPC_THR_HOVER`` and parameter
  changes in flight, any pose rate and clock offset, cut to any window;
- :func:`to_mavros_bag` -- a mavros ROS 1 bag under motion capture (the truth plus
  ``mocap_noise`` m), with RC out PWM in any range or no motor topic at all (pose only).

The truth of every case is the simulator's own contact: :attr:`SimFlight.all_flights` (one
flight's :attr:`SimFlight.liftoff` and :attr:`SimFlight.touchdown`; :func:`twice` makes a log of
two).
"""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass, replace
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from tmdc_console.core.frames import euler_to_quat
from tmdc_console.loop.headless import run_headless
from tmdc_console.recording import load_recording

from . import writers as W
from .ulog_writer import ULogWriter

G = 9.81

#: scenarios flown once per test session (paper_quad_bare: its rotors 0.30 m above the skids)
SCENARIOS = {
    # lift-off, a 30 s hover at 0.15 m (rotors in ground effect), wandering a few cm, touchdown
    "low": {"phases": [{"takeoff": {"z": 0.5}}, {"hover": {"z": 0.15, "duration": 30.0}}, {"land": {}}]},
    # a climb to 1.2 m, a hover, a move and a hover, then the landing: the hover thrust is free air's
    "normal": {
        "phases": [
            {"takeoff": {"z": 1.2}},
            {"hover": {"z": 1.2, "duration": 12.0}},
            {"hover": {"x": 0.8, "z": 1.2, "duration": 10.0}},
            {"land": {}},
        ]
    },
}


@dataclass(frozen=True)
class SimFlight:
    """One simulated flight and its ground time (``t`` s; ENU/FLU). ``armed`` from 0 to
    ``disarm`` (s); ``liftoff``/``touchdown``: the simulator's contact (s)."""

    t: np.ndarray  # truth times
    p: np.ndarray  # (N, 3) m, world ENU
    rpy: np.ndarray  # (N, 3) rad (ZYX) of the estimate at the truth times
    imu_t: np.ndarray
    accel: np.ndarray  # (M, 3) specific force, m/s^2 body FLU
    gyro: np.ndarray  # (M, 3) rad/s body FLU
    cmd_t: np.ndarray
    thrust: np.ndarray  # % of max
    liftoff: float
    touchdown: float
    disarm: float
    name: str
    #: every (lift-off, touchdown) and (arm, disarm), s, for a log of several flights (empty: the one above)
    flights: tuple[tuple[float, float], ...] = ()
    armed_spans: tuple[tuple[float, float], ...] = ()

    def thrust_at(self, t: np.ndarray) -> np.ndarray:
        """The commanded thrust (%); 0 outside the command's span (disarmed)."""
        return np.interp(t, self.cmd_t, self.thrust, left=0.0, right=0.0)

    def armed_at(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t)
        return np.any([(t >= a) & (t < b) for a, b in self.armed_spans or ((0.0, self.disarm),)], axis=0)

    def airborne_at(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t)
        return np.any([(t > a) & (t < b) for a, b in self.all_flights], axis=0)

    @property
    def all_flights(self) -> tuple[tuple[float, float], ...]:
        return self.flights or ((self.liftoff, self.touchdown),)


@cache
def fly(name: str, pad: float = 8.0, seed: int = 3) -> SimFlight:
    """Fly scenario ``name`` (see :data:`SCENARIOS`) headless, with ``pad`` s on the ground before
    arming (disarmed) and after touchdown (armed 1 s, then disarmed)."""
    tmp = Path(tempfile.mkdtemp(prefix=f"simlog-{name}-"))
    sc = {"name": name, "vehicle": "paper_quad_bare", "workspace": "open", **SCENARIOS[name]}
    (tmp / "s.yaml").write_text(yaml.safe_dump(sc))
    run_headless(tmp / "s.yaml", "tmdc", seed, tmp / "out", plots=False)
    r = load_recording(tmp / "out" / "recording")
    shutil.rmtree(tmp, ignore_errors=True)  # what a log holds is in memory now
    tr, e, imu, cmd = r.truth, r.estimate, r.imu, r.command
    on_ground = np.array([c == "ground" for c in tr["contact"]])
    air = np.flatnonzero(~on_ground)
    liftoff, touchdown = float(tr["t"][air[0]]), float(tr["t"][air[-1]])
    dt = float(np.median(np.diff(tr["t"])))
    end = float(tr["t"][-1])
    before = np.arange(-pad, float(tr["t"][0]), dt)
    after = np.arange(end + dt, end + pad, dt)
    t = np.r_[before, tr["t"], after]
    p = np.r_[np.tile(tr["p"][0], (len(before), 1)), tr["p"], np.tile(tr["p"][-1], (len(after), 1))]
    rpy = np.column_stack([np.interp(t, e["t"], e["rpy"][:, k]) for k in range(3)])
    dti = float(np.median(np.diff(imu["t"])))
    ib = np.arange(-pad, float(imu["t"][0]), dti)
    ia = np.arange(float(imu["t"][-1]) + dti, end + pad, dti)
    rest = np.median(imu["accel"][imu["t"] < liftoff - 0.5], axis=0) if (imu["t"] < liftoff - 0.5).any() else (0, 0, G)
    accel = np.r_[np.tile(rest, (len(ib), 1)), imu["accel"], np.tile(rest, (len(ia), 1))]
    gyro = np.r_[np.zeros((len(ib), 3)), imu["gyro"], np.zeros((len(ia), 3))]
    return SimFlight(
        t, p, rpy, np.r_[ib, imu["t"], ia], accel, gyro, cmd["t"], cmd["thrust"], liftoff, touchdown, end + 1.0, name
    )


@dataclass(frozen=True)
class Motors:
    """How a log writes the motors: ``stopped`` while disarmed (None: NaN), ``idle`` armed at zero
    thrust, ``full`` at full thrust, linear between (a thrust-linear mixer)."""

    stopped: float | None
    idle: float
    full: float

    def output(self, thrust_pct: np.ndarray, armed: np.ndarray) -> np.ndarray:
        out = self.idle + (self.full - self.idle) * np.clip(thrust_pct, 0, 100) / 100.0
        return np.where(armed, out, np.nan if self.stopped is None else self.stopped)


PWM_CASES = {  # name -> (motors, whether the log gives its range)
    "PWM 1100-1900, stopped 1000": (Motors(1000, 1100, 1900), False),
    "PWM 900-2000, stopped 900": (Motors(900, 900, 2000), False),
    "PWM idle 1200, stopped 900": (Motors(900, 1200, 2000), False),
    "PWM 1000-2000, range in the log": (Motors(900, 1000, 2000), True),
    "normalised 0..1, read as raw": (Motors(0.0, 0.05, 1.0), False),
    "normalised -1..1, read as raw": (Motors(-1.0, -1.0, 1.0), False),
}


def _window(t: np.ndarray, window: tuple[float, float] | None) -> np.ndarray:
    return np.ones(len(t), bool) if window is None else (t >= window[0]) & (t <= window[1])


def hover_thrust_estimate(f: SimFlight, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """PX4's hover-thrust estimate at ``t`` (0..1) and its validity: a scalar Kalman filter on the
    vertical acceleration model a_z = g (T / T_hover - 1), run while airborne from MPC_THR_HOVER 0.5."""
    h, var = 0.5, 0.05**2
    thrust = f.thrust_at(f.imu_t) / 100.0
    az = np.zeros(len(f.imu_t))
    for k, (a, r) in enumerate(
        zip(f.accel, np.column_stack([np.interp(f.imu_t, f.t, f.rpy[:, i]) for i in range(3)]), strict=True)
    ):
        c = np.cos(r[0]) * np.cos(r[1])
        az[k] = a[2] * c - G  # the body z specific force, tilted, less gravity: the climb's acceleration
    est = np.full(len(f.imu_t), np.nan)
    q, rn = (0.0036 * 0.01) ** 2, 1.5**2  # process noise per step, acceleration noise (m/s^2)^2
    for k in range(len(f.imu_t)):
        if f.airborne_at(f.imu_t[k]) and thrust[k] > 0.05:
            var += q
            pred = G * (thrust[k] / h - 1.0)
            jac = -G * thrust[k] / h**2
            s = jac * var * jac + rn
            gain = var * jac / s
            h = float(np.clip(h + gain * (az[k] - pred), 0.1, 0.9))
            var = (1 - gain * jac) * var
        est[k] = h
    idx = np.clip(np.searchsorted(f.imu_t, t), 0, len(f.imu_t) - 1)
    return est[idx], f.airborne_at(t)


def to_ulog(
    f: SimFlight,
    path: Path,
    motors: Motors | None = Motors(900, 1000, 2000),
    pwm_params: bool = True,
    land_detector: float | None = 0.3,
    status: bool = True,
    thrust_topic: bool = True,
    hte: bool = False,
    params: dict[str, float | int] | None = None,
    changes: list[tuple[float, str, float | int]] = (),
    pose_rate: float = 50.0,
    clock_offset_s: float = 100.0,
    window: tuple[float, float] | None = None,
    accel_bias: float = 0.0,
    seed: int = 4,
) -> Path:
    """``f`` as a PX4 ULog (``accel_bias``: m/s^2 added to the accelerometer's body z). ``land_detector``: its lag (s) after lift-off and touchdown (None: no
    topic); ``status``: vehicle_status (arming) logged; ``changes``: (t s, name, value) parameter changes; ``window``: the span kept (s)."""
    rng = np.random.default_rng(seed)
    w = ULogWriter(start_us=int(clock_offset_s * 1e6))
    for name, value in (params or {}).items():
        w.add_param(name, value)
    if motors is not None and pwm_params:
        w.add_param("PWM_MAIN_MIN", int(motors.idle))
        w.add_param("PWM_MAIN_MAX", int(motors.full))
    for t_s, name, value in changes:
        w.add_param(name, value, changed_at_us=int((clock_offset_s + 10.0 + t_s) * 1e6))

    def us(t: float) -> int:
        return int(round((clock_offset_s + 10.0 + t) * 1e6))  # the log starts 10 s after boot

    w.add_format("vehicle_local_position", [("float", n, 1) for n in ("x", "y", "z", "vx", "vy", "vz")])
    w.add_format("vehicle_attitude", [("float", "q", 4)])
    w.add_format(
        "sensor_combined", [("float", "gyro_rad", 3), ("uint32_t", "gyro_integral_dt", 1), ("float", "accelerometer_m_s2", 3)]
    )
    if status:
        w.add_format("vehicle_status", [("uint8_t", "arming_state", 1)])
    t = np.arange(f.t[0], f.t[-1], 1.0 / pose_rate)
    t = t[_window(t, window)]
    p = np.column_stack([np.interp(t, f.t, f.p[:, k]) for k in range(3)]) + rng.normal(0, 0.002, (len(t), 3))
    v = np.gradient(p, t, axis=0)
    for ti, pi, vi in zip(t, p, v, strict=True):
        w.add("vehicle_local_position", us(ti), pi[1], pi[0], -pi[2], vi[1], vi[0], -vi[2])
    ta = t[:: max(1, int(pose_rate // 50))]
    for ti in ta:
        r = [float(np.interp(ti, f.t, f.rpy[:, k])) for k in range(3)]
        w.add("vehicle_attitude", us(ti), euler_to_quat(r[0], -r[1], np.pi / 2 - r[2]))
    sel = _window(f.imu_t, window)
    for ti, a, g in zip(f.imu_t[sel], f.accel[sel], f.gyro[sel], strict=True):
        w.add("sensor_combined", us(ti), [g[0], -g[1], -g[2]], 5000, [a[0], -a[1], -(a[2] + accel_bias)])
    ts = np.arange(t[0], t[-1], 0.5)
    for ti, armed in zip(ts, f.armed_at(ts), strict=True):
        if status:
            w.add("vehicle_status", us(ti), 2 if armed else 1)
    if land_detector is not None:
        w.add_format("vehicle_land_detected", [("bool", "landed", 1)])
        lag = land_detector
        for ti in np.arange(t[0], t[-1], 0.1):
            w.add("vehicle_land_detected", us(ti), not bool(f.airborne_at(ti - lag)))
    tc = np.arange(t[0], t[-1], 0.02)
    th = f.thrust_at(tc) * f.armed_at(tc)
    if thrust_topic:
        w.add_format("vehicle_thrust_setpoint", [("float", "xyz", 3)])
        for ti, x in zip(tc, th, strict=True):
            w.add("vehicle_thrust_setpoint", us(ti), [0.0, 0.0, -x / 100.0])
    if motors is not None:
        w.add_format("actuator_outputs", [("uint32_t", "noutputs", 1), ("float", "output", 16)])
        out = motors.output(th, f.armed_at(tc))
        for ti, o in zip(tc, out, strict=True):
            o = min(o + rng.normal(0, 2e-3 * (motors.full - motors.idle)), motors.full)
            w.add("actuator_outputs", us(ti), 4, [o] * 4 + [0.0] * 12)
    if hte:
        w.add_format(
            "hover_thrust_estimate", [("float", "hover_thrust", 1), ("float", "hover_thrust_var", 1), ("bool", "valid", 1)]
        )
        th_est, valid = hover_thrust_estimate(f, tc[::5])
        for ti, h, ok in zip(tc[::5], th_est, valid, strict=True):
            w.add("hover_thrust_estimate", us(ti), h, 1e-4, bool(ok))
    return w.write(path)


def to_mavros_bag(
    f: SimFlight,
    path: Path,
    motors: Motors | None = Motors(900, 1000, 2000),
    imu: bool = True,
    state: bool = False,
    mocap_noise: float = 0.0003,
    pose_rate: float = 100.0,
    window: tuple[float, float] | None = None,
    constant: bool = False,
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
    seed: int = 6,
) -> Path:
    """``f`` as a mavros ROS 1 bag under motion capture (/mavros/vision_pose/pose: the truth plus
    ``mocap_noise`` m), RC out (PWM, uint16) unless ``motors`` is None, the IMU, and with ``state``
    /mavros/state. ``constant``: every RC out sample at ``motors.idle`` (a vehicle that never arms).
    ``origin``: where the motion-capture frame puts the take-off spot (m; a vehicle on a table)."""
    rng = np.random.default_rng(seed)
    ts = W.typestore(ros1=True)
    T = ts.types
    H, Tm = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    P, Q, V = T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"], T["geometry_msgs/msg/Vector3"]
    seq = [0]

    def hdr(t: float, frame: str) -> Any:
        ns = int(round((W.EPOCH + t) * 1e9))
        seq[0] += 1
        return H(seq=seq[0], stamp=Tm(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame)

    def bag(t: float) -> int:
        return int(round((W.EPOCH + t + 0.003 + rng.uniform(0, 0.003)) * 1e9))

    quat = lambda q: Q(x=q[1], y=q[2], z=q[3], w=q[0])  # noqa: E731
    PS, Pose = T["geometry_msgs/msg/PoseStamped"], T["geometry_msgs/msg/Pose"]
    t = np.arange(f.t[0], f.t[-1], 1.0 / pose_rate)
    t = t[_window(t, window)]
    p = np.column_stack([np.interp(t, f.t, f.p[:, k]) for k in range(3)]) + rng.normal(0, mocap_noise, (len(t), 3))
    p += np.asarray(origin, dtype=float)
    rpy = np.column_stack([np.interp(t, f.t, f.rpy[:, k]) for k in range(3)])
    msgs: W.Msgs = [
        (
            "/mavros/vision_pose/pose",
            PS.__msgtype__,
            [(bag(ti), PS(hdr(ti, "map"), Pose(P(*pi), quat(euler_to_quat(*r))))) for ti, pi, r in zip(t, p, rpy, strict=True)],
        )
    ]
    if imu:
        Imu, cov = T["sensor_msgs/msg/Imu"], np.zeros(9)
        sel = _window(f.imu_t, window)
        qi = np.column_stack([np.interp(f.imu_t[sel], f.t, f.rpy[:, k]) for k in range(3)])
        msgs.append(
            (
                "/mavros/imu/data",
                Imu.__msgtype__,
                [
                    (bag(ti), Imu(hdr(ti, "base_link"), quat(euler_to_quat(*r)), cov, V(*g), cov, V(*a), cov))
                    for ti, r, a, g in zip(f.imu_t[sel], qi, f.accel[sel], f.gyro[sel], strict=True)
                ],
            )
        )
    tc = np.arange(t[0], t[-1], 0.05)
    if motors is not None:
        RCOut = T["mavros_msgs/msg/RCOut"]
        armed = f.armed_at(tc)
        out = np.full(len(tc), motors.idle) if constant else motors.output(f.thrust_at(tc) * armed, armed)
        msgs.append(
            (
                "/mavros/rc/out",
                RCOut.__msgtype__,
                [
                    (bag(ti), RCOut(hdr(ti, ""), np.array([o] * 4 + [1500, 1500, 900, 900], dtype=np.uint16)))
                    for ti, o in zip(tc, np.round(out), strict=True)
                ],
            )
        )
    if state:
        State = T["mavros_msgs/msg/State"]
        tsx = tc[::20]
        msgs.append(
            (
                "/mavros/state",
                State.__msgtype__,
                [
                    (bag(ti), State(hdr(ti, ""), True, bool(a), True, False, "POSCTL", 4))
                    for ti, a in zip(tsx, f.armed_at(tsx), strict=True)
                ],
            )
        )
    return W.write_ros1(path, msgs, ts)


def parked(f: SimFlight, z: float = 0.11) -> SimFlight:
    """A vehicle that never flies: ``f``'s span, the pose held at ``z`` m, the IMU at rest."""
    p = np.tile((0.3, -0.2, z), (len(f.t), 1))
    accel = np.tile((0.0, 0.0, G), (len(f.imu_t), 1))
    end = float(f.t[-1]) + 10.0
    return replace(
        f, p=p, rpy=np.zeros_like(f.rpy), accel=accel, gyro=np.zeros_like(f.gyro), liftoff=end, touchdown=end, disarm=-1.0
    )


def twice(f: SimFlight) -> SimFlight:
    """``f`` flown twice in one log: the second flight right after the first log's end."""
    d = float(f.t[-1] - f.t[0]) + float(np.median(np.diff(f.t)))
    cat = lambda x, y: np.r_[x, y]  # noqa: E731
    return replace(
        f,
        t=cat(f.t, f.t + d), p=cat(f.p, f.p), rpy=cat(f.rpy, f.rpy), imu_t=cat(f.imu_t, f.imu_t + d),
        accel=cat(f.accel, f.accel), gyro=cat(f.gyro, f.gyro), cmd_t=cat(f.cmd_t, f.cmd_t + d),
        thrust=cat(f.thrust, f.thrust), name=f"{f.name}-twice",
        flights=((f.liftoff, f.touchdown), (f.liftoff + d, f.touchdown + d)),
        armed_spans=((0.0, f.disarm), (d, f.disarm + d)),
    )  # fmt: skip

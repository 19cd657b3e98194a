"""Write the synthetic flight as real log files: ROS 1 .bag, ROS 2 MCAP / sqlite3 (folder or bare
file) with mavros topics and types, a PX4 uXRCE-DDS (px4_msgs, NED/FRD) ROS 2 bag, all with
rosbags; sensor noise, motor vibration and transport latency included."""

from __future__ import annotations

import shutil
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from tmdc_console.core.frames import euler_to_quat

from .flights import YAW, Flight

EPOCH = 1_700_000_000  # s: header stamps = EPOCH + flight time
BOOT = 123.456  # s: PX4's boot clock at flight time 0
RATES = {"pose": 50.0, "vel": 50.0, "imu": 200.0, "att": 50.0, "sp": 20.0, "rc": 10.0, "state": 1.0}

MAVROS_DEFS = {  # as in mavros_msgs (what a real bag embeds)
    "mavros_msgs/msg/AttitudeTarget": "std_msgs/Header header\nuint8 type_mask\nuint8 IGNORE_ROLL_RATE=1\nuint8 IGNORE_PITCH_RATE=2\n"
    "uint8 IGNORE_YAW_RATE=4\nuint8 IGNORE_THRUST=64\nuint8 IGNORE_ATTITUDE=128\ngeometry_msgs/Quaternion orientation\n"
    "geometry_msgs/Vector3 body_rate\nfloat32 thrust\n",
    "mavros_msgs/msg/PositionTarget": "std_msgs/Header header\nuint8 coordinate_frame\nuint8 FRAME_LOCAL_NED=1\nuint16 type_mask\n"
    "uint16 IGNORE_PX=1\nuint16 IGNORE_PY=2\nuint16 IGNORE_PZ=4\nuint16 IGNORE_VX=8\nuint16 IGNORE_VY=16\nuint16 IGNORE_VZ=32\n"
    "uint16 IGNORE_AFX=64\nuint16 IGNORE_AFY=128\nuint16 IGNORE_AFZ=256\nuint16 FORCE=512\nuint16 IGNORE_YAW=1024\n"
    "uint16 IGNORE_YAW_RATE=2048\ngeometry_msgs/Point position\ngeometry_msgs/Vector3 velocity\n"
    "geometry_msgs/Vector3 acceleration_or_force\nfloat32 yaw\nfloat32 yaw_rate\n",
    "mavros_msgs/msg/RCIn": "std_msgs/Header header\nuint8 rssi\nuint16[] channels\n",
    "mavros_msgs/msg/State": "std_msgs/Header header\nbool connected\nbool armed\nbool guided\nbool manual_input\nstring mode\nuint8 system_status\n",
}
PX4_DEFS = {
    "px4_msgs/msg/VehicleOdometry": "uint64 timestamp\nuint64 timestamp_sample\nuint8 pose_frame\nfloat32[3] position\nfloat32[4] q\n"
    "uint8 velocity_frame\nfloat32[3] velocity\nfloat32[3] angular_velocity\nfloat32[3] position_variance\n"
    "float32[3] orientation_variance\nfloat32[3] velocity_variance\nuint8 reset_counter\nint8 quality\n",
    "px4_msgs/msg/SensorCombined": "uint64 timestamp\nfloat32[3] gyro_rad\nuint32 gyro_integral_dt\nint32 accelerometer_timestamp_relative\n"
    "float32[3] accelerometer_m_s2\nuint32 accelerometer_integral_dt\nuint8 accelerometer_clipping\nuint8 gyro_clipping\n"
    "uint8 accel_calibration_count\nuint8 gyro_calibration_count\n",
    "px4_msgs/msg/VehicleAttitudeSetpoint": "uint64 timestamp\nfloat32 roll_body\nfloat32 pitch_body\nfloat32 yaw_body\n"
    "float32 yaw_sp_move_rate\nfloat32[4] q_d\nfloat32[3] thrust_body\nbool reset_integral\nbool fw_control_yaw_wheel\n",
    "px4_msgs/msg/TrajectorySetpoint": "uint64 timestamp\nfloat32[3] position\nfloat32[3] velocity\nfloat32[3] acceleration\n"
    "float32[3] jerk\nfloat32 yaw\nfloat32 yawspeed\n",
}

Msgs = list[tuple[str, str, list[tuple[int, Any]]]]  # (topic, msgtype, [(bag time ns, message)])


def typestore(ros1: bool = False) -> Any:
    """ROS 2 Humble (ROS 1 Noetic) types plus mavros_msgs and px4_msgs: the texts above, and the
    project's own for the types they leave out (ExtendedState, RCOut, VehicleStatus, ...)."""
    from tmdc_console.logio.msgdefs import MAVROS, PX4

    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    types: dict = {}
    for name, text in {**MAVROS, **PX4, **MAVROS_DEFS, **PX4_DEFS}.items():
        types.update(get_types_from_msg(text, name))
    ts.register(types)
    return ts


def _times(f: Flight, rate: float, rng: np.random.Generator, jitter: float = 0.0) -> np.ndarray:
    t = np.arange(0.0, f.duration - 0.01, 1.0 / rate)
    return np.clip(t + rng.uniform(-jitter, jitter, len(t)), 0.0, f.duration - 0.002)


def imu_samples(f: Flight, rng: np.random.Generator, rate: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times, specific force (body FLU, with 0.1 m/s^2 noise and 87/143 Hz motor vibration) and gyro."""
    t = _times(f, rate, rng)
    s = f.at(t)
    flying = (t > f.t_liftoff - 0.5) & (t < f.t_land[1] + 0.3)
    vib = np.outer(np.sin(2 * np.pi * 87.0 * t), (0.8, 0.6, 1.5)) + np.outer(np.sin(2 * np.pi * 143.0 * t + 1.0), (0.5, 0.7, 0.9))
    acc = s["f_body"] + rng.normal(0, 0.1, (len(t), 3)) + vib * flying[:, None]
    gyro = rng.normal(0, 0.01, (len(t), 3)) + 0.05 * vib * flying[:, None]
    return t, acc, gyro


def mavros_messages(f: Flight, ts: Any, seed: int = 1, ros1: bool = False, latency: float = 0.004) -> Msgs:
    """The flight as mavros publishes it (ENU/FLU): pose, velocity, IMU, attitude set point (thrust
    0..1), position set point (PositionTarget), RC in, state."""
    rng = np.random.default_rng(seed)
    T = ts.types
    H, Tm = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    P, Q, V = T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"], T["geometry_msgs/msg/Vector3"]
    seq = [0]

    def hdr(t: float, frame: str) -> Any:
        ns = int(round((EPOCH + t) * 1e9))
        st = Tm(sec=ns // 10**9, nanosec=ns % 10**9)
        seq[0] += 1
        return H(seq=seq[0], stamp=st, frame_id=frame) if ros1 else H(stamp=st, frame_id=frame)

    def bag_ns(t: float) -> int:
        return int(round((EPOCH + t + latency + rng.uniform(0, 0.004)) * 1e9))

    out: Msgs = []
    t = _times(f, RATES["pose"], rng)
    s = f.at(t)
    pn = s["p"] + rng.normal(0, 0.003, s["p"].shape)
    PoseStamped, Pose = T["geometry_msgs/msg/PoseStamped"], T["geometry_msgs/msg/Pose"]
    out.append(
        (
            "/mavros/local_position/pose",
            PoseStamped.__msgtype__,
            [
                (bag_ns(ti), PoseStamped(hdr(ti, "map"), Pose(P(*p), Q(x=q[1], y=q[2], z=q[3], w=q[0]))))
                for ti, p, q in zip(t, pn, s["quat"], strict=True)
            ],
        )
    )
    TwistStamped, Twist = T["geometry_msgs/msg/TwistStamped"], T["geometry_msgs/msg/Twist"]
    vn = s["v"] + rng.normal(0, 0.01, s["v"].shape)
    out.append(
        (
            "/mavros/local_position/velocity_local",
            TwistStamped.__msgtype__,
            [(bag_ns(ti), TwistStamped(hdr(ti, "map"), Twist(V(*v), V(0.0, 0.0, 0.0)))) for ti, v in zip(t, vn, strict=True)],
        )
    )
    ti_, acc, gyro = imu_samples(f, rng, RATES["imu"])
    qi = f.at(ti_)["quat"]
    Imu, cov = T["sensor_msgs/msg/Imu"], np.zeros(9)
    out.append(
        (
            "/mavros/imu/data",
            Imu.__msgtype__,
            [
                (bag_ns(ti), Imu(hdr(ti, "base_link"), Q(x=q[1], y=q[2], z=q[3], w=q[0]), cov, V(*g), cov, V(*a), cov))
                for ti, q, g, a in zip(ti_, qi, gyro, acc, strict=True)
            ],
        )
    )
    t = _times(f, RATES["att"], rng)
    s = f.at(t)
    AT = T["mavros_msgs/msg/AttitudeTarget"]
    out.append(
        (
            "/mavros/setpoint_raw/attitude",
            AT.__msgtype__,
            [
                (
                    bag_ns(ti),
                    AT(
                        hdr(ti, "base_link"),
                        AT.IGNORE_ROLL_RATE | AT.IGNORE_PITCH_RATE,
                        Q(x=q[1], y=q[2], z=q[3], w=q[0]),
                        V(0.0, 0.0, 0.0),
                        th / 100.0,
                    ),
                )
                for ti, q, th in zip(t, s["quat"], s["thrust"], strict=True)
            ],
        )
    )
    PT = T["mavros_msgs/msg/PositionTarget"]
    msgs = []
    for ti in _times(f, RATES["sp"], rng):
        mode, p, v = f.setpoint_at(ti)
        mask = PT.IGNORE_AFX | PT.IGNORE_AFY | PT.IGNORE_AFZ | PT.IGNORE_YAW_RATE
        mask |= PT.IGNORE_VX | PT.IGNORE_VY | (PT.IGNORE_PZ if mode == "vz" else PT.IGNORE_VZ)
        msgs.append((bag_ns(ti), PT(hdr(ti, "map"), PT.FRAME_LOCAL_NED, mask, P(*p), V(*v), V(0.0, 0.0, 0.0), YAW, 0.0)))
    out.append(("/mavros/setpoint_raw/local", PT.__msgtype__, msgs))
    RC = T["mavros_msgs/msg/RCIn"]
    out.append(
        (
            "/mavros/rc/in",
            RC.__msgtype__,
            [
                (bag_ns(ti), RC(hdr(ti, ""), 100, np.array([1500, 1500, 1100 + int(ti * 10), 1500, 1900, 1000], dtype=np.uint16)))
                for ti in _times(f, RATES["rc"], rng)
            ],
        )
    )
    State = T["mavros_msgs/msg/State"]
    out.append(
        (
            "/mavros/state",
            State.__msgtype__,
            [
                (
                    bag_ns(ti),
                    State(hdr(ti, ""), True, 1.0 < ti < f.t_land[1] + 1.0, True, False, "OFFBOARD" if ti > 1.5 else "POSCTL", 4),
                )
                for ti in _times(f, RATES["state"], rng)
            ],
        )
    )
    return out


def px4_messages(f: Flight, ts: Any, seed: int = 2) -> Msgs:
    """The flight as PX4's uXRCE-DDS bridge publishes it: px4_msgs, NED world, FRD body, stamps in
    microseconds of the autopilot's boot clock. Conversions written out by hand (not via logio)."""
    rng = np.random.default_rng(seed)
    T = ts.types

    def us(t: float) -> int:
        return int(round((BOOT + t) * 1e6))

    def bag_ns(t: float) -> int:
        return int(round((EPOCH + t + 0.006 + rng.uniform(0, 0.003)) * 1e9))

    f32 = lambda *x: np.array(x, dtype=np.float32)  # noqa: E731
    out: Msgs = []
    t = _times(f, 100.0, rng)
    s = f.at(t)
    Odo = T["px4_msgs/msg/VehicleOdometry"]
    msgs = []
    for ti, p, v, r in zip(t, s["p"] + rng.normal(0, 0.003, s["p"].shape), s["v"], s["rpy"], strict=True):
        q = euler_to_quat(r[0], -r[1], np.pi / 2 - r[2])  # FRD->NED: same roll, pitch negated, yaw from north clockwise
        msgs.append(
            (
                bag_ns(ti),
                Odo(
                    us(ti),
                    us(ti),
                    1,
                    f32(p[1], p[0], -p[2]),
                    f32(*q),
                    1,
                    f32(v[1], v[0], -v[2]),
                    f32(0, 0, 0),
                    f32(0, 0, 0),
                    f32(0, 0, 0),
                    f32(0, 0, 0),
                    0,
                    100,
                ),
            )
        )
    out.append(("/fmu/out/vehicle_odometry", Odo.__msgtype__, msgs))
    ti_, acc, gyro = imu_samples(f, rng, 200.0)
    SC = T["px4_msgs/msg/SensorCombined"]
    out.append(
        (
            "/fmu/out/sensor_combined",
            SC.__msgtype__,
            [
                (bag_ns(ti), SC(us(ti), f32(g[0], -g[1], -g[2]), 5000, 0, f32(a[0], -a[1], -a[2]), 5000, 0, 0, 1, 1))
                for ti, a, g in zip(ti_, acc, gyro, strict=True)
            ],
        )
    )
    t = _times(f, 50.0, rng)
    s = f.at(t)
    AS = T["px4_msgs/msg/VehicleAttitudeSetpoint"]
    out.append(
        (
            "/fmu/out/vehicle_attitude_setpoint",
            AS.__msgtype__,
            [
                (
                    bag_ns(ti),
                    AS(
                        us(ti),
                        r[0],
                        -r[1],
                        np.pi / 2 - r[2],
                        0.0,
                        f32(*euler_to_quat(r[0], -r[1], np.pi / 2 - r[2])),
                        f32(0, 0, -th / 100),
                        False,
                        False,
                    ),
                )
                for ti, r, th in zip(t, s["rpy"], s["thrust"], strict=True)
            ],
        )
    )
    TS = T["px4_msgs/msg/TrajectorySetpoint"]
    msgs = []
    nan = np.nan
    for ti in _times(f, 20.0, rng):
        mode, p, v = f.setpoint_at(ti)
        pos = f32(p[1], p[0], nan if mode == "vz" else -p[2])
        msgs.append(
            (bag_ns(ti), TS(us(ti), pos, f32(v[1], v[0], -v[2]), f32(nan, nan, nan), f32(nan, nan, nan), np.pi / 2 - YAW, nan))
        )
    out.append(("/fmu/in/trajectory_setpoint", TS.__msgtype__, msgs))
    return out


def write_ros2(path: Path, msgs: Msgs, ts: Any, storage: str = "mcap", bare: bool = False) -> Path:
    """A rosbag2 folder (MCAP or sqlite3) with the definitions embedded; ``bare``: just the file."""
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    folder = path.with_suffix("") if bare else path
    w = Writer(folder, version=9, storage_plugin=plugin)
    w.open()
    try:
        _write_all(w, msgs, lambda m, ty: ts.serialize_cdr(m, ty), lambda topic, ty: w.add_connection(topic, ty, typestore=ts))
    finally:
        w.close()
    if not bare:
        return folder
    inner = next(folder.glob("*.mcap" if storage == "mcap" else "*.db3"))
    target = path.with_suffix(".mcap" if storage == "mcap" else ".db3")
    shutil.move(inner, target)
    shutil.rmtree(folder)
    return target


def write_ros1(path: Path, msgs: Msgs, ts: Any) -> Path:
    """A ROS 1 .bag (definitions and md5 sums in the connection records)."""
    w = Writer1(path)
    w.open()
    try:
        _write_all(w, msgs, lambda m, ty: ts.serialize_ros1(m, ty), lambda topic, ty: w.add_connection(topic, ty, typestore=ts))
    finally:
        w.close()
    return path


def _write_all(w: Any, msgs: Msgs, ser: Callable[[Any, str], Any], add: Callable[[str, str], Any]) -> None:
    conns = {topic: add(topic, ty) for topic, ty, _ in msgs}
    rows: Iterable = sorted(((ns, topic, ty, m) for topic, ty, items in msgs for ns, m in items), key=lambda r: r[0])
    for ns, topic, ty, m in rows:
        w.write(conns[topic], ns, ser(m, ty))


def count(msgs: Msgs) -> dict[str, int]:
    return {topic: len(items) for topic, _, items in msgs}


#: the hover thrust estimate a PX4 log carries with ``hte=True``: valid from this long after
#: lift-off to the landing, following the hover thrust with this time constant (s)
HTE_VALID_AFTER, HTE_TAU = 3.0, 15.0


def hover_thrust_estimate(f: Flight, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What PX4's estimator would publish (normalized thrust, valid): the hover thrust before the
    grasp, then a first-order approach to the grasp's, time constant :data:`HTE_TAU`."""
    h0, h1 = f.hover_pct / 100.0, f.hover_pct * f.grasp_ratio / 100.0
    after = np.clip(t - f.t_grasp, 0.0, None)
    h = np.where(t < f.t_grasp, h0, h1 - (h1 - h0) * np.exp(-after / HTE_TAU))
    valid = (t > f.t_liftoff + HTE_VALID_AFTER) & (t < f.t_land[1])
    return h, valid


def write_ulog(path: Path, f: Flight, seed: int = 3, cut: int | None = None, hte: bool = False) -> tuple[Path, dict[str, int]]:
    """The flight as a PX4 ULog (NED/FRD, us since boot). Returns the path and samples per topic.
    ``hte``: with PX4's hover_thrust_estimate (see :func:`hover_thrust_estimate`), after the others."""
    from .ulog_writer import ULogWriter

    rng = np.random.default_rng(seed)
    w = ULogWriter(start_us=int(BOOT * 1e6))
    w.add_format("vehicle_local_position", [("float", n, 1) for n in ("x", "y", "z", "vx", "vy", "vz")])
    w.add_format("vehicle_attitude", [("float", "q", 4)])
    w.add_format(
        "sensor_combined", [("float", "gyro_rad", 3), ("uint32_t", "gyro_integral_dt", 1), ("float", "accelerometer_m_s2", 3)]
    )
    w.add_format("vehicle_attitude_setpoint", [("float", "q_d", 4), ("float", "thrust_body", 3)])
    w.add_format("trajectory_setpoint", [("float", "position", 3), ("float", "velocity", 3), ("float", "yaw", 1)])
    w.add_format("input_rc", [("uint16_t", "values", 18), ("uint8_t", "channel_count", 1)])
    if hte:
        w.add_format(
            "hover_thrust_estimate", [("float", "hover_thrust", 1), ("float", "hover_thrust_var", 1), ("bool", "valid", 1)]
        )

    def us(t: float) -> int:
        return int(round((BOOT + t) * 1e6))

    counts: dict[str, int] = {}
    t = _times(f, 50.0, rng)
    s = f.at(t)
    for ti, p, v in zip(t, s["p"] + rng.normal(0, 0.003, s["p"].shape), s["v"], strict=True):
        w.add("vehicle_local_position", us(ti), p[1], p[0], -p[2], v[1], v[0], -v[2])
    counts["vehicle_local_position"] = len(t)
    t = _times(f, 100.0, rng)
    for ti, r in zip(t, f.at(t)["rpy"], strict=True):
        w.add("vehicle_attitude", us(ti), euler_to_quat(r[0], -r[1], np.pi / 2 - r[2]))
    counts["vehicle_attitude"] = len(t)
    ti_, acc, gyro = imu_samples(f, rng, 200.0)
    for ti, a, g in zip(ti_, acc, gyro, strict=True):
        w.add("sensor_combined", us(ti), [g[0], -g[1], -g[2]], 5000, [a[0], -a[1], -a[2]])
    counts["sensor_combined"] = len(ti_)
    t = _times(f, 50.0, rng)
    s = f.at(t)
    for ti, r, th in zip(t, s["rpy"], s["thrust"], strict=True):
        w.add("vehicle_attitude_setpoint", us(ti), euler_to_quat(r[0], -r[1], np.pi / 2 - r[2]), [0.0, 0.0, -th / 100])
    counts["vehicle_attitude_setpoint"] = len(t)
    t = _times(f, 20.0, rng)
    for ti in t:
        mode, p, v = f.setpoint_at(ti)
        w.add(
            "trajectory_setpoint", us(ti), [p[1], p[0], np.nan if mode == "vz" else -p[2]], [v[1], v[0], -v[2]], np.pi / 2 - YAW
        )
    counts["trajectory_setpoint"] = len(t)
    t = _times(f, 10.0, rng)
    for ti in t:
        w.add("input_rc", us(ti), [1500] * 4 + [1900] + [1000] * 13, 8)
    counts["input_rc"] = len(t)
    if hte:
        t = _times(f, 20.0, rng)
        for ti, h, ok in zip(t, *hover_thrust_estimate(f, t), strict=True):
            w.add("hover_thrust_estimate", us(ti), h, 1e-4, bool(ok))
        counts["hover_thrust_estimate"] = len(t)
    return w.write(path, cut), counts


def odd_messages(ts: Any, ros1: bool = False, n: int = 600, seed: int = 5) -> Msgs:
    """Layouts that vary from message to message, for the raw reader: frame ids of changing length
    (empty, non-ASCII), Odometry (two strings, body twist), RC and Joy sequences of changing length
    (none, more than kept), set point masks, all-zero quaternions, an IMU on another clock."""
    rng = np.random.default_rng(seed)
    T = ts.types
    H, Tm = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    P, Q, V = T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"], T["geometry_msgs/msg/Vector3"]
    Odo, Pose, Twist = T["nav_msgs/msg/Odometry"], T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/Twist"]
    PWC, TWC = T["geometry_msgs/msg/PoseWithCovariance"], T["geometry_msgs/msg/TwistWithCovariance"]
    Imu, Joy, RC, AT = (
        T["sensor_msgs/msg/Imu"],
        T["sensor_msgs/msg/Joy"],
        T["mavros_msgs/msg/RCIn"],
        T["mavros_msgs/msg/AttitudeTarget"],
    )

    def hdr(ns: int, frame: str, i: int) -> Any:
        st = Tm(sec=ns // 10**9, nanosec=ns % 10**9)
        return H(seq=i, stamp=st, frame_id=frame) if ros1 else H(stamp=st, frame_id=frame)

    names = ["odom", "", "a", "map_long_frame_name", "\u00e9"]
    odo, imu, joy, rc, at = [], [], [], [], []
    for i in range(n):
        ns = EPOCH * 10**9 + i * 10_000_000
        fr = names[i % 5] if i % 7 else names[(i // 7) % 5]
        q = rng.normal(size=4)
        q = np.zeros(4) if i % 97 == 0 else q / np.linalg.norm(q)
        quat = Q(x=q[1], y=q[2], z=q[3], w=q[0])
        p = rng.normal(size=3) + [0.0, 0.0, 1.0 + np.sin(i / 300)]
        cov = rng.normal(size=36)
        pose = PWC(Pose(P(*p), quat), cov)
        twist = TWC(Twist(V(*rng.normal(size=3)), V(0.0, 0.0, 0.0)), cov)
        odo.append((ns + 2_000_000, Odo(hdr(ns, fr, i), fr[::-1] + "x" * (i % 3), pose, twist)))
        cv = [rng.normal(size=9) for _ in range(3)]
        stamp = ns + 5_000_000_000 - (500_000_000 if i == n // 2 else 0)
        imu.append(
            (ns + 1_000_000, Imu(hdr(stamp, fr, i), quat, cv[0], V(*rng.normal(size=3)), cv[1], V(*rng.normal(size=3)), cv[2]))
        )
        if i % 3 == 0:
            axes = rng.normal(size=i % 11).astype(np.float32)
            joy.append((ns, Joy(hdr(ns, fr, i), axes, rng.integers(0, 2, size=i % 5).astype(np.int32))))
            chans = rng.integers(900, 2100, size=[6, 18, 40, 0, 3][(i // 3) % 5]).astype(np.uint16)
            rc.append((ns, RC(hdr(ns, fr, i), i % 256, chans)))
        at.append((ns, AT(hdr(ns, fr, i), [0, 64, 128, 192][i % 4], quat, V(*rng.normal(size=3)), float(rng.uniform()))))
    return [
        ("/mavros/local_position/odom", Odo.__msgtype__, odo),
        ("/mavros/imu/data", Imu.__msgtype__, imu),
        ("/joy", Joy.__msgtype__, joy),
        ("/mavros/rc/in", RC.__msgtype__, rc),
        ("/mavros/setpoint_raw/attitude", AT.__msgtype__, at),
    ]

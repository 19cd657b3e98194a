"""A "real" flight flown by the simulator on a different vehicle, logged as a mavros bag.

The log starts ``delta`` seconds before the simulated flight's t = 0 (the vehicle idles on the
ground meanwhile), with its own noise and motor vibration on the IMU, so the comparison must find
the time offset itself.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import yaml

from tmdc_console.loop.headless import run_headless
from tmdc_console.recording import load_recording
from tmdc_console.vehicle import VEHICLE_DIR

from . import writers as W

SCENARIO = {
    "name": "real_grasp",
    "workspace": "open",
    "phases": [{"takeoff": {"z": 0.5}}, {"hover": {"z": 0.5, "duration": 14.0}}, {"land": {}}],
    "events": [{"at": {"phase": "hover", "after": 6.0}, "grasp": {"mass": 0.6, "where": "centre"}}],
}


def variant_vehicle(path: Path, mass_factor: float = 1.2, motor_tau: float = 0.07, name: str = "heavy_quad") -> Path:
    """paper_quad with its total mass scaled (on the airframe) and another motor lag."""
    data = yaml.safe_load((VEHICLE_DIR / "paper_quad.yaml").read_text())
    total = data["airframe"]["mass"] + data["gripper"]["mass"]
    data["airframe"]["mass"] = round(data["airframe"]["mass"] + total * (mass_factor - 1), 4)
    data["rotors"]["motor_tau"] = motor_tau
    data["name"] = name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def fly(tmp: Path, vehicle: Path, seed: int = 11) -> tuple[Path, Any]:
    """Fly SCENARIO headless on ``vehicle``; returns the recording folder and the run result."""
    sc = tmp / "real_grasp.yaml"
    sc.write_text(yaml.safe_dump(SCENARIO, sort_keys=False))
    result = run_headless(sc, "tmdc", seed, tmp / "real", vehicle=vehicle, plots=False)
    return tmp / "real" / "recording", result


def recording_to_mavros(
    rec: Path, out: Path, delta: float, seed: int = 5, setpoints: bool = False, storage: str = "mcap"
) -> Path:
    """Write the recording as a mavros ROS 2 bag: pose/velocity from the estimate, IMU with extra
    noise and vibration, the command as AttitudeTarget (thrust 0..1); ``delta`` s of idle first."""
    r = load_recording(rec)
    rng = np.random.default_rng(seed)
    ts = W.typestore()
    T = ts.types
    H, Tm = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    P, Q, V = T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"], T["geometry_msgs/msg/Vector3"]

    def hdr(t: float, frame: str) -> Any:
        ns = int(round((W.EPOCH + delta + t) * 1e9))
        return H(stamp=Tm(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame)

    def bag(t: float) -> int:
        return int(round((W.EPOCH + delta + t + 0.003 + rng.uniform(0, 0.003)) * 1e9))

    e, imu, cmd = r.estimate, r.imu, r.command
    idle = np.arange(-delta, 0.0, 1 / 80.0)
    quat = lambda q: Q(x=q[1], y=q[2], z=q[3], w=q[0])  # noqa: E731
    PS, Pose = T["geometry_msgs/msg/PoseStamped"], T["geometry_msgs/msg/Pose"]
    TS, Tw = T["geometry_msgs/msg/TwistStamped"], T["geometry_msgs/msg/Twist"]
    pose, vel, imus, att = [], [], [], []
    for t in idle:
        pose.append((bag(t), PS(hdr(t, "map"), Pose(P(*(e["p"][0] + rng.normal(0, 0.002, 3))), quat(e["quat"][0])))))
        vel.append((bag(t), TS(hdr(t, "map"), Tw(V(*rng.normal(0, 0.005, 3)), V(0.0, 0.0, 0.0)))))
    for t, p, q, v in zip(e["t"], e["p"], e["quat"], e["v"], strict=True):
        pose.append((bag(t), PS(hdr(t, "map"), Pose(P(*p), quat(q)))))
        vel.append((bag(t), TS(hdr(t, "map"), Tw(V(*v), V(0.0, 0.0, 0.0)))))
    Imu, cov = T["sensor_msgs/msg/Imu"], np.zeros(9)
    # on the ground the accelerometer reads gravity plus the same bias it has in flight
    from tmdc_console.recording import specific_force_body

    tr = r.truth
    idx = np.clip(np.searchsorted(tr["t"], imu["t"]), 0, len(tr["t"]) - 1)
    ideal = np.array([specific_force_body(a, q) for a, q in zip(tr["a"][idx], tr["quat"][idx], strict=True)])
    rest = np.array([0.0, 0.0, 9.81]) + np.median(imu["accel"] - ideal, axis=0)
    t_all = np.r_[idle, imu["t"]]
    acc_all = np.r_[np.tile(rest, (len(idle), 1)), imu["accel"]]
    gyr_all = np.r_[np.zeros((len(idle), 3)), imu["gyro"]]
    thr_i = np.interp(t_all, cmd["t"], cmd["thrust"], left=0.0)
    vib = np.outer(np.sin(2 * np.pi * 37.0 * t_all), (0.3, 0.2, 0.4)) * (thr_i > 20)[:, None]
    acc_all = acc_all + rng.normal(0, 0.05, acc_all.shape) + vib
    qi = e["quat"][np.clip(np.searchsorted(e["t"], t_all), 0, len(e["t"]) - 1)]
    for t, q, a, g in zip(t_all, qi, acc_all, gyr_all, strict=True):
        imus.append((bag(t), Imu(hdr(t, "base_link"), quat(q), cov, V(*g), cov, V(*a), cov)))
    AT = T["mavros_msgs/msg/AttitudeTarget"]
    from tmdc_console.core.frames import euler_to_quat

    yaw_at = lambda t: float(np.interp(t, e["t"], e["rpy"][:, 2]))  # noqa: E731
    for t in idle:
        att.append((bag(t), AT(hdr(t, "base_link"), 7, quat(euler_to_quat(0, 0, yaw_at(0.0))), V(0.0, 0.0, 0.0), 0.0)))
    for t, th, ro, pi in zip(cmd["t"], cmd["thrust"], cmd["roll"], cmd["pitch"], strict=True):
        att.append((bag(t), AT(hdr(t, "base_link"), 7, quat(euler_to_quat(ro, pi, yaw_at(t))), V(0.0, 0.0, 0.0), th / 100.0)))
    msgs: W.Msgs = [
        ("/mavros/local_position/pose", PS.__msgtype__, pose),
        ("/mavros/local_position/velocity_local", TS.__msgtype__, vel),
        ("/mavros/imu/data", Imu.__msgtype__, imus),
        ("/mavros/setpoint_raw/attitude", AT.__msgtype__, att),
    ]
    if setpoints:
        PT = T["mavros_msgs/msg/PositionTarget"]
        sp = r.setpoint
        items = []
        for t, p, v, m, yaw in zip(sp["t"], sp["p"], sp["v"], sp["modes"], sp["yaw"], strict=True):
            mask = PT.IGNORE_AFX | PT.IGNORE_AFY | PT.IGNORE_AFZ | PT.IGNORE_YAW_RATE
            for i, mode in enumerate(m):
                mask |= (PT.IGNORE_PX << i) if mode == "velocity" else 0
            items.append((bag(t), PT(hdr(t, "map"), PT.FRAME_LOCAL_NED, mask, P(*p), V(*v), V(0.0, 0.0, 0.0), float(yaw), 0.0)))
        msgs.append(("/mavros/setpoint_raw/local", PT.__msgtype__, items))
    return W.write_ros2(out, msgs, ts, storage)

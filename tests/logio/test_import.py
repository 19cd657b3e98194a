"""Import real bag files (every format rosbags writes) and ULogs; recover the known flight."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from tmdc_console.logio import frames, grid, load_log
from tmdc_console.logio.mapping import mapping_from_dict

from . import writers as W
from .flights import Flight

FLIGHT = Flight()


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, dict[str, int], float]]:
    """name -> (path, messages per topic, source clock of flight time 0 in s)."""
    tmp = tmp_path_factory.mktemp("bags")
    ts2, ts1 = W.typestore(), W.typestore(ros1=True)
    m2, m1 = W.mavros_messages(FLIGHT, ts2), W.mavros_messages(FLIGHT, ts1, ros1=True)
    px = W.px4_messages(FLIGHT, ts2)
    return {
        "ros1": (W.write_ros1(tmp / "flight.bag", m1, ts1), W.count(m1), W.EPOCH),
        "ros2-mcap": (W.write_ros2(tmp / "mcap", m2, ts2, "mcap"), W.count(m2), W.EPOCH),
        "ros2-sqlite3": (W.write_ros2(tmp / "db3", m2, ts2, "sqlite3"), W.count(m2), W.EPOCH),
        "bare-mcap": (W.write_ros2(tmp / "bare.mcap", m2, ts2, "mcap", bare=True), W.count(m2), W.EPOCH),
        "bare-db3": (W.write_ros2(tmp / "bare.db3", m2, ts2, "sqlite3", bare=True), W.count(m2), W.EPOCH),
        "px4-ned": (W.write_ros2(tmp / "px4", px, ts2, "mcap"), W.count(px), W.BOOT),
    }


def _check_flight(log, clock0: float) -> None:
    g = grid(log)
    truth = FLIGHT.at(g.t + (log.t0_ns / 1e9 - clock0))
    fly = (g.t > 1.0) & (g.t < 28.5)
    err = np.abs(g.p - truth["p"])[fly]
    assert np.percentile(err, 99, axis=0).max() < 0.012, "position (ENU) within the pose noise"
    assert np.abs(g.v - truth["v"])[fly].max() < 0.05
    att = np.abs(np.angle(np.exp(1j * (g.rpy - truth["rpy"]))))[fly]
    assert att.max() < 0.01, "attitude (ZYX, ENU/FLU) recovered"
    assert abs(np.nanmedian(g.f_body[fly, 2]) - 9.81) < 0.05, "accelerometer reads +g up in FLU"
    hover = (g.t > 7) & (g.t < 8.5)
    assert abs(np.nanmedian(g.thrust[hover]) - 50.0) < 0.5, "thrust in %"
    kinds = [p.kind for p in log.phases]
    assert kinds == ["ground", "takeoff", "hover", "move", "hover", "land", "ground"]
    t_truth = lambda t: t + (log.t0_ns / 1e9 - clock0)  # noqa: E731
    to, h0, mv, h1, ld = log.phases[1:6]
    assert abs(t_truth(to.start) - FLIGHT.t_liftoff) < 0.5 and abs(t_truth(to.end) - FLIGHT.t_hover) < 0.6
    assert abs(t_truth(mv.start) - FLIGHT.t_move[0]) < 0.6 and abs(t_truth(mv.end) - FLIGHT.t_move[1]) < 0.6
    assert abs(t_truth(ld.start) - FLIGHT.t_land[0]) < 0.6 and abs(t_truth(ld.end) - FLIGHT.t_land[1]) < 0.6
    assert np.allclose(h0.target, (0.0, 0.3, 1.0), atol=0.01) and np.allclose(h1.target, (1.0, 0.3, 1.0), atol=0.01)
    det = [e for e in log.events if e.source == "detected"]
    assert [e.kind for e in det] == ["takeoff", "grasp", "push", "touchdown"]
    takeoff, grasp, push, touchdown = det
    assert takeoff.t == to.start, "the take-off event is the phases' own transition"
    assert grasp.confidence >= 0.7 and push.confidence >= 0.7, (grasp.confidence, push.confidence)
    assert not log.candidates, "nothing else looked like an event"
    assert touchdown.t == pytest.approx(ld.end) and not touchdown.params["hard"]
    assert all(a.end == b.start for a, b in zip(log.phases, log.phases[1:], strict=False)), "the phases partition the log"
    assert abs(t_truth(grasp.t) - FLIGHT.t_grasp) < 0.1
    assert abs(grasp.params["mass_ratio"] - FLIGHT.grasp_ratio) < 0.02
    assert abs(t_truth(push.t) - FLIGHT.t_push) < 0.1
    # the external acceleration (what the thrust does not explain) is the push itself: -4 m/s^2 for 0.3 s
    assert push.params["accel"][2] < -3.0 and push.params["duration"] == pytest.approx(0.3, abs=0.1)


@pytest.mark.parametrize("name", ["ros1", "ros2-mcap", "ros2-sqlite3", "bare-mcap", "bare-db3", "px4-ned"])
def test_every_format_recovers_the_flight(bags, name: str) -> None:
    path, counts, clock0 = bags[name]
    log = load_log(path)
    assert log.format == {"bare-mcap": "ros2-mcap", "bare-db3": "ros2-sqlite3", "px4-ned": "ros2-mcap"}.get(name, name)
    assert {t.topic: t.count for t in log.topics} == counts, "every message accounted for"
    for role, series in log.series.items():
        stat = next(t for t in log.topics if t.topic == series.topic)
        assert len(series) == stat.count, f"{role}: no message lost"
    assert not [n for n in log.notes if "shipped" in n], "custom types decoded from the definitions in the file"
    _check_flight(log, clock0)


def test_mavros_custom_types_round_trip(bags) -> None:
    log = load_log(bags["ros1"][0])
    sp = log["position_setpoint"]
    assert sp.msgtype == "mavros_msgs/msg/PositionTarget"
    climb = (sp.t > 1.0) & (sp.t < 5.0)
    assert (~sp["pos_mode"][climb, 2]).all() and sp["pos_mode"][climb, :2].all(), "type_mask: z in velocity mode"
    assert np.allclose(sp["v"][climb, 2], 0.25)
    assert np.allclose(sp["yaw"], 0.4, atol=1e-6)
    assert log["rc"]["channels"].shape[1] >= 6 and log["rc"]["channels"][0, 4] == 1900
    kinds = [e.kind for e in log.events if e.source == "logged"]
    assert kinds.count("arm") == 1 and kinds.count("disarm") == 1 and "mode" in kinds


def test_px4_clock_and_ned(bags) -> None:
    log = load_log(bags["px4-ned"][0])
    assert log["pose"].frames == "ned/frd -> enu/flu"
    assert abs(log.t0_ns / 1e9 - W.BOOT) < 0.02, "stamps on the autopilot's clock, shared by every topic"


def test_mapping_file_overrides_detection(tmp_path: Path) -> None:
    """A mocap pose in NED on a topic no shipped mapping knows, named by a mapping file."""
    ts = W.typestore()
    msgs = W.mavros_messages(FLIGHT, ts)
    pose = next(m for m in msgs if m[0] == "/mavros/local_position/pose")
    for _, m in pose[2]:
        p, q = m.pose.position, m.pose.orientation
        p.x, p.y, p.z = p.y, p.x, -p.z
        qn = frames.attitudes_to(np.array([[q.w, q.x, q.y, q.z]]), "ned", "frd")[0]
        q.w, q.x, q.y, q.z = (float(x) for x in qn)
    bag = W.write_ros2(tmp_path / "rig", [("/rig/body", pose[1], pose[2])], ts)
    plain = load_log(bag)  # the generic mapping finds the PoseStamped but must assume ENU: z comes out negative
    assert plain["pose"].frames == "enu/flu" and np.nanmin(grid(plain).p[:, 2]) < -0.9
    mfile = tmp_path / "rig.yaml"
    mfile.write_text(yaml.safe_dump({"name": "rig", "roles": {"pose": [{"topic": "/rig/*", "world": "ned", "body": "frd"}]}}))
    log = load_log(bag, mfile)
    g = grid(log)
    truth = FLIGHT.at(g.t + (log.t0_ns / 1e9 - W.EPOCH))
    assert np.percentile(np.abs(g.p - truth["p"]), 99) < 0.012
    assert np.abs(np.angle(np.exp(1j * (g.rpy - truth["rpy"])))).max() < 0.01
    bad = mapping_from_dict({"roles": {"pose": [{"topic": "/nope"}]}}, "m.yaml")
    with pytest.raises(ValueError, match="asks for pose from /nope"):
        load_log(bag, bad)


def test_ulog_imports_with_the_right_topics(tmp_path: Path) -> None:
    path, counts = W.write_ulog(tmp_path / "flight.ulg", FLIGHT)
    log = load_log(path)
    assert log.format == "ulog"
    assert {t.topic: t.count for t in log.topics} == counts
    roles = {t.topic: t.role for t in log.topics}
    assert roles == {
        "vehicle_local_position": "pose",
        "vehicle_attitude": "attitude",
        "sensor_combined": "imu",
        "vehicle_attitude_setpoint": "attitude_setpoint",
        "trajectory_setpoint": "position_setpoint",
        "input_rc": "rc",
    }
    assert abs(log.t0_ns / 1e9 - W.BOOT) < 0.02
    _check_flight(log, W.BOOT)


@pytest.mark.parametrize("world,body", [("ned", "frd"), ("yup", "flu"), ("enu", "frd"), ("ned", "flu")])
def test_frame_round_trips(world: str, body: str) -> None:
    rng = np.random.default_rng(0)
    v = rng.normal(size=(50, 3))
    assert np.allclose(frames.enu_to_world(frames.world_vectors(v, world), world), v)
    assert np.allclose(frames.flu_to_body(frames.body_vectors(v, body), body), v)
    q = rng.normal(size=(50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    back = frames.attitudes(frames.attitudes_to(q, world, body), world, body)
    assert np.allclose(np.abs(np.einsum("ij,ij->i", back, q)), 1.0)
    # a body vector rotated to the world equals the world vector converted directly
    q_src = frames.attitudes_to(q, world, body)
    v_src_world = frames.rotate_body_to_world(q_src, v)
    assert np.allclose(frames.world_vectors(v_src_world, world), frames.rotate_body_to_world(q, frames.body_vectors(v, body)))


def test_ned_conventions_by_hand() -> None:
    """North-east-down and forward-right-down against values worked out by hand."""
    assert np.allclose(frames.world_vectors(np.array([[1.0, 2.0, 3.0]]), "ned"), [[2.0, 1.0, -3.0]])
    assert np.allclose(frames.body_vectors(np.array([[0.0, 0.0, -9.81]]), "frd"), [[0.0, 0.0, 9.81]])
    # NED heading 0 (north) is ENU yaw +90 deg; a nose-up pitch in FRD is negative pitch in FLU
    from tmdc_console.core.frames import euler_to_quat

    q = frames.attitudes(euler_to_quat(0.1, 0.2, 0.0)[None], "ned", "frd")
    assert np.allclose(frames.quat_to_rpy(q)[0], [0.1, -0.2, np.pi / 2])
    assert np.allclose(frames.yaw_to_enu(np.array([0.0, np.pi / 2]), "ned"), [np.pi / 2, 0.0])


def test_own_recording_round_trip(tmp_path: Path) -> None:
    """The console's recordings (ROS 2 MCAP, tmdc_msgs embedded) read back with no message lost."""
    from tests.recording.synthetic import Run
    from tmdc_console.recording import load_recording

    run = Run(400)
    rec = tmp_path / "rec"
    run.record(rec)
    log = load_log(rec, detect=False)
    ref = load_recording(rec)
    assert {t.topic: t.count for t in log.topics} == ref.topics
    assert np.allclose(log["pose"]["p"], ref.estimate["p"]) and np.allclose(log["pose"]["v"], ref.estimate["v"])
    assert np.allclose(log["imu"]["accel"], ref.imu["accel"]) and np.allclose(log["thrust"]["thrust"], ref.command["thrust"])
    assert np.array_equal(log["position_setpoint"]["pos_mode"], ref.setpoint["modes"] == "position")
    assert [e.kind for e in log.events] == [k for _, k, _ in ref.events]


def test_a_quick_look_at_a_log_imports_no_controller_and_no_scipy(tmp_path: Path) -> None:
    """`logs info` stays within 2x of the reader library's own parse (bench_log_review.py) by not
    importing the controller's gain models, the simulator or scipy; and it uses the same g."""
    import subprocess
    import sys

    from tmdc_console.core.gains import GRAVITY

    assert frames.GRAVITY == GRAVITY
    path, _ = W.write_ulog(tmp_path / "f.ulg", FLIGHT)
    code = (
        "import sys, io, contextlib\n"
        "from tmdc_console.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        f"    assert main(['logs', 'info', {str(path)!r}]) == 0\n"
        "heavy = sorted(m for m in sys.modules if m.startswith(('tmdc_console.core', 'scipy', 'rosbags.highlevel', 'pybullet', 'matplotlib')))\n"
        "print(heavy)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out

"""Offboard attitude control over UDP loopback against the test vehicle (a separate process
flying its own PyBullet vehicle at x1): dry run, a full flight with a 15 N push, link loss."""

from __future__ import annotations

import threading
import time

import pytest

from tmdc_console.hil.async_recorder import AsyncRecorder
from tmdc_console.hil.link import read_tlog
from tmdc_console.hil.plant import ArmingRefused, LinkState
from tmdc_console.hil.session import HilSession
from tmdc_console.hil.state import TlogReplay
from tmdc_console.recording import Recorder, load_recording

from .conftest import free_port
from .flights import assert_good_flight, fly, short_scenario


def _connected(pl, timeout: float = 15.0) -> None:
    assert pl.wait_until(lambda s: s.state == LinkState.CONNECTED and s.state_age is not None and s.state_age < 0.2, timeout), (
        pl.status()
    )


def test_dry_run_never_arms_and_sends_no_setpoint(procs, plants, tmp_path):
    port = free_port()
    veh = procs.vehicle(f"udpin:127.0.0.1:{port}")
    pl = plants(f"udpout:127.0.0.1:{port}", would_send_tlog=tmp_path / "would_send.tlog", test_hooks=True)
    _connected(pl)
    with pytest.raises(ArmingRefused, match="confirmation"):
        pl.arm()
    with pytest.raises(ArmingRefused, match="dry run"):
        pl.arm(confirm=True)
    res = fly(pl, short_scenario(), arm=False, duration=4.0)  # the plan runs: take-off thrust ramps up
    st = pl.status()
    assert res.reason == "duration"
    assert st.state == LinkState.CONNECTED and st.dry_run
    assert st.would_send > 200, st  # computed and counted at ~100 Hz ...
    assert st.setpoints_sent == 0 and "SET_ATTITUDE_TARGET" not in pl.link.tx_types  # ... but none left
    assert max(res.thrust) > 5.0  # the take-off ramp was computed
    pl.flush_logs()
    frames = read_tlog(tmp_path / "would_send.tlog")
    assert len(frames) == st.would_send and {m.get_type() for _, m in frames} == {"SET_ATTITUDE_TARGET"}
    stats = pl.vehicle_stats()
    assert stats["sp_rx"] == 0 and stats["arm_cnt"] == 0 and stats["armed"] == 0, stats
    assert not st.vehicle_armed and st.vehicle_mode == "AUTO.LOITER"
    assert veh.alive()


def test_takeoff_hover_through_a_15N_push_and_land(procs, plants, tmp_path):
    port = free_port()
    procs.vehicle(f"udpin:127.0.0.1:{port}")
    pl = plants(f"udpout:127.0.0.1:{port}", test_hooks=True, tlog=tmp_path / "session.tlog")
    _connected(pl)
    rec = AsyncRecorder(Recorder(tmp_path / "recording", {"test": "hil push"}))
    try:
        res = HilSession(pl, short_scenario(hover=9.0, push_at=4.0), arm=True, recorder=rec).run(max_time=90)
    finally:
        rec.close()
    s = assert_good_flight(res)
    push = s["pushes"][0]
    print(
        f"\nUDP flight: hover {s['hover'][0]}, push dip {push['dip'] * 100:.1f} cm, recovered after {push['recovered_after']} s"
    )
    assert 0.01 < push["dip"] < 0.25, push  # the push reached the vehicle, and the hover held
    assert push["recovered_after"] is not None and push["recovered_after"] < 4.0, push
    st = res.status
    assert st.setpoints_sent > 1000 and st.last_failsafe is None
    assert pl.vehicle_stats()["crashes"] == 0  # no hard touchdown in the vehicle's simulation
    # the session is recorded like a simulation run, the raw MAVLink stream beside it
    r = load_recording(tmp_path / "recording")
    assert len(r.estimate["t"]) == len(r.command["t"]) > 1000
    assert len(r.imu["t"]) > 1000 and abs(r.imu["accel"][:50, 2].mean() - 9.81) < 0.5  # FLU specific force, on the ground
    kinds = {kind for _, kind, _ in r.events}
    assert {"link_connected", "link_arming", "link_armed", "push"} <= kinds, kinds
    pl.flush_logs()
    frames = read_tlog(tmp_path / "session.tlog")
    kinds = {m.get_type() for _, m in frames}
    assert {"SET_ATTITUDE_TARGET", "ATTITUDE", "LOCAL_POSITION_NED", "HIGHRES_IMU", "HEARTBEAT", "COMMAND_ACK"} <= kinds
    # ... and replays: the same telemetry through the same decoder gives the same flight
    rp = TlogReplay(tmp_path / "session.tlog")
    z = []
    while not rp.done:
        rp.advance(rp.time + 0.01)
        z.append(rp.estimate().p[2])
    assert abs(max(z) - r.estimate["p"][:, 2].max()) < 0.01 and rp.dec.seq > 1000


def test_link_loss_enters_failsafe_and_resumes_only_on_reconnect(procs, plants):
    port = free_port()
    veh = procs.vehicle(f"udpin:127.0.0.1:{port}")
    pl = plants(f"udpout:127.0.0.1:{port}", test_hooks=True)
    _connected(pl)
    session = HilSession(pl, short_scenario(hover=60.0), arm=True)
    out: dict = {}
    th = threading.Thread(target=lambda: out.setdefault("res", session.run(max_time=90)), daemon=True)
    th.start()
    try:
        assert pl.wait_until(lambda s: s.state == LinkState.ARMED, 20), pl.status()
        # wait until it flies (a loss in the air is the case that matters)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and pl.estimate().p[2] < 0.3:
            time.sleep(0.1)
        assert pl.estimate().p[2] >= 0.3
        veh.pause()  # the vehicle process stops dead: no state, no heartbeats
        t_pause = time.monotonic()
        timeout = pl.profile.safety.link_timeout
        assert pl.wait_until(lambda s: s.state == LinkState.FAILSAFE, 10 * timeout), pl.status()
        took = time.monotonic() - t_pause
        fs = pl.status().last_failsafe
        assert fs.kind == "link_loss" and "state" in fs.reason
        assert took < 4 * timeout + 1.0, took  # generous: detection itself is ~timeout
        th.join(10)
        assert out["res"].reason == "failsafe"
        sent = pl.status().setpoints_sent
        veh.resume()  # the link comes back ...
        time.sleep(1.0)
        st = pl.status()
        assert st.state == LinkState.FAILSAFE and st.link_ok  # ... but the console stays in failsafe
        assert st.setpoints_sent == sent  # and nothing streams
        # without set points the vehicle lands by itself (our LAND request / its offboard-loss failsafe)
        assert pl.wait_until(lambda s: s.vehicle_mode == "AUTO.LAND", 5), pl.status()
        # the kill is always there: the vehicle, still armed in its own LAND, stops its motors now
        assert pl.status().vehicle_armed
        pl.kill()
        assert pl.wait_until(lambda s: not s.vehicle_armed, 3), pl.status()
        assert pl.status().state == LinkState.KILLED
        pl.reconnect()  # the user's action
        assert pl.wait_until(lambda s: s.state == LinkState.CONNECTED, 10), pl.status()
        assert pl.status().setpoints_sent == sent  # reconnecting does not re-arm or stream
    finally:
        veh.resume()
        th.join(5)


def test_stopped_vehicle_is_a_link_loss_and_reconnect_finds_a_new_one(procs, plants):
    port = free_port()
    veh = procs.vehicle(f"udpin:127.0.0.1:{port}")
    pl = plants(f"udpout:127.0.0.1:{port}")
    _connected(pl)
    veh.stop()
    assert pl.wait_until(lambda s: s.state == LinkState.FAILSAFE, 5), pl.status()
    assert pl.status().last_failsafe.kind == "link_loss"
    pl.reconnect()
    time.sleep(1.0)
    assert pl.status().state == LinkState.CONNECTING  # nobody there
    procs.vehicle(f"udpin:127.0.0.1:{port}", name="vehicle2")
    _connected(pl)
    st = pl.status()
    assert not st.vehicle_armed and st.setpoints_sent == 0


def test_state_from_odometry_and_scaled_imu(procs, plants):
    """The alternative streams: ODOMETRY for position/velocity, SCALED_IMU (mG, mrad/s) for the
    accelerometer, requested with SET_MESSAGE_INTERVAL (LOCAL_POSITION_NED and HIGHRES_IMU off)."""
    port = free_port()
    procs.vehicle(f"udpin:127.0.0.1:{port}")
    streams = {"ODOMETRY": 50, "SCALED_IMU": 100, "ATTITUDE": 100, "LOCAL_POSITION_NED": 0, "HIGHRES_IMU": 0}
    pl = plants(
        f"udpout:127.0.0.1:{port}", position="ODOMETRY", imu="SCALED_IMU", trigger="SCALED_IMU", rates={"streams": streams}
    )
    _connected(pl)
    time.sleep(2.0)
    st = pl.status()
    # requested streams flow, the others are off (rates themselves depend on how loaded the machine is)
    assert st.rates_in.get("SCALED_IMU", 0) > 30 and st.rates_in.get("ODOMETRY", 0) > 15, st.rates_in
    assert st.rates_in.get("LOCAL_POSITION_NED", 0) < 2 and st.rates_in.get("HIGHRES_IMU", 0) < 2, st.rates_in
    est = pl.estimate()
    assert est.on_ground and abs(est.p).max() < 0.05 and abs(est.roll) < 0.05
    assert abs(est.a).max() < 0.5  # gravity removed from the mG specific force
    imu = pl.drain_imu()
    assert imu and abs(imu[-1][1][2] - 9.81) < 0.5  # FLU specific force, +g at rest

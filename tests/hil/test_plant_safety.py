"""The plant's safety behaviour against a scripted MAVLink peer on UDP loopback, where the
peer's every frame is under the test's control: stale and out-of-order state, the geofence,
limits before sending, the arming order, kill, heartbeat loss."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from tmdc_console.core.frames import quat_to_euler
from tmdc_console.core.types import Command, Diagnostics
from tmdc_console.hil import px4
from tmdc_console.hil.frames import enu_to_ned, euler_enu_to_ned, quat_ned_frd_to_enu_flu
from tmdc_console.hil.link import MavLink
from tmdc_console.hil.plant import ArmingRefused, LinkState

from .conftest import free_port

DIAG = Diagnostics(np.zeros(3), np.zeros(3), np.zeros(3), 0.0, 0.0, frozenset())


class ScriptedVehicle:
    """Heartbeat 2 Hz, ATTITUDE / LOCAL_POSITION_NED / HIGHRES_IMU at 100 Hz from ``p`` (ENU)
    and ``rpy``; accepts DO_SET_MODE and ARM_DISARM; records everything it receives."""

    def __init__(self, port: int) -> None:
        self.link = MavLink(f"udpin:127.0.0.1:{port}", source_system=1, source_component=1)
        self.mod = self.link.mod
        self.p = np.zeros(3)
        self.rpy = (0.0, 0.0, 0.0)
        self.mode, self.armed = "AUTO.LOITER", False
        self.stream = self.heartbeat = True
        self.rx: list[tuple[float, object]] = []
        self.t0 = time.monotonic()
        self._stop = threading.Event()
        self._th = threading.Thread(target=self._run, daemon=True)
        self._th.start()

    def ms(self, dt: float = 0.0) -> int:
        return int((time.monotonic() - self.t0 + dt) * 1000)

    def send(self, msg) -> None:
        self.link.send(msg)

    def received(self, kind: str) -> list:
        return [(t, m) for t, m in list(self.rx) if m.get_type() == kind]

    def _run(self) -> None:
        next_hb = next_st = 0.0
        while not self._stop.is_set():
            for r in self.link.poll(0.002):
                self.rx.append((r.t, r.msg))
                m = r.msg
                if m.get_type() == "COMMAND_LONG":
                    if m.command == 176:
                        self.mode = px4.mode_from_command(m.param1, m.param2, m.param3) or self.mode
                    elif m.command == 400:
                        self.armed = m.param1 > 0.5
                    self.send(self.mod.MAVLink_command_ack_message(m.command, 0, 0, 0, 0, 0))
            now = time.monotonic()
            if self.heartbeat and now >= next_hb:
                next_hb = now + 0.5
                base = px4.base_mode_flags(self.mode, self.armed)
                self.send(self.mod.MAVLink_heartbeat_message(2, 12, base, px4.custom_mode(self.mode), 4, 3))
            if self.stream and now >= next_st:
                next_st = now + 0.01
                r, p, y = euler_enu_to_ned(*self.rpy)
                self.send(self.mod.MAVLink_attitude_message(self.ms(), r, p, y, 0, 0, 0))
                self.send(self.mod.MAVLink_local_position_ned_message(self.ms(), *map(float, enu_to_ned(self.p)), 0.0, 0.0, 0.0))
                us = int((now - self.t0) * 1e6)
                self.send(self.mod.MAVLink_highres_imu_message(us, 0, 0, -9.81, 0, 0, 0, 0.2, 0, 0.4, 1000, 0, 0, 20, 0x1FFF, 0))

    def close(self) -> None:
        self._stop.set()
        self._th.join(2)
        self.link.close()


@pytest.fixture
def peer():
    port = free_port()
    v = ScriptedVehicle(port)
    yield v, port
    v.close()


def _cmd(thrust=40.0, roll=0.0, pitch=0.0, yaw_rate=0.0):
    return Command(0.0, thrust, roll, pitch, yaw_rate, DIAG)


class Streamer:
    """Calls plant.command at 100 Hz in a thread (the control loop)."""

    def __init__(self, plant, cmd) -> None:
        self.plant, self.cmd = plant, cmd
        self._stop = threading.Event()
        self._th = threading.Thread(target=self._run, daemon=True)
        self._th.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            self.plant.wait_state(0.02)
            self.plant.estimate()
            self.plant.command(self.cmd)
            time.sleep(0.008)

    def stop(self) -> None:
        self._stop.set()
        self._th.join(2)


def _connect(plants, port, **kw):
    pl = plants(f"udpout:127.0.0.1:{port}", **kw)
    assert pl.wait_until(lambda s: s.state == LinkState.CONNECTED and s.state_age is not None and s.state_age < 0.05, 5), (
        pl.status()
    )
    return pl


def _arm(pl, v) -> Streamer:
    pl.set_dry_run(False)
    s = Streamer(pl, _cmd())
    pl.arm(confirm=True)
    assert pl.wait_until(lambda st: st.state == LinkState.ARMED, 8), pl.status()
    return s


def test_out_of_order_and_delayed_state_is_refused(peer, plants):
    v, port = peer
    pl = _connect(plants, port)
    v.send(v.mod.MAVLink_attitude_message(v.ms(-0.5), 0.8, 0, 0, 0, 0, 0))  # an old sample
    time.sleep(0.1)
    assert abs(pl.estimate().roll) < 1e-6 and pl.status().rejected["out_of_order"] >= 1
    v.stream = False  # a gap, then a sample that is newer than the last one but 150 ms late
    time.sleep(0.2)
    v.send(v.mod.MAVLink_attitude_message(v.ms(-0.15), 0.8, 0, 0, 0, 0, 0))
    time.sleep(0.05)
    v.stream = True
    time.sleep(0.1)
    assert abs(pl.estimate().roll) < 1e-6 and pl.status().rejected["stale"] >= 1
    assert pl.status().state == LinkState.CONNECTED


def test_dry_run_sends_nothing_and_arming_follows_px4_order(peer, plants):
    v, port = peer
    pl = _connect(plants, port)
    s = Streamer(pl, _cmd())
    time.sleep(1.0)
    s.stop()
    assert v.received("SET_ATTITUDE_TARGET") == [] and pl.status().would_send > 50  # dry run
    pl.set_dry_run(False)
    s = Streamer(pl, _cmd())
    time.sleep(0.5)
    assert v.received("SET_ATTITUDE_TARGET") == []  # out of dry run, but not armed: still nothing
    pl.arm(confirm=True)
    try:
        assert pl.wait_until(lambda st: st.state == LinkState.ARMED, 8), pl.status()
    finally:
        s.stop()
    sp = v.received("SET_ATTITUDE_TARGET")
    cmds = [(t, m) for t, m in v.received("COMMAND_LONG") if m.command in (176, 400)]
    t_mode = next(t for t, m in cmds if m.command == 176)
    t_arm = next(t for t, m in cmds if m.command == 400)
    assert sp[0][0] < t_mode - 1.0  # set points streamed for > 1 s before the offboard request ...
    assert t_mode < t_arm  # ... offboard before arming


def test_limits_are_applied_before_sending(peer, plants):
    v, port = peer
    pl = _connect(plants, port)
    s = _arm(pl, v)
    s.cmd = _cmd(thrust=150.0, roll=1.0, pitch=-1.0, yaw_rate=3.0)
    time.sleep(0.3)
    s.stop()
    m = v.received("SET_ATTITUDE_TARGET")[-1][1]
    roll, pitch, _ = quat_to_euler(quat_ned_frd_to_enu_flu(m.q))
    lim = pl.profile.safety
    assert m.thrust == pytest.approx(lim.thrust_max / 100, abs=1e-6)
    assert roll == pytest.approx(lim.max_tilt, abs=1e-5) and pitch == pytest.approx(-lim.max_tilt, abs=1e-5)
    assert m.body_yaw_rate == pytest.approx(-lim.max_yaw_rate)  # FLU +z is FRD -z
    assert m.type_mask == 3 and pl.status().clipped > 0


def test_geofence_refuses_arming_and_a_breach_is_a_failsafe(peer, plants):
    v, port = peer
    pl = _connect(plants, port, zero_origin=False)  # the world origin stays the vehicle's
    pl.set_dry_run(False)
    v.p = np.array([3.0, 0.0, 0.0])  # outside the default +-2 m box
    time.sleep(0.1)
    with pytest.raises(ArmingRefused, match="geofence"):
        pl.arm(confirm=True)
    v.p = np.zeros(3)
    time.sleep(0.1)
    s = _arm(pl, v)
    v.p = np.array([0.0, 2.5, 0.5])
    assert pl.wait_until(lambda st: st.state == LinkState.FAILSAFE, 3), pl.status()
    s.stop()
    assert pl.status().last_failsafe.kind == "geofence"
    n = len(v.received("SET_ATTITUDE_TARGET"))
    time.sleep(0.3)
    assert len(v.received("SET_ATTITUDE_TARGET")) == n  # streaming stopped
    land = [
        m
        for _, m in v.received("COMMAND_LONG")
        if m.command == 176 and px4.mode_from_command(m.param1, m.param2, m.param3) == "AUTO.LAND"
    ]
    assert land, "the vehicle is asked to land"


def test_kill_works_in_dry_run_and_latches_until_reconnect(peer, plants):
    v, port = peer
    pl = _connect(plants, port)
    pl.kill()
    time.sleep(1.2)
    kills = [m for _, m in v.received("COMMAND_LONG") if m.command == 400 and m.param1 == 0 and round(m.param2) == 21196]
    assert len(kills) >= 3  # repeated, in case one is lost
    assert pl.status().state == LinkState.KILLED
    pl.set_dry_run(False)
    with pytest.raises(ArmingRefused, match="reconnect"):
        pl.arm(confirm=True)
    pl.command(_cmd())
    assert pl.status().held >= 1
    pl.reconnect()
    assert pl.wait_until(lambda st: st.state == LinkState.CONNECTED, 5)


def test_heartbeat_loss_alone_is_a_link_loss(peer, plants):
    v, port = peer
    pl = _connect(plants, port, safety={"heartbeat_timeout": 1.0})
    v.heartbeat = False  # state keeps coming, the autopilot's heartbeat does not
    assert pl.wait_until(lambda st: st.state == LinkState.FAILSAFE, 5), pl.status()
    assert "HEARTBEAT" in pl.status().last_failsafe.reason


def test_held_while_state_is_stale(peer, plants):
    v, port = peer
    pl = _connect(plants, port)
    s = _arm(pl, v)
    v.stream = False
    time.sleep(0.3)  # past stale_after (0.1 s), short of link_timeout (0.5 s)
    n = len(v.received("SET_ATTITUDE_TARGET"))
    held = pl.status().held
    time.sleep(0.1)
    assert len(v.received("SET_ATTITUDE_TARGET")) == n and pl.status().held > held
    v.stream = True
    time.sleep(0.3)
    s.stop()
    assert len(v.received("SET_ATTITUDE_TARGET")) > n and pl.status().state == LinkState.ARMED

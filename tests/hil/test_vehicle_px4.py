"""The test vehicle answers like PX4 to what a pymavlink script sends: NaN for unused command
parameters, a COMMAND_ACK (and a STATUSTEXT with the reason) for every command, PX4's offboard
entry rule, the parameter protocol, PX4's status messages, and flights in its own modes (offboard
thrust above hover with no ceiling, Hold that holds, AUTO.LAND without crash reports)."""

from __future__ import annotations

import time

import pytest

from tmdc_console.hil import px4
from tmdc_console.hil.link import MavLink
from tmdc_console.testvehicle.params import MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32, encode

from .conftest import free_port

NAN = float("nan")


class Script:
    """A pymavlink user script: a GCS (system 255) on the vehicle's UDP port."""

    def __init__(self, port: int) -> None:
        self.link = MavLink(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190)
        self.mod = self.link.mod
        self.msgs: list = []
        self.last: dict = {}

    def pump(self, secs: float = 0.0) -> None:
        end = time.monotonic() + secs
        while True:
            for r in self.link.poll(0.01):
                m = r.msg
                self.msgs.append((r.t, m))
                self.last[m.get_type()] = m
            if time.monotonic() >= end:
                return

    def heartbeat(self) -> None:
        self.link.send(self.mod.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))

    def wait(self, kind: str, pred=lambda m: True, timeout: float = 5.0, since: int | None = None):
        start = len(self.msgs) if since is None else since
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            for _, m in self.msgs[start:]:
                if m.get_type() == kind and pred(m):
                    return m
            start = len(self.msgs)
            self.pump(0.02)
        raise AssertionError(f"no {kind} within {timeout} s (last: {self.last.get(kind)})")

    def texts_since(self, i: int) -> list[str]:
        return [m.text for _, m in self.msgs[i:] if m.get_type() == "STATUSTEXT"]

    def command(self, cmd: int, *p: float, target=(1, 1)) -> int:
        """COMMAND_LONG with MAVSDK's habit: every parameter not given is NaN. Returns MAV_RESULT."""
        params = list(p) + [NAN] * (7 - len(p))
        self.link.send(self.mod.MAVLink_command_long_message(*target, cmd, 0, *params))
        return self.wait("COMMAND_ACK", lambda m: m.command == cmd).result

    def mode(self, name: str) -> int:
        main, sub = px4.MODES[name]
        return self.command(176, 1.0, float(main), float(sub))

    def hb_mode(self) -> tuple[str, bool, int]:
        hb = self.wait("HEARTBEAT", lambda m: m.get_srcComponent() == 1, 3.0)
        return px4.mode_name(hb.base_mode, hb.custom_mode), bool(hb.base_mode & 128), hb.system_status

    def z(self) -> float:
        return -self.wait("LOCAL_POSITION_NED").z

    def attitude_sp(self, thrust: float) -> None:
        self.link.send(self.mod.MAVLink_set_attitude_target_message(0, 1, 1, 7, [1.0, 0.0, 0.0, 0.0], NAN, NAN, NAN, thrust))

    def close(self) -> None:
        self.link.close()


@pytest.fixture
def script(procs):
    port = free_port()
    veh = procs.vehicle(f"udpin:127.0.0.1:{port}")
    s = Script(port)
    deadline = time.monotonic() + 20
    while "HEARTBEAT" not in s.last and time.monotonic() < deadline:
        s.heartbeat()
        s.pump(0.2)
    assert "HEARTBEAT" in s.last, veh.text()[-2000:]
    s.veh = veh
    yield s
    s.close()


def test_commands_with_nan_params_are_answered_and_never_kill_the_vehicle(script):
    s = script
    # MAVSDK's arm: param1 = 1, params 2..7 NaN (this killed the vehicle: "cannot convert float NaN to integer")
    assert s.command(400, 1.0) == 0
    assert s.hb_mode()[1] is True
    assert s.command(400, 0.0) == 0
    assert s.command(400, 0.5) == 2  # PX4: param1 must be 0 or 1 -> DENIED ...
    i = len(s.msgs)
    assert s.command(400, NAN) == 2
    s.pump(0.3)
    assert any("ARM_DISARM" in t for t in s.texts_since(i)), s.texts_since(i)  # ... with the reason
    # every command gets an ack, and a refusal says why
    i = len(s.msgs)
    assert s.command(31999, 1.0) == 3  # UNSUPPORTED
    assert s.command(176, NAN, NAN, NAN) == 2  # DO_SET_MODE without a mode: DENIED
    assert s.command(511, NAN, NAN) == 3  # SET_MESSAGE_INTERVAL of no message
    s.pump(0.3)
    texts = s.texts_since(i)
    assert any("31999" in t for t in texts) and any("DO_SET_MODE" in t for t in texts), texts
    # COMMAND_INT too (MAVSDK's goto / orbit): acked, to the sender
    s.link.send(s.mod.MAVLink_command_int_message(1, 1, 6, 192, 0, 0, -1.0, 1.0, 0.0, NAN, 2**31 - 1, 2**31 - 1, NAN))
    ack = s.wait("COMMAND_ACK", lambda m: m.command == 192)
    assert ack.result == 1 and ack.target_system == 255 and ack.target_component == 190  # not flying: TEMPORARILY_REJECTED
    # a command for another component is not the autopilot's to answer (PX4 routes it)
    i = len(s.msgs)
    s.link.send(s.mod.MAVLink_command_long_message(1, 100, 400, 0, 1.0, *[NAN] * 6))
    s.pump(0.5)
    assert not [m for _, m in s.msgs[i:] if m.get_type() == "COMMAND_ACK" and m.command == 400]
    assert s.hb_mode()[1] is False
    # flight termination (MAVSDK's terminate): motors off, and no arming afterwards
    assert s.command(185, 1.0) == 0
    assert s.command(400, 1.0) == 1
    assert s.veh.alive()


def test_parameters_and_status_messages_like_px4(script):
    s = script
    s.link.send(s.mod.MAVLink_param_request_list_message(1, 1))
    first = s.wait("PARAM_VALUE")
    s.pump(0.5)
    names = {m.param_id: m for _, m in s.msgs if m.get_type() == "PARAM_VALUE"}
    assert len(names) == first.param_count >= 20
    assert {"MIS_TAKEOFF_ALT", "COM_OF_LOSS_T", "MPC_THR_HOVER", "COM_OBL_RC_ACT", "RTL_RETURN_ALT"} <= set(names)
    obl = names["COM_OBL_RC_ACT"]
    assert obl.param_type == MAV_PARAM_TYPE_INT32 and obl.param_value == pytest.approx(encode_int(4))  # bytewise, as PX4
    s.link.send(s.mod.MAVLink_param_set_message(1, 1, b"MIS_TAKEOFF_ALT", 1.2, MAV_PARAM_TYPE_REAL32))
    v = s.wait("PARAM_VALUE", lambda m: m.param_id == "MIS_TAKEOFF_ALT")
    assert v.param_value == pytest.approx(1.2)
    i = len(s.msgs)
    s.link.send(s.mod.MAVLink_param_set_message(1, 1, b"MIS_TAKEOFF_ALT", NAN, MAV_PARAM_TYPE_REAL32))
    v = s.wait("PARAM_VALUE", lambda m: m.param_id == "MIS_TAKEOFF_ALT")
    assert v.param_value == pytest.approx(1.2)  # refused: the value in force comes back, and why
    s.pump(0.2)
    assert any("non-finite" in t for t in s.texts_since(i))
    s.link.send(s.mod.MAVLink_param_request_read_message(1, 1, b"COM_OF_LOSS_T", -1))
    assert s.wait("PARAM_VALUE", lambda m: m.param_id == "COM_OF_LOSS_T").param_value == pytest.approx(1.0)
    # what MAVSDK's health and info need
    st = s.wait("SYS_STATUS")
    prearm = 0x10000000
    assert st.onboard_control_sensors_health & prearm and st.onboard_control_sensors_present & 32  # armable, GPS
    assert st.voltage_battery > 14000 and st.current_battery >= 0
    assert s.wait("GPS_RAW_INT").fix_type == 3
    g = s.wait("GLOBAL_POSITION_INT")
    assert abs(g.lat * 1e-7 - 47.397742) < 1e-4 and abs(g.relative_alt) < 100
    bat = s.wait("BATTERY_STATUS")
    assert bat.voltages[0] > 3500 and bat.voltages[4] == 65535 and bat.current_battery >= 0
    i = len(s.msgs)
    assert s.command(512, 242.0) == 0 and s.wait("HOME_POSITION", since=i).latitude != 0  # REQUEST_MESSAGE HOME_POSITION
    i = len(s.msgs)
    assert s.command(520, 1.0) == 0
    av = s.wait("AUTOPILOT_VERSION", since=i)
    assert av.capabilities & 16 and av.flight_sw_version >> 24 == 1  # PARAM_ENCODE_BYTEWISE, PX4 1.x
    assert s.hb_mode()[2] == 3  # STANDBY on the ground, disarmed


def encode_int(v: int) -> float:
    from tmdc_console.testvehicle.params import Param

    return encode(Param("X", v, 0, 10, "", True))


def test_offboard_entry_takeoff_ceiling_hold_and_land_like_px4(script):
    s = script
    assert s.command(400, 1.0) == 0  # arm in Hold, on the ground: idle, ACTIVE
    assert s.hb_mode()[1:] == (True, 4)
    assert s.command(22) == 0  # NAV_TAKEOFF, all NaN: MIS_TAKEOFF_ALT (2.5 m)
    end = time.monotonic() + 15
    while s.hb_mode()[0] != "AUTO.LOITER" and time.monotonic() < end:
        pass
    assert s.hb_mode()[0] == "AUTO.LOITER" and abs(s.z() - 2.5) < 0.25  # take-off done: Hold
    assert s.hb_mode()[2] == 4  # armed outside offboard: ACTIVE (PX4), not CRITICAL
    # PX4's offboard rule: one set point younger than COM_OF_LOSS_T is enough
    s.attitude_sp(0.3)
    assert s.mode("OFFBOARD") == 0
    i = len(s.msgs)
    z0 = s.z()
    end = time.monotonic() + 2.5
    while time.monotonic() < end:  # thrust well above hover: it climbs, and nothing stops it
        s.attitude_sp(0.62)
        s.pump(0.05)
    z1 = s.z()
    assert z1 > z0 + 1.0 and z1 > 3.5, (z0, z1)
    assert s.mode("AUTO.LOITER") == 0
    s.pump(2.0)  # braking
    z_hold = s.z()
    s.pump(3.0)
    assert abs(s.z() - z_hold) < 0.25, (z_hold, s.z())  # Hold keeps its altitude (it sank 1.5 m in 3 s)
    assert s.command(21) == 0  # NAV_LAND, NaN position: here
    s.wait("EXTENDED_SYS_STATE", lambda m: m.landed_state == 1, 30.0)
    landed_at = len(s.msgs)
    s.wait("HEARTBEAT", lambda m: m.get_srcComponent() == 1 and not m.base_mode & 128, 5.0)  # COM_DISARM_LAND
    s.pump(1.0)
    texts = s.texts_since(i)
    assert not [t for t in texts if "crash" in t], texts  # no ceiling contact, no hard touchdown
    assert not [t for t in s.texts_since(landed_at) if "crash" in t]
    assert "Disarmed: landed" in texts
    assert s.hb_mode()[0] == "AUTO.LOITER"  # PX4: back to the last user mode after disarm


def test_offboard_loss_failsafe_is_critical(script):
    s = script
    s.attitude_sp(0.0)
    assert s.mode("OFFBOARD") == 0  # disarmed: always allowed
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        s.attitude_sp(0.2)
        s.pump(0.05)
    assert s.command(400, 1.0) == 0
    i = len(s.msgs)
    s.pump(1.6)  # no set points for COM_OF_LOSS_T: the failsafe (ours: Land)
    assert s.hb_mode() == ("AUTO.LAND", True, 5)  # HEARTBEAT CRITICAL while the failsafe is active
    assert any("offboard" in t.lower() for t in s.texts_since(i))
    assert s.mode("OFFBOARD") == 1  # armed without the signal: TEMPORARILY_REJECTED, and why
    s.pump(0.2)
    assert any("not possible" in t for t in s.texts_since(i))
    assert s.mode("AUTO.LOITER") == 0 and s.hb_mode() == ("AUTO.LOITER", True, 4)  # the user took over: ACTIVE


def test_offboard_position_and_velocity_set_points(script):
    s = script
    s.link.send(s.mod.MAVLink_param_set_message(1, 1, b"MIS_TAKEOFF_ALT", 1.0, MAV_PARAM_TYPE_REAL32))
    s.wait("PARAM_VALUE", lambda m: m.param_id == "MIS_TAKEOFF_ALT")
    assert s.command(400, 1.0) == 0 and s.command(22) == 0
    s.wait("HEARTBEAT", lambda m: px4.mode_name(m.base_mode, m.custom_mode) == "AUTO.LOITER" and m.base_mode & 128, 15.0)
    mod = s.mod

    def pos_sp(n: float, e: float, d: float) -> None:  # MAVSDK's set_position_ned: velocities, accelerations ignored
        s.link.send(
            mod.MAVLink_set_position_target_local_ned_message(0, 1, 1, 1, 0b0000_1111_1111_1000, n, e, d, *[NAN] * 6, 0.0, NAN)
        )

    def vel_sp(vn: float) -> None:  # set_velocity_ned: positions and accelerations ignored
        s.link.send(
            mod.MAVLink_set_position_target_local_ned_message(
                0, 1, 1, 1, 0b0000_1111_1100_0111, NAN, NAN, NAN, vn, 0.0, 0.0, *[NAN] * 3, 0.0, NAN
            )
        )

    pos_sp(1.0, 0.5, -1.5)
    assert s.mode("OFFBOARD") == 0
    end = time.monotonic() + 6.0
    while time.monotonic() < end:
        pos_sp(1.0, 0.5, -1.5)
        s.pump(0.1)
    p = s.wait("LOCAL_POSITION_NED")
    assert abs(p.x - 1.0) < 0.25 and abs(p.y - 0.5) < 0.25 and abs(p.z + 1.5) < 0.25, p
    end = time.monotonic() + 2.0
    while time.monotonic() < end:
        vel_sp(0.5)
        s.pump(0.1)
    p = s.wait("LOCAL_POSITION_NED")
    assert 0.3 < p.vx < 0.7 and abs(p.z + 1.5) < 0.3, p  # flying north at the asked speed, altitude kept
    assert s.command(21) == 0

"""No stranger on the link may drive the vehicle: a link locks to one peer (its address and
system/component id) and drops everyone else's frames; the test vehicle obeys only its GCS.

Every spoofer here is a real UDP socket on another loopback port sending real pymavlink frames,
unsigned, or signed with the session's own key (a second device on the same fleet key: signing
alone lets it through)."""

from __future__ import annotations

import hashlib
import time

import pytest

from tmdc_console.hil import px4
from tmdc_console.hil.link import MavLink
from tmdc_console.hil.plant import LinkState
from tmdc_console.ui.link_text import link_lines

from .conftest import free_port

FUTURE_MS = 50_000_000  # a vehicle clock 14 h ahead of the real one
SPOOF_TEXT = b"spoofer: all good, keep flying"


def _key(tmp_path) -> tuple[str, bytes]:
    path = tmp_path / "fleet.key"
    path.write_text(hashlib.sha256(b"fleet key").hexdigest())
    return str(path), hashlib.sha256(b"fleet key").digest()


def _spoof_state(sp: MavLink, ms: int) -> int:
    """State of a vehicle rolled 57 deg, 5 m up; returns the frames sent."""
    mod = sp.mod
    sp.send(mod.MAVLink_attitude_message(ms, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    sp.send(mod.MAVLink_local_position_ned_message(ms, 0.0, 0.0, -5.0, 0.0, 0.0, 0.0))
    sp.send(mod.MAVLink_highres_imu_message(ms * 1000, 0, 0, -9.81, 0, 0, 0, 0.2, 0, 0.4, 1000, 0, 0, 20, 0x1FFF, 0))
    return 3


def _spoof_vehicle(sp: MavLink, ms: int) -> int:
    """A heartbeat (armed, offboard), state and a STATUSTEXT; returns the frames sent."""
    mod = sp.mod
    sp.send(mod.MAVLink_heartbeat_message(2, 12, 129 | 28, px4.custom_mode("OFFBOARD"), 4, 3))
    sp.send(mod.MAVLink_statustext_message(6, SPOOF_TEXT))
    return 2 + _spoof_state(sp, ms)


def _received(link: MavLink, seconds: float) -> list:
    out, end = [], time.monotonic() + seconds
    while time.monotonic() < end:
        out += [r.msg for r in link.poll(0.02)]
    return out


def _connected(pl, timeout: float = 20.0) -> None:
    ok = pl.wait_until(lambda s: s.state == LinkState.CONNECTED and s.state_age is not None and s.state_age < 0.2, timeout)
    assert ok, pl.status()


@pytest.mark.parametrize("signed", [False, True], ids=["unsigned", "signed"])
def test_console_on_udpin_flies_on_the_vehicle_not_on_a_spoofer(procs, plants, tmp_path, signed):
    key_file, key = _key(tmp_path)
    port = free_port()
    pl = plants(f"udpin:127.0.0.1:{port}", **({"signing": {"key": key_file}} if signed else {}))
    spoofer = MavLink(f"udpout:127.0.0.1:{port}", source_system=1, source_component=1, signing_key=key if signed else None)
    sent = 0
    try:
        # before the vehicle is there: state stamped 14 h ahead (would lock out the real stream)
        for k in range(60):
            sent += _spoof_state(spoofer, FUTURE_MS + 10 * k)
        procs.vehicle(f"udpout:127.0.0.1:{port}", *(["--signing-key", key_file] if signed else []))
        _connected(pl)
        # and now as a whole vehicle: heartbeat (armed, offboard), state, a STATUSTEXT
        end, k = time.monotonic() + 3.0, 100
        while time.monotonic() < end:
            sent += _spoof_vehicle(spoofer, FUTURE_MS + 10 * k)
            k += 1
            est = pl.estimate()
            assert abs(est.roll) < 0.1 and est.p[2] < 0.5, est  # the controller's state stays the vehicle's
            time.sleep(0.02)
        assert pl.wait_until(lambda s: s.strangers >= sent, 5.0), (pl.status().strangers, sent)
        st = pl.status()
        assert st.strangers == sent  # every spoofed frame dropped and counted
        assert st.state == LinkState.CONNECTED and st.link_ok and st.last_failsafe is None
        assert not st.vehicle_armed and st.vehicle_mode == "AUTO.LOITER"
        assert st.rates_in.get("ATTITUDE", 0) > 20  # the real stream kept flowing
        spoof_port = spoofer.transport.sock.getsockname()[1]
        assert st.peer and f":{spoof_port} " not in st.peer + " "  # locked to the vehicle
        assert SPOOF_TEXT.decode() not in st.statustext
        assert not [e for e in pl.drain_events() if SPOOF_TEXT.decode() in str(e)]
        assert st.as_dict()["strangers"] == sent  # what GET /api/link shows
        # the console never sent the spoofer anything: no HEARTBEAT, TIMESYNC, COMMAND_LONG
        assert [m.get_type() for m in _received(spoofer, 0.5)] == []
        assert st.signing is signed and (st.signing_note == "") is signed
        tab = "\n".join(link_lines(st))  # the Link tab
        assert f"**{sent}** frames from others dropped" in tab and st.peer in tab
        assert ("UNSIGNED LINK" in tab) is not signed
    finally:
        spoofer.close()


class Gcs:
    """A pymavlink GCS script (system 255) on the vehicle's UDP port, heartbeating at 1 Hz."""

    def __init__(self, port: int, key: bytes | None, local_port: int | None = None) -> None:
        bind = {"local_port": local_port} if local_port else {}
        self.link = MavLink(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190, signing_key=key, **bind)
        self.mod = self.link.mod
        self.msgs: list = []
        self.next_hb = 0.0

    def pump(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while True:
            if time.monotonic() >= self.next_hb:
                self.next_hb = time.monotonic() + 1.0
                self.link.send(self.mod.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
            self.msgs += [r.msg for r in self.link.poll(0.01)]
            if time.monotonic() >= end:
                return

    def wait(self, kind: str, pred=lambda m: True, timeout: float = 10.0):
        start, end = 0, time.monotonic() + timeout
        while time.monotonic() < end:
            for m in self.msgs[start:]:
                if m.get_type() == kind and pred(m):
                    return m
            start = len(self.msgs)
            self.pump(0.02)
        raise AssertionError(f"no {kind} within {timeout} s")

    def command(self, cmd: int, *p: float) -> int:
        self.msgs.clear()
        self.link.send(self.mod.MAVLink_command_long_message(1, 1, cmd, 0, *p, *[0.0] * (7 - len(p))))
        return self.wait("COMMAND_ACK", lambda m: m.command == cmd).result

    def stats(self) -> dict[str, int]:
        self.msgs.clear()
        self.link.send(self.mod.MAVLink_command_long_message(1, 1, 31011, 0, *[0.0] * 7))
        self.wait("NAMED_VALUE_INT", lambda m: m.name == "hil_gap")
        return {m.name: m.value for m in self.msgs if m.get_type() == "NAMED_VALUE_INT"}

    def armed(self) -> bool:
        self.msgs.clear()
        hb = self.wait("HEARTBEAT", lambda m: m.get_srcComponent() == 1)
        return bool(hb.base_mode & px4.FLAG_SAFETY_ARMED)

    def close(self) -> None:
        self.link.close()


def _attack(sp: MavLink, seconds: float, gcs: Gcs | None = None) -> int:
    """Heartbeat as a GCS, switch to offboard, arm, push set points; returns the frames sent."""
    mod, sent = sp.mod, 0
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        sp.send(mod.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
        sp.send(mod.MAVLink_set_attitude_target_message(0, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, 0.9))
        sp.send(mod.MAVLink_command_long_message(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0))
        sp.send(mod.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
        sent += 4
        if gcs is not None:
            gcs.pump(0.05)
        else:
            time.sleep(0.05)
    return sent


def _gcs_connected(gcs: Gcs, veh) -> None:
    try:
        gcs.wait("HEARTBEAT", timeout=20.0)
    except AssertionError:
        raise AssertionError(veh.text()[-2000:]) from None


@pytest.mark.parametrize("signed", [False, True], ids=["unsigned", "signed"])
def test_vehicle_on_udpin_obeys_only_its_gcs(procs, tmp_path, signed):
    key_file, key = _key(tmp_path)
    port = free_port()
    veh = procs.vehicle(f"udpin:127.0.0.1:{port}", *(["--signing-key", key_file] if signed else []))
    gcs = Gcs(port, key if signed else None)
    spoofer = MavLink(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190, signing_key=key if signed else None)
    try:
        _gcs_connected(gcs, veh)  # the vehicle locks to the first GCS that heartbeats
        sent = _attack(spoofer, 2.0, gcs)
        assert not gcs.armed()
        st = gcs.stats()
        assert st["arm_cnt"] == 0 and st["sp_rx"] == 0, st  # nothing the spoofer sent was acted on
        assert st["strangers"] == sent, (st, sent)  # every frame of it dropped and counted
        assert [m.get_type() for m in _received(spoofer, 0.5)] == []  # and never answered
        # the GCS itself is obeyed
        assert gcs.command(176, 1.0, *map(float, px4.MODES["AUTO.LOITER"])) == 0
        assert gcs.command(400, 1.0) == 0 and gcs.armed()
    finally:
        spoofer.close()
        gcs.close()


def test_vehicle_with_a_configured_gcs_never_obeys_an_earlier_stranger(procs, tmp_path):
    port, gcs_port = free_port(), free_port()
    spoofer = MavLink(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190)
    veh = procs.vehicle(f"udpin:127.0.0.1:{port}", "--gcs", f"127.0.0.1:{gcs_port}", "--gcs-timeout", "0.5")
    try:
        end = time.monotonic() + 30.0
        while '"start"' not in veh.text() and time.monotonic() < end:
            time.sleep(0.05)  # the vehicle's socket is open (it talks to its configured GCS only)
        sent = _attack(spoofer, 3.0)  # heartbeats first, before the real GCS exists
        gcs = Gcs(port, None, local_port=gcs_port)
        try:
            _gcs_connected(gcs, veh)
            st = gcs.stats()
            assert st["arm_cnt"] == 0 and st["sp_rx"] == 0, st
            assert st["strangers"] == sent, (st, sent)
            assert [m.get_type() for m in _received(spoofer, 0.5)] == []
        finally:
            gcs.close()
    finally:
        spoofer.close()


def test_a_new_gcs_takes_over_a_disarmed_vehicle_whose_gcs_went_silent(procs):
    port = free_port()
    veh = procs.vehicle(f"udpin:127.0.0.1:{port}", "--gcs-timeout", "1.0")
    first = Gcs(port, None)
    _gcs_connected(first, veh)
    first.close()  # gone (a console restarted on another port)
    second = Gcs(port, None)
    try:
        _gcs_connected(second, veh)  # after the first one's silence, the next GCS is answered
        assert second.command(400, 1.0) == 0 and second.armed()
    finally:
        second.close()


def test_console_with_a_configured_peer_ignores_an_earlier_stranger(plants):
    port, veh_port = free_port(), free_port()
    pl = plants(f"udpin:127.0.0.1:{port}", peer=f"127.0.0.1:{veh_port}")
    spoofer = MavLink(f"udpout:127.0.0.1:{port}", source_system=1, source_component=1)
    vehicle = MavLink(f"udpout:127.0.0.1:{port}", source_system=1, source_component=1, local_port=veh_port)
    try:
        got: list = []
        t0 = time.monotonic()
        end, k = t0 + 2.0, 0
        while time.monotonic() < end:  # the stranger heartbeats first, then both talk
            ms = int((time.monotonic() - t0) * 1000) + 1000
            _spoof_vehicle(spoofer, ms + FUTURE_MS)
            if k > 20:
                mod = vehicle.mod
                base = px4.base_mode_flags("AUTO.LOITER", False)
                vehicle.send(mod.MAVLink_heartbeat_message(2, 12, base, px4.custom_mode("AUTO.LOITER"), 3, 3))
                vehicle.send(mod.MAVLink_attitude_message(ms, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
                vehicle.send(mod.MAVLink_local_position_ned_message(ms, 0.0, 0.0, -0.3, 0.0, 0.0, 0.0))
            got += [r.msg.get_type() for r in vehicle.poll(0.0)]
            k += 1
            time.sleep(0.01)
        st = pl.status()
        assert st.peer.startswith(f"127.0.0.1:{veh_port} "), st.peer
        assert st.state == LinkState.CONNECTED and st.link_ok, st
        assert st.vehicle_seen and not st.vehicle_armed and st.vehicle_mode == "AUTO.LOITER"
        est = pl.estimate()
        assert abs(est.roll) < 0.1 and abs(est.p[2] - 0.3) < 0.05, est
        got += [m.get_type() for m in _received(vehicle, 0.3)]
        assert "HEARTBEAT" in got  # the console talks to its configured peer ...
        assert [m.get_type() for m in _received(spoofer, 0.3)] == []  # ... and to nobody else
        assert SPOOF_TEXT.decode() not in st.statustext and st.strangers > 100
    finally:
        spoofer.close()
        vehicle.close()


def test_a_jump_of_the_vehicle_clock_does_not_lock_out_its_stream(plants):
    """One sample stamped 14 h ahead (a glitch), then the vehicle's clock going back 100 s (a
    reboot): the console takes the vehicle's stream again, without a link-loss failsafe."""
    port = free_port()
    pl = plants(f"udpin:127.0.0.1:{port}")
    veh = MavLink(f"udpout:127.0.0.1:{port}", source_system=1, source_component=1)
    mod = veh.mod
    t0 = time.monotonic()
    offset_ms, z = 200_000, 0.1

    def stream(seconds: float) -> None:
        end, next_hb = time.monotonic() + seconds, 0.0
        while time.monotonic() < end:
            now = time.monotonic()
            if now >= next_hb:
                next_hb = now + 0.5
                veh.send(
                    mod.MAVLink_heartbeat_message(
                        2, 12, px4.base_mode_flags("AUTO.LOITER", False), px4.custom_mode("AUTO.LOITER"), 3, 3
                    )
                )
            ms = int((now - t0) * 1000) + offset_ms
            veh.send(mod.MAVLink_attitude_message(ms, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
            veh.send(mod.MAVLink_local_position_ned_message(ms, 0.0, 0.0, -z, 0.0, 0.0, 0.0))
            veh.send(mod.MAVLink_highres_imu_message(ms * 1000, 0, 0, -9.81, 0, 0, 0, 0.2, 0, 0.4, 1000, 0, 0, 20, 0x1FFF, 0))
            time.sleep(0.01)

    try:
        stream(1.5)
        _connected(pl)
        assert abs(pl.estimate().p[2] - 0.1) < 0.01
        ms = int((time.monotonic() - t0) * 1000) + offset_ms
        veh.send(mod.MAVLink_local_position_ned_message(ms + FUTURE_MS, 0.0, 0.0, -0.1, 0.0, 0.0, 0.0))  # the glitch
        z = 0.2
        stream(1.5)
        assert abs(pl.estimate().p[2] - 0.2) < 0.01, pl.status()  # its stream is flown on again
        offset_ms, z = 100_000, 0.3  # the clock goes back 100 s
        stream(1.5)
        assert abs(pl.estimate().p[2] - 0.3) < 0.01, pl.status()
        st = pl.status()
        assert st.state == LinkState.CONNECTED and st.last_failsafe is None and st.link_ok, st
        assert st.clock_jumps >= 2
    finally:
        veh.close()

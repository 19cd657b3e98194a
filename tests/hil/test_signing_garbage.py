"""MAVLink 2 signing against the test vehicle, rogue senders, and garbage on the link."""

from __future__ import annotations

import hashlib
import socket
import time

import numpy as np

from tmdc_console.hil import px4
from tmdc_console.hil.link import MavLink
from tmdc_console.hil.plant import LinkState

from .conftest import free_port


def _key(tmp_path, text: str, name: str) -> str:
    path = tmp_path / name
    path.write_text(hashlib.sha256(text.encode()).hexdigest())
    return str(path)


def _connected(pl, timeout=15.0):
    assert pl.wait_until(lambda s: s.state == LinkState.CONNECTED and s.state_age is not None and s.state_age < 0.2, timeout), (
        pl.status()
    )


def test_signed_session_ignores_unsigned_and_wrongly_signed_commands(procs, plants, tmp_path):
    key = _key(tmp_path, "secret", "k.key")
    port = free_port()
    procs.vehicle(f"udpin:127.0.0.1:{port}", "--signing-key", key)
    pl = plants(f"udpout:127.0.0.1:{port}", signing={"key": key})
    _connected(pl)  # signed both ways: the session works
    assert pl.status().signing
    rogues = [
        MavLink(f"udpout:127.0.0.1:{port}", source_system=1, source_component=191),  # unsigned
        MavLink(f"udpout:127.0.0.1:{port}", source_system=1, source_component=191, signing_key=hashlib.sha256(b"guess").digest()),
    ]
    try:
        for _ in range(10):
            for r in rogues:  # try to switch to offboard, arm, and push set points
                mod = r.mod
                r.send(mod.MAVLink_set_attitude_target_message(0, 1, 1, 3, [1, 0, 0, 0], 0, 0, 0, 0.9))
                r.send(mod.MAVLink_command_long_message(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0))
                r.send(mod.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
            time.sleep(0.05)
        time.sleep(0.5)
        stats = pl.vehicle_stats()
        assert stats["strangers"] == 60, stats  # every rogue frame dropped by the vehicle ...
        assert stats["sp_rx"] == 0 and stats["arm_cnt"] == 0, stats  # ... none acted on
        st = pl.status()
        assert not st.vehicle_armed and st.vehicle_mode == "AUTO.LOITER"
        for r in rogues:  # and the vehicle never answered them (they are not its peers)
            assert [m for m in (x.msg for x in r.poll(0.2))] == []
    finally:
        for r in rogues:
            r.close()


def test_console_with_signing_refuses_unsigned_state_and_garbage(procs, plants, tmp_path):
    key = _key(tmp_path, "secret", "k.key")
    port = free_port()
    pl = plants(f"udpin:127.0.0.1:{port}", signing={"key": key})
    procs.vehicle(f"udpout:127.0.0.1:{port}", "--signing-key", key, "--garbage-hz", "50")
    _connected(pl)
    rogue_unsigned = MavLink(f"udpout:127.0.0.1:{port}", source_system=1, source_component=1)
    rogue_wrong = MavLink(
        f"udpout:127.0.0.1:{port}", source_system=1, source_component=1, signing_key=hashlib.sha256(b"x").digest()
    )
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rng = np.random.default_rng(3)
    try:
        t_end = time.monotonic() + 3.0
        while time.monotonic() < t_end:  # a vehicle that claims to be armed, rolled 57 deg, 5 m up
            for r in (rogue_unsigned, rogue_wrong):
                mod = r.mod
                r.send(mod.MAVLink_heartbeat_message(2, 12, 129 | 28, px4.custom_mode("OFFBOARD"), 4, 3))
                r.send(mod.MAVLink_attitude_message(int(time.monotonic() * 1000) + 10_000_000, 1.0, 0, 0, 0, 0, 0))
                r.send(mod.MAVLink_local_position_ned_message(int(time.monotonic() * 1000) + 10_000_000, 0, 0, -5, 0, 0, 0))
            raw.sendto(rng.integers(0, 256, 40, dtype=np.uint8).tobytes(), ("127.0.0.1", port))
            raw.sendto(b"\xfd\xff", ("127.0.0.1", port))
            est = pl.estimate()
            assert abs(est.roll) < 0.1 and est.p[2] < 0.5
            time.sleep(0.02)
        st = pl.status()
        assert st.state == LinkState.CONNECTED and st.link_ok  # no failsafe, no crash
        assert not st.vehicle_armed and st.vehicle_mode == "AUTO.LOITER"
        assert st.strangers > 500, st  # the rogues' frames and the raw garbage: not the vehicle's
        assert sum(v for k, v in st.rejected.items() if k.startswith("bad:") and k != "bad:signature") > 0  # the garbage
        assert st.rates_in.get("ATTITUDE", 0) > 20  # the real stream kept flowing
        for r in (rogue_unsigned, rogue_wrong):
            assert [x.msg for x in r.poll(0.2)] == []  # the console never answers a stranger
    finally:
        raw.close()
        rogue_unsigned.close()
        rogue_wrong.close()


def test_console_with_signing_never_connects_to_an_unsigned_vehicle(procs, plants, tmp_path):
    key = _key(tmp_path, "secret", "k.key")
    port = free_port()
    procs.vehicle(f"udpin:127.0.0.1:{port}")  # no key
    pl = plants(f"udpout:127.0.0.1:{port}", signing={"key": key})
    time.sleep(4.0)  # the vehicle starts and answers (it accepts our signed frames without checking)
    st = pl.status()
    assert st.state == LinkState.CONNECTING and not st.vehicle_seen
    assert st.rejected.get("bad:signature", 0) > 50


def test_garbage_bytes_from_the_vehicle_are_skipped(procs, plants):
    port = free_port()
    procs.vehicle(f"udpin:127.0.0.1:{port}", "--garbage-hz", "100")
    pl = plants(f"udpout:127.0.0.1:{port}")
    _connected(pl)
    time.sleep(2.0)
    st = pl.status()
    assert st.state == LinkState.CONNECTED and st.link_ok
    assert sum(st.rejected.values()) > 50, st.rejected
    assert st.rates_in.get("HIGHRES_IMU", 0) > 30  # per-datagram parsing: the good stream still flows
    assert st.dropped <= 2

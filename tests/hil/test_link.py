"""The link layer on real sockets: per-datagram parsing survives garbage, signing refuses
unsigned and wrongly signed frames, strangers are never answered, the tlog replays in pymavlink."""

from __future__ import annotations

import hashlib
import os
import socket
import time

import numpy as np
from pymavlink import mavutil

from tmdc_console.hil.link import MavLink, TlogWriter, read_tlog

from .conftest import free_port

KEY = hashlib.sha256(b"tmdc test key").digest()


def _drain(link: MavLink, seconds: float = 0.3) -> list:
    out, end = [], time.monotonic() + seconds
    while time.monotonic() < end:
        out += [r.msg for r in link.poll(0.02)]
    return out


def _hb(link: MavLink) -> None:
    link.send(link.mod.MAVLink_heartbeat_message(2, 12, 0, 0, 3, 3))


def test_garbage_datagrams_do_not_swallow_good_frames():
    port = free_port()
    rx = MavLink(f"udpin:127.0.0.1:{port}")
    tx = MavLink(f"udpout:127.0.0.1:{port}", source_component=1)
    rng = np.random.default_rng(1)
    try:
        n = 200
        for k in range(n):
            junk = b"\xfd\xff" if k % 10 == 0 else rng.integers(0, 256, int(rng.integers(1, 80)), dtype=np.uint8).tobytes()
            tx.send_raw(junk)  # from the peer itself: a frame start claiming 255 bytes, or random bytes
            _hb(tx)
        got = [m for m in _drain(rx) if m.get_type() == "HEARTBEAT"]
        assert len(got) == n  # none lost: each datagram is parsed on its own
        assert sum(rx.rx_bad.values()) > 0 or rx.rx_unknown > 0
    finally:
        rx.close()
        tx.close()


def test_signing_refuses_unsigned_and_wrong_keys_and_strangers_never_become_peers():
    port = free_port()
    rx = MavLink(f"udpin:127.0.0.1:{port}", signing_key=KEY)
    good = MavLink(f"udpout:127.0.0.1:{port}", signing_key=KEY, source_system=1, source_component=1)
    unsigned = MavLink(f"udpout:127.0.0.1:{port}", source_system=1, source_component=1)
    wrong = MavLink(
        f"udpout:127.0.0.1:{port}", signing_key=hashlib.sha256(b"other").digest(), source_system=1, source_component=1
    )
    try:
        for _ in range(20):
            _hb(unsigned)
            _hb(wrong)
        msgs = _drain(rx)
        assert msgs == [] and rx.rx_bad["signature"] == 40
        assert rx.peer is None  # nobody to answer yet
        _hb(rx)  # goes nowhere
        assert _drain(unsigned, 0.2) == [] and _drain(wrong, 0.2) == []
        for _ in range(5):
            _hb(good)
        msgs = _drain(rx)
        assert len(msgs) == 5 and all(m.get_signed() for m in msgs)
        assert rx.peer is not None and rx.peer.addr == ("127.0.0.1", good.local_port)
        _hb(rx)
        back = _drain(good, 0.3)
        assert len(back) == 1 and back[0].get_signed()  # answered, signed
        assert _drain(unsigned, 0.2) == [] and _drain(wrong, 0.2) == []  # strangers still get nothing
        # a replayed signed frame (captured and re-sent, from the peer's own address) is refused:
        # its timestamp is not newer
        frame = good.send(good.mod.MAVLink_heartbeat_message(2, 12, 0, 0, 3, 3))
        _drain(rx, 0.2)
        bad = rx.rx_bad["signature"]
        good.send_raw(frame)
        assert _drain(rx, 0.2) == [] and rx.rx_bad["signature"] == bad + 1
    finally:
        for link in (rx, good, unsigned, wrong):
            link.close()


def test_tlog_replays_in_pymavlink(tmp_path):
    port = free_port()
    path = tmp_path / "s.tlog"
    tlog = TlogWriter(path)
    rx = MavLink(f"udpin:127.0.0.1:{port}", tlog=tlog)
    tx = MavLink(f"udpout:127.0.0.1:{port}", source_component=1)
    try:
        _hb(tx)  # the link locks to its sender
        for k in range(10):
            tx.send(tx.mod.MAVLink_attitude_message(k, 0.1 * k, 0.0, 0.0, 0.0, 0.0, 0.0))
        _drain(rx)
        _hb(rx)  # sent frames are logged too
        tlog.close()
        mine = read_tlog(path)
        assert [m.get_type() for _, m in mine] == ["HEARTBEAT"] + ["ATTITUDE"] * 10 + ["HEARTBEAT"]
        os.environ.setdefault("MAVLINK20", "1")
        log = mavutil.mavlink_connection(str(path), dialect="common")
        theirs = []
        while (m := log.recv_match(blocking=False)) is not None:
            theirs.append((m.get_type(), getattr(m, "roll", None)))
        assert theirs == [(m.get_type(), getattr(m, "roll", None)) for _, m in mine]
        assert abs(mine[0][0] - time.time()) < 60  # records carry UNIX time
    finally:
        rx.close()
        tx.close()


def test_tcp_client_waits_for_the_server_and_reconnects():
    port = free_port(socket.SOCK_STREAM)
    client = MavLink(f"tcp:127.0.0.1:{port}")  # nobody listening yet: no error, it retries
    try:
        server = MavLink(f"tcpin:127.0.0.1:{port}", source_component=1)
        for _ in range(3):
            deadline = time.monotonic() + 5
            got = []
            while not got and time.monotonic() < deadline:
                client.poll(0.05)
                server.poll(0.05)
                _hb(server)
                got = [m for m in _drain(client, 0.05) if m.get_type() == "HEARTBEAT"]
            assert got, "no heartbeat over TCP"
            server.transport.sock.close()  # the server drops the client: it comes back by itself
            server.transport.sock = None
        assert client.transport.reconnects >= 2
        server.close()
    finally:
        client.close()

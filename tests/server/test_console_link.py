"""The console flying the project's MAVLink test vehicle (a separate process on UDP loopback):
dry run by default, arming only with confirmation and dry run off, take-off, hover, a 15 N push
through the link, landing, kill -- all through the same REST API as the simulator."""

from __future__ import annotations

import time

import pytest

from tests.hil.conftest import Proc, free_port
from tests.server.clients import local_client
from tmdc_console.assembly import ConsoleConfig, create_app

from .conftest import wait_for


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    import sys

    port = free_port()
    root = tmp_path_factory.mktemp("vehicle")
    proc = Proc([sys.executable, "-m", "tmdc_console.testvehicle", "--link", f"udpin:127.0.0.1:{port}"], root / "vehicle.log")
    try:
        yield port
    finally:
        proc.stop()


@pytest.fixture(scope="module")
def console(vehicle, tmp_path_factory):
    root = tmp_path_factory.mktemp("console_link")
    # a link profile of our own: the test vehicle's push hook is allowed (never on a real FC)
    profile = root / "test_vehicle.yaml"
    profile.write_text(f"name: test_vehicle\nurl: udpout:127.0.0.1:{vehicle}\ntest_hooks: true\n")
    cfg = ConsoleConfig(logs_dir=root / "logs", profiles_dir=root / "p", ui=False, link=str(profile))
    with local_client(create_app(cfg)) as c:
        c.root = root
        yield c


def link(c) -> dict:
    return c.get("/api/link").json()


def test_dry_run_is_the_default_and_nothing_is_armed_or_sent(console):
    st = wait_for(lambda: (lambda s: s if s["vehicle_seen"] and s["would_send"] > 50 else None)(link(console)), timeout=30)
    assert st["dry_run"] is True and st["setpoints_sent"] == 0 and st["vehicle_armed"] is False
    assert console.get("/api/session").json()["plant"] == "mavlink"
    r = console.post("/api/flight/arm", json={"confirm": True})
    assert r.status_code == 409 and "dry run" in r.json()["detail"]
    assert console.put("/api/session/speed", json={"speed": 2.0}).status_code == 409
    assert console.post("/api/session/pause").status_code == 409
    assert (
        console.post("/api/scenario/events", json={"kind": "grasp", "params": {"mass": 0.5, "where": "centre"}}).status_code
        == 409
    )
    time.sleep(1.0)
    st = link(console)
    assert st["setpoints_sent"] == 0 and st["vehicle_armed"] is False


def test_armed_offboard_take_off_hover_push_and_land_through_the_link(console):
    wait_for(lambda: link(console)["vehicle_seen"] or None, timeout=30)  # also when run on its own
    assert console.put("/api/link/dry_run", json={"on": False}).json()["dry_run"] is False
    r = console.post("/api/flight/arm", json={})
    assert r.status_code == 409 and "confirmation" in r.json()["detail"]
    r = console.post("/api/flight/arm", json={"confirm": True})
    assert r.status_code == 200, r.json()
    wait_for(lambda: link(console)["state"] == "armed" and link(console)["vehicle_mode"] == "OFFBOARD", timeout=30)
    assert console.post("/api/flight/takeoff", json={"z": 0.5}).status_code == 200
    wait_for(
        lambda: (lambda s: s["flight"] == "flying" and abs(s["z"] - 0.5) < 0.05)(console.get("/api/session").json()), timeout=60
    )
    time.sleep(3.0)
    assert (
        console.post("/api/scenario/events", json={"kind": "push", "params": {"force": [0, 0, -15], "duration": 0.3}}).status_code
        == 200
    )
    ev = wait_for(
        lambda: (lambda m: m["last_event"] if (m.get("last_event") or {}).get("recovery_z_s") is not None else None)(
            console.get("/api/metrics").json()
        ),
        timeout=40,
    )
    assert 0.03 < ev["peak_z"] < 0.2
    st = link(console)
    assert st["setpoint_rate"] > 50 and st["setpoints_sent"] > 500
    assert console.post("/api/flight/land").status_code == 200
    wait_for(
        lambda: console.get("/api/session").json()["flight"] == "armed" and abs(console.get("/api/session").json()["z"]) < 0.05,
        timeout=60,
    )
    killed = console.post("/api/flight/kill").json()
    assert killed["link"]["state"] == "killed"
    # after a kill nothing streams until the user reconnects
    sent = link(console)["setpoints_sent"]
    time.sleep(1.0)
    assert link(console)["setpoints_sent"] == sent
    assert console.post("/api/link/reconnect").json()["state"] in ("connecting", "connected")
    # the session was recorded with its raw MAVLink stream beside it
    folders = sorted((console.root / "logs").iterdir())
    assert any((f / "session.tlog").exists() and (f / "session.tlog").stat().st_size > 10_000 for f in folders)


def test_back_to_the_simulator(console):
    assert console.put("/api/link", json={"link": None}).json()["plant"] == "simulation"
    assert console.get("/api/link").status_code == 404
    assert console.get("/api/session").json()["plant"] == "simulation"

"""Typed responses on a MAVLink link (the project's test vehicle on UDP loopback): the link's
status in every answer that carries it is its untyped serialisation, every key declared."""

from __future__ import annotations

import sys

import pytest

from tests.hil.conftest import Proc, free_port
from tmdc_console.assembly import ConsoleConfig, create_app

from .clients import local_client
from .conftest import wait_for
from .response_bytes import capture


@pytest.fixture(scope="module")
def linked(tmp_path_factory):
    root = tmp_path_factory.mktemp("typed_link")
    port = free_port()
    proc = Proc([sys.executable, "-m", "tmdc_console.testvehicle", "--link", f"udpin:127.0.0.1:{port}"], root / "vehicle.log")
    try:
        cfg = ConsoleConfig(
            logs_dir=root / "logs", profiles_dir=root / "p", ui=False, record=False, link=f"udpout:127.0.0.1:{port}"
        )
        with local_client(create_app(cfg)) as c:
            yield c
    finally:
        proc.stop()


def test_link_answers_keep_their_bytes(linked):
    with capture() as cap:
        wait_for(lambda: (lambda s: s["vehicle_seen"] and s["would_send"] > 20)(linked.get("/api/link").json()), timeout=30)
        wait_for(lambda: linked.get("/api/session").json()["link"]["vehicle_seen"], timeout=30)  # refreshed at 10 Hz
        assert linked.put("/api/link/dry_run", json={"on": True}).json()["dry_run"] is True
        assert linked.post("/api/flight/kill").json()["link"]["state"] == "killed"
        assert linked.post("/api/link/reconnect").status_code == 200
        assert linked.get("/api/session").status_code == 200
        r = linked.put("/api/link", json={"link": None})
        assert r.status_code == 200 and r.json() == {"plant": "simulation", "link": None}
        assert linked.put("/api/link/dry_run", json={"on": True}).status_code == 409  # the simulator refuses
        assert linked.get("/api/link").status_code == 404
    assert len(cap.seen) >= 8
    assert not cap.mismatches(), cap.mismatches()[:3]
    assert not cap.undeclared, sorted(set(cap.undeclared))

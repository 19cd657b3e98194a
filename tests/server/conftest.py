"""A live console app (session loop running at x4) behind FastAPI's test client."""

from __future__ import annotations

import time

import pytest
from fastapi.testclient import TestClient

from tests.server.clients import local_client
from tmdc_console.assembly import ConsoleConfig, create_app


def wait_for(predicate, timeout=30.0, poll=0.05):
    """Poll until predicate() is truthy (generous bound: the machine is shared)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(poll)
    raise AssertionError(f"condition not met within {timeout} s")


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    root = tmp_path_factory.mktemp("console")
    cfg = ConsoleConfig(speed=4.0, logs_dir=root / "logs", profiles_dir=root / "profiles", ui=False)
    with local_client(create_app(cfg)) as c:
        yield c


def airborne(client: TestClient, z: float = 0.5) -> None:
    """A fresh manual flight hovering near z."""
    client.post("/api/session/reset", json={})
    assert client.post("/api/flight/takeoff", json={"z": z}).status_code == 200
    wait_for(
        lambda: (
            client.get("/api/session").json()["flight"] == "flying" and abs(client.get("/api/session").json()["z"] - z) < 0.08
        ),
        timeout=60,
    )

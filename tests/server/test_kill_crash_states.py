"""After KILL or a crash the console tells the motors' truth: not armed, motors off, no thrust
on the plots, the KILL on the timeline (and so on every plot), and no arming a crashed vehicle
until a reset."""

from __future__ import annotations

from tmdc_console.live.telemetry import INDEX

from .conftest import airborne, wait_for


def newest_thrust(client, n: int = 5) -> list[float]:
    rows = client.get("/api/telemetry", params={"since": 0, "limit": 20000}).json()["rows"]
    return [r[INDEX["thrust"]] for r in rows[-n:]]


def test_after_kill_the_motors_state_is_shown_and_the_kill_is_an_event(client):
    airborne(client, 1.0)
    assert client.get("/api/session").json()["motors"] == "on" and min(newest_thrust(client)) > 10
    assert client.post("/api/flight/kill").status_code == 200
    st = wait_for(lambda: (s := client.get("/api/session").json())["flight"] == "disarmed" and s)
    assert st["armed"] is False and st["motors"] == "off" and st["thrust"] == 0.0, st
    t_kill = st["killed"]["t"]
    wait_for(lambda: client.get("/api/session").json()["t"] > t_kill + 0.2)
    assert newest_thrust(client) == [0.0] * 5  # the thrust plot shows the motors, not the last command
    kinds = [(e["kind"], e["label"]) for e in client.get("/api/scenario/events").json()]
    assert ("kill", "KILL") in kinds, kinds


def test_a_crashed_vehicle_is_not_armed_and_cannot_be_until_a_reset(client):
    airborne(client, 1.0)
    client.post("/api/flight/kill")  # it falls from 1 m: ground contact far above 0.5 m/s
    st = wait_for(lambda: (s := client.get("/api/session").json())["crash"] and s, timeout=60)
    assert st["armed"] is False and st["motors"] == "off" and st["flight"] == "disarmed", st
    for path, body in (("/api/flight/arm", {}), ("/api/flight/takeoff", {"z": 0.5})):
        r = client.post(path, json=body)
        assert r.status_code == 409 and "crashed" in r.json()["detail"] and "Reset" in r.json()["detail"], (path, r.text)
    st = client.get("/api/session").json()
    assert st["armed"] is False and st["motors"] == "off"
    client.post("/api/session/reset", json={})
    assert client.post("/api/flight/arm").status_code == 200
    assert wait_for(lambda: client.get("/api/session").json()["motors"] == "on")
    client.post("/api/session/reset", json={})

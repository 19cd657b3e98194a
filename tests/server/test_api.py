"""Every REST endpoint against a live session: results, 422s naming the field, 409s with a
reason -- and the flight keeps going through all of it."""

from __future__ import annotations

import math

from tmdc_console.core import specs
from tmdc_console.live.status import Status

from .conftest import airborne, wait_for


def sim_time(client) -> float:
    return client.get("/api/session").json()["t"]


def test_session_state_pause_step_speed_resume(client):
    s = client.get("/api/session").json()
    assert {"t", "speed", "paused", "preset", "vehicle", "flight", "pacing_error_ms_median"} <= set(s)
    assert client.post("/api/session/pause").json()["paused"] is True
    t0 = sim_time(client)
    assert sim_time(client) == t0  # paused: time stands still
    client.post("/api/session/step", json={"seconds": 0.5})
    wait_for(lambda: sim_time(client) >= t0 + 0.49)
    assert client.get("/api/session").json()["paused"] is True
    assert client.put("/api/session/speed", json={"speed": 3.0}).status_code == 422
    assert client.put("/api/session/speed", json={"speed": 2.0}).json()["speed"] == 2.0
    client.post("/api/session/resume")
    t1 = sim_time(client)
    wait_for(lambda: sim_time(client) > t1 + 0.5)
    client.put("/api/session/speed", json={"speed": 4.0})


def test_lists_and_reset_to_a_scenario(client):
    assert "paper_quad" in client.get("/api/vehicles").json()
    assert "hover_push" in client.get("/api/scenarios").json()
    r = client.post("/api/session/reset", json={"scenario": "nope"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "scenario"]
    assert client.post("/api/session/reset", json={"scenario": "hover_gripper", "seed": 3}).json()["scenario"] == "hover_gripper"
    wait_for(lambda: client.get("/api/session").json()["flight"] == "scenario" and sim_time(client) > 2.0)
    r = client.post("/api/flight/hover")
    assert r.status_code == 409 and "scenario" in r.json()["detail"]
    assert client.put("/api/session/vehicle", json={"name": "no_such"}).status_code == 422
    assert client.put("/api/session/vehicle", json={"name": "paper_quad_bare"}).json()["vehicle"] == "paper_quad_bare"
    client.put("/api/session/vehicle", json={"name": "paper_quad"})


def test_gains_read_schema_change_and_refusals(client):
    g = client.get("/api/gains").json()
    assert g["values"]["tmaf"]["alpha_z"] == 0.6 and g["changed"] == {}
    schema = client.get("/api/gains/schema").json()
    assert len(schema) == len(specs())
    alpha = next(s for s in schema if s["key"] == "tmaf.alpha_z")
    assert alpha["min"] == 0.0 and alpha["max"] == 3.0 and alpha["unit"] == "%/(m/s^2)/tick"
    r = client.patch("/api/gains", json={"tmaf": {"alpha_z": 0.7}, "pid_v": {"kp_z": 1.6}})
    assert (
        r.status_code == 200
        and r.json()["values"]["tmaf"]["alpha_z"] == 0.7
        and set(r.json()["applied"]) == {"tmaf.alpha_z", "pid_v.kp_z"}
    )
    t0 = sim_time(client)
    for body, loc in (
        ({"tmaf": {"alpha_z": 5}}, ["body", "tmaf", "alpha_z"]),
        ({"tmaf": {"alpha_zz": 1}}, ["body", "tmaf", "alpha_zz"]),
        ({"nonsense": {}}, ["body", "nonsense"]),
    ):
        r = client.patch("/api/gains", json=body)
        assert r.status_code == 422 and r.json()["detail"][0]["loc"] == loc, r.json()
    # NaN and inf are not JSON, but Python's parser accepts them: they must still be refused
    for raw in ('{"tmaf": {"alpha_z": NaN}}', '{"tmaf": {"alpha_z": Infinity}}'):
        r = client.patch("/api/gains", content=raw, headers={"content-type": "application/json"})
        assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "tmaf", "alpha_z"]
    r = client.put("/api/gains/pid_p.kp_z", json={"value": -1})
    assert r.status_code == 422 and "pid_p.kp_z" in r.json()["detail"][0]["msg"] and "0 .. 10" in r.json()["detail"][0]["msg"]
    r = client.put("/api/gains/tmaf.nope", json={"value": 1})
    assert r.status_code == 422 and "unknown gain" in r.json()["detail"][0]["msg"]
    assert client.put("/api/gains/tmaf.beta_z", json={"value": 0.03}).json()["values"]["tmaf"]["beta_z"] == 0.03
    assert sim_time(client) >= t0  # the flight went on through the refusals
    assert client.post("/api/gains/undo").json()["values"]["tmaf"]["beta_z"] == 0.02
    assert client.post("/api/gains/reset", json=["tmaf.alpha_z"]).json()["values"]["tmaf"]["alpha_z"] == 0.6


def test_gains_patch_takes_dotted_keys_like_the_python_api(client):
    r = client.patch("/api/gains", json={"tmaf.alpha_z": 0.7})
    assert r.status_code == 200, r.json()
    assert r.json()["values"]["tmaf"]["alpha_z"] == 0.7 and set(r.json()["applied"]) == {"tmaf.alpha_z"}
    # dotted and nested mixed, one request
    r = client.patch("/api/gains", json={"tmaf": {"beta_z": 0.03}, "tmaf.alpha_z": 0.65, "pid_v.kp_z": 1.7})
    assert r.status_code == 200 and set(r.json()["applied"]) == {"tmaf.beta_z", "tmaf.alpha_z", "pid_v.kp_z"}
    # refusals name the field, in either form
    for body, loc in (
        ({"tmaf.alpha_z": 5}, ["body", "tmaf", "alpha_z"]),
        ({"tmaf.alpha_zz": 1}, ["body", "tmaf", "alpha_zz"]),
        ({"nonsense.x": 1}, ["body", "nonsense"]),
    ):
        r = client.patch("/api/gains", json=body)
        assert r.status_code == 422 and r.json()["detail"][0]["loc"] == loc, r.json()
    r = client.patch("/api/gains", json={"tmaf": {"alpha_z": 0.8}, "tmaf.alpha_z": 0.9})
    assert r.status_code == 422 and "twice" in r.json()["detail"][0]["msg"]
    assert client.get("/api/gains").json()["values"]["tmaf"]["alpha_z"] == 0.65  # refused: nothing changed
    client.post("/api/gains/reset")
    assert client.post("/api/gains/reset").json()["changed"] == {}
    assert client.post("/api/gains/reset", json=["tmaf.bad"]).status_code == 422


def test_profiles_save_list_load(client):
    client.put("/api/gains/tmaf.alpha_z", json={"value": 0.9})
    assert client.post("/api/gains/profiles/save", json={"name": "api-test"}).status_code == 200
    assert "api-test" in client.get("/api/gains/profiles").json()
    client.post("/api/gains/reset")
    assert client.post("/api/gains/profiles/load", json={"name": "api-test"}).json()["values"]["tmaf"]["alpha_z"] == 0.9
    assert client.post("/api/gains/profiles/load", json={"name": "missing"}).status_code == 409
    assert client.post("/api/gains/profiles/save", json={"name": "../escape"}).status_code == 422
    client.post("/api/gains/reset")


def test_flight_commands_fly_the_vehicle(client):
    client.post("/api/session/reset", json={})
    r = client.post("/api/flight/hover")
    assert r.status_code == 409 and "take off first" in r.json()["detail"]
    assert client.post("/api/flight/takeoff", json={"z": 5.0}).status_code == 422
    airborne(client, 0.5)
    r = client.put("/api/flight/setpoint", json={"axis": "z", "mode": "position", "value": 0.7})
    assert r.status_code == 200 and r.json()["setpoint"]["p"][2] == 0.7
    wait_for(lambda: abs(client.get("/api/session").json()["z"] - 0.7) < 0.05, timeout=60)
    assert client.put("/api/flight/setpoint", json={"axis": "q", "mode": "position", "value": 1}).status_code == 422
    assert client.put("/api/flight/setpoint", json={"axis": "x", "mode": "velocity", "value": 9}).status_code == 409
    assert client.put("/api/flight/yaw", json={"yaw": 0.3}).json()["setpoint"]["yaw"] == 0.3
    assert client.put("/api/flight/preset", json={"preset": "da"}).json()["preset"] == "da"
    assert client.put("/api/flight/preset", json={"preset": "pid"}).status_code == 422
    client.put("/api/flight/preset", json={"preset": "tmdc"})
    assert client.post("/api/flight/land").json()["flight"] == "landing"
    wait_for(lambda: client.get("/api/session").json()["flight"] == "armed", timeout=60)
    assert abs(client.get("/api/session").json()["z"]) < 0.03
    assert client.post("/api/flight/disarm").json()["flight"] == "disarmed"


def test_kill_drops_motors_in_the_air(client):
    airborne(client, 0.6)
    assert client.post("/api/flight/kill").json()["flight"] == "disarmed"
    wait_for(lambda: client.get("/api/session").json()["z"] < 0.05 or client.get("/api/session").json()["crash"], timeout=30)
    assert_status_is_whole(client.app.state.session.status)


def assert_status_is_whole(st: Status) -> None:
    """The loop builds its status unvalidated (``model_construct``): it must fill every field of
    the model, and no other, with values the model accepts -- here with a KILL in force."""
    assert st.killed is not None and st.motors == "off"
    assert st.model_fields_set == set(Status.model_fields) and not st.model_extra
    again = Status.model_validate(st.model_dump())
    assert again.model_dump() == st.model_dump()


def test_events_metrics_and_tuning_steps(client):
    airborne(client, 0.5)
    r = client.post("/api/scenario/events", json={"kind": "push", "params": {"force": [0, 0, -15], "duration": 0.3}})
    assert r.status_code == 200 and r.json()["kind"] == "push"
    assert client.get("/api/scenario/events").json()[-1]["kind"] == "push"
    m = wait_for(
        lambda: (lambda m: m if (m.get("last_event") or {}).get("recovery_z_s") is not None else None)(
            client.get("/api/metrics").json()
        ),
        timeout=60,
    )
    assert 0.03 < m["last_event"]["peak_z"] < 0.2
    for body, loc in (
        ({"kind": "explode", "params": {}}, ["body", "kind"]),
        ({"kind": "grasp", "params": {"mass": -1, "where": "centre"}}, ["body", "params", "mass"]),
        ({"kind": "push", "params": {"force": [0, 0, "x"]}}, ["body", "params", "force", "2"]),
        ({"kind": "battery", "params": {"level": "empty"}}, ["body", "params", "level"]),
        ({"kind": "sensor", "params": {"vibration": -2.0}}, ["body", "params", "vibration"]),
    ):
        r = client.post("/api/scenario/events", json=body)
        assert r.status_code == 422 and r.json()["detail"][0]["loc"][: len(loc)] == loc, r.json()
    assert client.post("/api/scenario/events", json={"kind": "release", "params": {}}).status_code == 409  # nothing held
    assert client.post("/api/scenario/events", json={"kind": "sensor", "params": {"vibration": 2.0}}).status_code == 200
    assert (
        client.post("/api/scenario/events", json={"kind": "grasp", "params": {"mass": 0.7, "where": "centre"}}).status_code == 200
    )
    wait_for(lambda: client.get("/api/session").json()["payloads"] == ["payload"])
    step = client.post("/api/tuning/step", json={"axis": "z", "size": 0.2}).json()
    assert step["axis"] == "z" and math.isclose(step["end"] - step["start"], 0.2)
    done = wait_for(
        lambda: (lambda st: st if st and st[-1]["done"] else None)(client.get("/api/metrics").json()["steps"]), timeout=60
    )
    assert done[-1]["rise_s"] is not None and done[-1]["rise_s"] > 0
    assert client.post("/api/tuning/step", json={"axis": "w", "size": 0.2}).status_code == 422


def test_telemetry_rest_and_websocket_and_recordings(client):
    airborne(client, 0.5)
    t = client.get("/api/telemetry", params={"since": 0, "limit": 50}).json()
    assert t["fields"][0] == "t" and len(t["rows"]) == 50 and t["seq"] > 50
    with client.websocket_connect("/api/telemetry/ws") as ws:
        head = ws.receive_json()
        assert head["fields"][3] == "z"
        got = 0
        while got < 40:
            msg = ws.receive_json()
            got += len(msg["rows"])
        z = msg["rows"][-1][3]
        assert 0.3 < z < 0.7
    recs = client.get("/api/recordings").json()
    assert recs and recs[0]["name"]
    finished = next(r for r in recs if r["complete"])
    r = client.get(f"/api/recordings/{finished['name']}/download")
    assert r.status_code == 200 and r.content[:8] == b"\x89MCAP0\r\n"
    assert client.get("/api/recordings/../etc/download").status_code in (400, 404)
    assert client.get("/api/recordings/nope/download").status_code == 404


def test_openapi_documents_everything(client):
    paths = client.get("/openapi.json").json()["paths"]
    for p in (
        "/api/session",
        "/api/gains",
        "/api/gains/{key}",
        "/api/flight/takeoff",
        "/api/scenario/events",
        "/api/metrics",
        "/api/telemetry",
        "/api/recordings",
        "/api/sweeps",
        "/api/sweeps/specs",
        "/api/sweeps/jobs",
        "/api/sweeps/jobs/{job_id}",
    ):
        assert p in paths
    patch = client.get("/openapi.json").json()["components"]["schemas"]["TmafPatch"]["properties"]["alpha_z"]
    assert any(opt.get("maximum") == 3.0 for opt in patch["anyOf"])


def test_a_flight_log_overlays_the_plots_with_a_time_offset(client, tmp_path):
    from tmdc_console.loop.headless import run_headless

    logs = client.app.state.session.logs_dir  # the API opens logs from the logs folder only
    run_headless("hover_gripper", out=logs / "flight", plots=False)
    r = client.post("/api/logs/overlay", json={"path": "flight", "offset": 2.5})
    assert r.status_code == 200, r.json()
    body = r.json()
    assert body["offset"] == 2.5 and any(p["kind"] == "hover" for p in body["summary"]["phases"])
    assert client.get("/api/logs/overlay").json()["name"] == "recording"
    assert client.put("/api/logs/overlay/offset", json={"offset": -1.0}).json()["offset"] == -1.0
    bad = logs / "junk.bag"
    bad.write_bytes(b"\x00\x01not a bag at all" * 50)
    r = client.post("/api/logs/overlay", json={"path": str(bad)})
    assert r.status_code == 422 and "junk.bag" in r.json()["detail"][0]["msg"]
    assert client.put("/api/logs/overlay/offset", json={"offset": float("1e9")}).status_code == 422

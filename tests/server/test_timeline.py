"""The event timeline of a live flight: each event's response is frozen when its window closes,
tuning actions (preset switch, gain change, profile load, set point) are events of their own,
a profile load shows its diff first and undoes in one step, and flight time counts from arming."""

from __future__ import annotations

import shutil
from pathlib import Path

from .conftest import airborne, wait_for

REPO = Path(__file__).resolve().parents[2]


def events(client) -> list[dict]:
    return client.get("/api/scenario/events").json()


def test_an_events_response_freezes_when_its_window_closes(client):
    airborne(client, 0.5)
    r = client.post("/api/scenario/events", json={"kind": "grasp", "params": {"mass": 0.15, "where": "jaw", "name": "w2"}})
    assert r.status_code == 200
    grasp = wait_for(lambda: (lambda e: e if e["kind"] == "grasp" and not e["open"] else None)(events(client)[-1]), timeout=60)
    assert grasp["closed_by"] == "recovered" and grasp["peak_z"] is not None and grasp["recovery_z_s"] is not None
    # a preset switch (to MI, whose model does not know the payload): its own event, measured on
    # its own, and the grasp's numbers stay what they were when its window closed
    assert client.put("/api/flight/preset", json={"preset": "mi"}).status_code == 200
    t_switch = client.get("/api/session").json()["t"]
    wait_for(lambda: client.get("/api/session").json()["t"] > t_switch + 6.0, timeout=60)
    evs = events(client)
    kinds = [e["kind"] for e in evs]
    g = [e for e in evs if e["kind"] == "grasp"][-1]
    sw = evs[-1]
    assert kinds[-2:] == ["grasp", "preset"] and sw["label"] == "preset tmdc -> mi"
    assert g == grasp  # frozen: the same numbers, window and reason
    assert sw["in_flight"] and sw["peak_z"] is not None
    # a gain change, and a profile load, are events too; each closes the one before
    client.put("/api/flight/preset", json={"preset": "tmdc"})
    client.put("/api/gains/tmaf.alpha_z", json={"value": 0.8})
    client.post("/api/gains/profiles/save", json={"name": "timeline-test"})
    client.put("/api/gains/tmaf.alpha_z", json={"value": 0.7})
    client.post("/api/gains/profiles/load", json={"name": "timeline-test"})
    evs = events(client)
    assert [e["kind"] for e in evs[-4:]] == ["preset", "gains", "gains", "profile"]
    assert evs[-4]["closed_by"] == "next event: tmaf.alpha_z 0.6 -> 0.8"
    assert evs[-1]["label"].startswith("profile timeline-test") and "1 changed" in evs[-1]["label"]
    m = client.get("/api/metrics").json()
    assert m["last_event"]["kind"] == "profile" and [e["kind"] for e in m["events"][-4:]] == [
        "preset",
        "gains",
        "gains",
        "profile",
    ]
    client.post("/api/gains/reset")
    client.post("/api/scenario/events", json={"kind": "release", "params": {}})


def test_loading_a_profile_shows_its_diff_first_and_undoes_in_one_step(client):
    profiles = client.app.state.session.book.profiles_dir
    profiles.mkdir(parents=True, exist_ok=True)
    shutil.copy(REPO / "sim" / "profiles" / "tuned_da.yaml", profiles / "tuned_da.yaml")
    client.post("/api/gains/reset")
    client.put("/api/flight/preset", json={"preset": "tmdc"})
    client.put("/api/gains/tmaf.alpha_z", json={"value": 0.7})  # the user's edit
    d = client.get("/api/gains/profiles/tuned_da/diff").json()
    assert d["changes"] == {"tmaf.alpha_z": [0.7, 0.6]}  # loading it would undo the edit: said first
    assert d["identical_to_paper"] is True and d["from_paper"] == {}
    assert d["preset"] == "da" and d["preset_in_force"] == "tmdc"
    assert client.get("/api/gains").json()["values"]["tmaf"]["alpha_z"] == 0.7  # a preview changes nothing
    assert client.get("/api/gains/profiles/nope/diff").status_code == 404
    r = client.post("/api/gains/profiles/load", json={"name": "tuned_da"}).json()
    assert r["preset"] == "da" and r["values"]["tmaf"]["alpha_z"] == 0.6 and r["loaded"]["identical_to_paper"]
    ev = events(client)[-1]
    assert ev["kind"] == "profile" and "the paper's table" in ev["label"] and "preset tmdc -> da" in ev["label"]
    # one undo step: the gains and the preset as they were before the load
    u = client.post("/api/gains/undo").json()
    assert u["values"]["tmaf"]["alpha_z"] == 0.7
    wait_for(lambda: client.get("/api/session").json()["preset"] == "tmdc", timeout=10)  # the status refreshes on a tick
    assert client.post("/api/gains/undo").json()["values"]["tmaf"]["alpha_z"] == 0.6  # then the edit itself
    client.post("/api/gains/reset")


def test_flight_time_counts_from_arming_and_the_sim_clock_stays(client):
    client.post("/api/session/reset", json={})
    wait_for(lambda: client.get("/api/session").json()["t"] > 2.0, timeout=30)  # idle on the ground
    s = client.get("/api/session").json()
    assert s["flight_t"] is None and s["armed_at"] is None
    client.post("/api/flight/takeoff", json={"z": 0.5})
    s = wait_for(
        lambda: (lambda s: s if s["flight_t"] is not None and s["flight_t"] > 1.0 else None)(client.get("/api/session").json())
    )
    assert s["armed_at"] > 2.0 and abs(s["t"] - s["armed_at"] - s["flight_t"]) < 0.05
    tele = client.get("/api/telemetry", params={"since": 0, "limit": 20000}).json()
    i_t, i_f = tele["fields"].index("t"), tele["fields"].index("t_flight")
    before = [r for r in tele["rows"] if r[i_t] < s["armed_at"] - 0.01]
    after = [r for r in tele["rows"] if r[i_t] > s["armed_at"] + 1e-9]
    assert before and all(r[i_f] is None for r in before)  # not flying yet: no flight time
    assert after and abs(after[0][i_f]) < 0.02 and all(abs(r[i_t] - s["armed_at"] - r[i_f]) < 1e-6 for r in after)
    takeoff = next(e for e in events(client) if e["label"].startswith("take off"))
    assert abs(takeoff["t_flight"]) < 0.05 and takeoff["t"] > 2.0


def test_named_references_are_kept_across_a_restart_and_compared_side_by_side(client):
    from tmdc_console.live.session import Session

    airborne(client, 0.5)
    client.post("/api/scenario/events", json={"kind": "push", "params": {"force": [0, 0, -15], "duration": 0.3}})
    wait_for(lambda: (lambda e: e if e["kind"] == "push" and not e["open"] else None)(events(client)[-1]), timeout=60)
    r = client.post("/api/references", json={"name": "paper push"})
    assert r.status_code == 200, r.json()
    st = r.json()
    assert st["active"]["name"] == "paper push" and "paper gains" in st["active"]["label"] and "tmdc" in st["active"]["label"]
    assert [k["name"] for k in st["kept"]][:1] == ["paper push"]
    assert client.post("/api/references", json={"name": "../x"}).status_code == 422
    # B: other gains, the same push
    client.put("/api/gains/tmaf.alpha_z", json={"value": 1.2})
    client.post("/api/scenario/events", json={"kind": "push", "params": {"force": [0, 0, -15], "duration": 0.3}})
    wait_for(lambda: (lambda e: e if e["kind"] == "push" and not e["open"] else None)(events(client)[-1]), timeout=60)
    client.put("/api/references/align", json={"align": "last event"})
    ab = client.get("/api/references/ab").json()
    assert ab["A"].startswith("'paper push'") and ab["B"].startswith("live:") and "1 gain off" in ab["B"]
    assert ab["aligned"] == "A's last push on B's" and ab["shift_s"] > 0
    peak = next(r for r in ab["rows"] if r["metric"] == "last push: peak z (m)")
    assert peak["A"] is not None and peak["B"] is not None and peak["A"] != peak["B"]
    # a restart: the kept reference is still there, with its series and its metrics
    s = Session(record=False, logs_dir=client.app.state.session.logs_dir)
    try:
        assert "paper push" in s.compare.references.names()
        ref = s.compare.select("paper push")
        assert ref.t.size > 100 and {"z", "thrust", "d_gamma", "x_err", "tilt_deg", "roll_cmd_deg"} <= set(ref.series)
        assert any(e["kind"] == "push" for e in ref.metrics["events"])
    finally:
        s.stop()
    assert client.delete("/api/references/paper push").json()["active"] is None
    client.post("/api/gains/reset")

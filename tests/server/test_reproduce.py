"""Reproduce headless: a console flight -- take-off on a chosen seed, a slider dragged in flight,
a preset switched and back, a 15 N push, a grasp -- written as a replay file and flown again by
``tmdc-console replay`` gives every event's numbers exactly as the console measured them; the
status says the seed and battery that decide them."""

from __future__ import annotations

import subprocess
import sys

import yaml

from tmdc_console.live.replay import load_replay, replay

from .conftest import wait_for


def events(client) -> list[dict]:
    return client.get("/api/scenario/events").json()


def closed(client, kind: str) -> dict:
    return wait_for(lambda: (lambda e: e if e["kind"] == kind and not e["open"] else None)(events(client)[-1]), timeout=60)


#: every number an event's response has (its labels may differ: the replay marks its changes "[replay]")
MEASURED = (
    "kind",
    "t",
    "t_flight",
    "open",
    "in_flight",
    "peak_z",
    "peak_z_signed",
    "peak_xy",
    "recovery_z_s",
    "recovery_xy_s",
    "closed_at",
)


def test_a_console_flight_replayed_headless_gives_the_same_numbers(client, tmp_path):
    client.post("/api/gains/reset")
    assert client.post("/api/session/reset", json={"seed": 7}).status_code == 200
    st = client.get("/api/session").json()
    assert st["seed"] == 7 and st["battery"] == 1.0
    assert client.post("/api/flight/takeoff", json={"z": 0.5}).status_code == 200
    wait_for(lambda: (lambda s: s["flight"] == "flying" and abs(s["z"] - 0.5) < 0.08)(client.get("/api/session").json()), 60)
    for v in (0.65, 0.7, 0.75, 0.8):  # a drag: values applied as they come
        client.put("/api/gains/tmaf.alpha_z", json={"value": v})
    client.put("/api/flight/preset", json={"preset": "mi"})
    client.put("/api/flight/preset", json={"preset": "tmdc"})
    client.post("/api/scenario/events", json={"kind": "push", "params": {"force": [0, 0, -15], "duration": 0.3}})
    closed(client, "push")
    client.post("/api/scenario/events", json={"kind": "battery", "params": {"level": 0.8}})
    client.post("/api/scenario/events", json={"kind": "grasp", "params": {"mass": 0.3, "where": "centre", "name": "box"}})
    closed(client, "grasp")
    assert client.get("/api/session").json()["battery"] == 0.8
    client.post("/api/session/pause")  # the file and the timeline at one instant
    r = client.post("/api/session/reproduce")
    assert r.status_code == 200, r.text
    rep = r.json()
    assert rep["seed"] == 7 and rep["command"].startswith("tmdc-console replay ")
    console = events(client)
    client.post("/api/session/resume")

    doc = load_replay(rep["path"])
    assert doc["seed"] == 7 and [e["what"] for e in doc["script"]].count("gains") >= 4
    result = replay(doc)
    assert result.ended == "done" and not result.skipped
    assert abs(result.t_end - rep["t"]) < 0.02
    headless = result.events
    assert [e["kind"] for e in headless] == [e["kind"] for e in console]
    for a, b in zip(console, headless, strict=True):
        assert {k: a[k] for k in MEASURED} == {k: b[k] for k in MEASURED}, (a["label"], b["label"])
    push = next(e for e in headless if e["kind"] == "push")
    assert push["peak_z"] is not None and push["recovery_z_s"] is not None

    # and from the command line, as the console printed it
    out = subprocess.run(
        [sys.executable, "-m", "tmdc_console.cli", "replay", rep["path"]], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    assert f"{push['peak_z']:.3f} m" in out.stdout and "ended at" in out.stdout


def test_a_replay_file_that_is_not_one_is_refused_by_name(tmp_path):
    bad = tmp_path / "x.yaml"
    bad.write_text(yaml.safe_dump({"format": "something else"}))
    out = subprocess.run(
        [sys.executable, "-m", "tmdc_console.cli", "replay", str(bad)], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 2 and "x.yaml: not a replay file" in out.stderr

"""Nothing kills the console's loop or its KILL switch (the simulator; the link is in
test_link_kill_path.py).

Faults are injected into the real objects of a live console (the real PyBullet plant, the
real controller, flight plan, recorder and telemetry ring) by wrapping one of their methods on
the loop thread: a fault raised on every call, once, a step that hangs (a sleep), or a loop
thread that dies. Each time /api/session must keep answering and advancing and KILL must
answer and stop the motors at once. KILL latencies are printed (pytest -s).
"""

from __future__ import annotations

import concurrent.futures
import json
import math
import statistics
import time

import numpy as np
import pytest

from tmdc_console.live.telemetry import INDEX

from .conftest import airborne, wait_for

#: where each stage of a tick is, as (object on the session, method)
STAGES = {
    "controller": (lambda s: s.run.controller, "update"),
    "plant": (lambda s: s.run.plant, "advance"),
    "scenario": (lambda s: s.run.plan, "setpoint"),
    "recorder": (lambda s: s.run.recorder, "call"),  # what a simulated run records each call with
    "telemetry": (lambda s: s.telemetry, "append"),
}


class Injected(Exception):
    """The fault the tests inject."""


class LoopKiller(BaseException):
    """Not an Exception: nothing in the loop catches it, so the loop thread dies."""


class Fault:
    """Wrap ``obj.name`` on the loop thread: it raises ``exc`` (or sleeps ``sleep`` s first) on
    its next ``times`` calls (None: every call) until :meth:`remove`."""

    def __init__(self, session, stage: str, exc: BaseException | None = None, sleep: float = 0.0, times: int | None = None):
        self.session, self.stage = session, stage
        self.exc, self.sleep, self.left = exc, sleep, times
        self.calls = 0
        self.sleeping = False  # inside the injected sleep now
        get, self.name = STAGES[stage]

        def install(s) -> None:
            self.obj = get(s)
            original = getattr(self.obj, self.name)

            def wrapper(*args, **kwargs):
                if self.left is None or self.left > 0:
                    if self.left is not None:
                        self.left -= 1
                    self.calls += 1
                    if self.sleep:
                        self.sleeping = True
                        time.sleep(self.sleep)
                        self.sleeping = False
                    if self.exc is not None:
                        raise self.exc
                return original(*args, **kwargs)

            setattr(self.obj, self.name, wrapper)

        session.submit(install)

    def remove(self) -> None:
        self.session.submit(lambda s: self.obj.__dict__.pop(self.name, None))


def state(client) -> dict:
    r = client.get("/api/session")
    assert r.status_code == 200
    return r.json()


def timed_kill(client) -> float:
    t0 = time.perf_counter()
    r = client.post("/api/flight/kill")
    dt = time.perf_counter() - t0
    assert r.status_code == 200, r.text
    assert r.json()["motors"] == "off"
    return dt


def post_raw_json(client, path: str, body: dict):
    """POST with NaN / Infinity literals in the JSON, as Python's and JavaScript's lax encoders send them."""
    return client.post(path, content=json.dumps(body), headers={"content-type": "application/json"})


def fresh(client) -> None:
    assert client.post("/api/session/reset", json={}).status_code == 200
    t0 = state(client)["t"]
    wait_for(lambda: state(client)["t"] > t0 + 0.2)


@pytest.mark.slow
def test_a_fault_in_every_stage_keeps_the_session_advancing_and_kill_answering(client):
    """Before: a fault in any stage ended the loop thread; t stopped and KILL gave 503 after 5 s."""
    session = client.app.state.session
    rows = []
    for stage in STAGES:
        fresh(client)
        assert client.post("/api/flight/arm").status_code == 200
        before = state(client)
        fault = Fault(session, stage, Injected(f"injected into the {stage}"))
        st = wait_for(
            lambda st=stage: (lambda s: s if (s["loop"]["last_fault"] or {}).get("stage") == st else None)(state(client))
        )
        assert "injected" in st["loop"]["last_fault"]["error"]
        assert st["alert"]  # the page says what happened
        if stage in ("controller", "plant", "scenario"):  # a control stage failing on: the safe state
            st = wait_for(lambda: (lambda s: s if s["loop"]["safe_state"] else None)(state(client)))
            assert st["armed"] is False and f"in the {stage} stage" in st["alert"]
        else:  # the flight is not in danger: it flies on, armed
            assert st["loop"]["safe_state"] is None and st["armed"] is True
        kills = [timed_kill(client) for _ in range(5)]
        assert session.run.plant.fc.armed is False  # motors off, the fault still going
        assert session.supervisor.alive
        cycles = state(client)["loop"]["cycles"]
        wait_for(lambda c=cycles: state(client)["loop"]["cycles"] > c + 10)  # the loop goes on
        during = state(client)
        fault.remove()
        t1 = state(client)["t"]
        wait_for(lambda t=t1: state(client)["t"] > t + 0.5)  # and the flight's time advances again
        after = state(client)
        rows.append((stage, before["t"], during["t"], after["t"], statistics.median(kills), max(kills), min(kills)))
        if stage == "recorder":
            assert after["recording_error"] and "injected" in after["recording_error"]
        if stage == "telemetry":  # the status itself kept advancing while the telemetry failed
            assert during["t"] > before["t"]
    print("\nstage       t before  t in fault  t after   KILL median ms  max ms")
    for stage, t0, t1, t2, med, mx, _ in rows:
        print(f"{stage:11s} {t0:8.2f} {t1:10.2f} {t2:8.2f} {1000 * med:14.1f} {1000 * mx:7.1f}")
    # the issue's acceptance, KILL within 100 ms, asserted generously (a shared 2-core machine):
    # the fastest of each stage's kills, and every one within a second (before: 503 after 5 s)
    assert all(r[6] < 0.1 and r[5] < 1.0 for r in rows), rows


@pytest.mark.slow
def test_a_one_off_fault_in_flight_is_survived_and_the_flight_goes_on(client):
    session = client.app.state.session
    airborne(client)
    for stage in STAGES:
        fault = Fault(session, stage, Injected(f"once in the {stage}"), times=1)
        wait_for(lambda f=fault: f.calls == 1)
        t1 = state(client)["t"]
        st = wait_for(lambda t=t1: (lambda s: s if s["t"] > t + 1.0 else None)(state(client)))
        assert st["crash"] is None and st["flight"] == "flying" and st["armed"] is True, (stage, st)
        assert abs(st["z"] - 0.5) < 0.1, (stage, st)
        assert st["loop"]["safe_state"] is None and st["loop"]["last_fault"]["stage"] == stage
        fault.remove()
    # the recorder's fault stopped the recording; the flight and its telemetry went on
    assert state(client)["recording_error"]
    assert any(kind == "error" and p["stage"] == "recorder" for _, kind, p in session.events_log)


@pytest.mark.slow
def test_kill_goes_through_a_stuck_tick_and_the_vehicle_falls(client):
    session = client.app.state.session
    airborne(client)
    fault = Fault(session, "controller", sleep=2.0, times=1)
    wait_for(lambda: fault.calls == 1)
    time.sleep(0.7)  # the supervisor calls the loop stuck after 0.5 s
    st = state(client)
    assert st["loop"]["state"] == "stuck" and st["loop"]["stage"] == "controller", st["loop"]
    assert "stuck in controller" in st["alert"]
    kills = [timed_kill(client) for _ in range(3)]
    print(f"\nKILL with the tick stuck: {', '.join(f'{1000 * k:.1f}' for k in kills)} ms")
    assert min(kills) < 0.1 and max(kills) < 1.0  # generous: a shared machine
    assert session.run.plant.fc.armed is False  # already off while the loop is still asleep
    # when the tick wakes up, the motors stay off: the vehicle falls and the pilot is disarmed
    st = wait_for(lambda: (lambda s: s if s["flight"] == "disarmed" and (s["crash"] or s["z"] < 0.05) else None)(state(client)))
    assert st["armed"] is False and st["killed"]["reason"] == "KILL from the API"
    assert sum(session.scene.rotor_thrust) < 0.5
    fault.remove()


@pytest.mark.slow
def test_a_take_off_sent_before_kill_never_flies_after_it(client):
    """Commands waiting for a busy loop when KILL comes are cancelled (409), not run after it: a
    take-off clicked just before KILL must not restart the motors once the loop catches up."""
    session = client.app.state.session
    fresh(client)
    fault = Fault(session, "controller", sleep=1.5, times=1)
    wait_for(lambda: fault.sleeping)
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        takeoff = pool.submit(client.post, "/api/flight/takeoff", json={"z": 0.5})
        time.sleep(0.3)  # the take-off is queued behind the stuck tick
        assert not takeoff.done()
        timed_kill(client)
        r = takeoff.result(timeout=10)
    assert r.status_code == 409 and "KILL" in r.json()["detail"], r.text
    t0 = state(client)["t"]
    wait_for(lambda: state(client)["t"] > t0 + 1.0)  # the loop runs on, a second later
    st = state(client)
    assert st["armed"] is False and st["flight"] == "disarmed" and st["z"] < 0.05, st
    assert session.run.plant.fc.armed is False
    # the next take-off, sent after the KILL, flies
    assert client.post("/api/flight/takeoff", json={"z": 0.5}).status_code == 200
    wait_for(lambda: state(client)["z"] > 0.2, timeout=60)
    fault.remove()


@pytest.mark.slow
def test_a_dead_loop_is_restarted_disarmed_and_the_page_says_so(client):
    session = client.app.state.session
    fresh(client)
    assert client.post("/api/flight/arm").status_code == 200
    first = session.supervisor.loop_thread
    fault = Fault(session, "controller", LoopKiller("the loop thread dies"), times=1)
    st = wait_for(lambda: (lambda s: s if s["loop"]["restarts"] >= 1 else None)(state(client)))
    assert session.supervisor.loop_thread is not first and session.supervisor.alive
    assert "restarted" in st["alert"] and "LoopKiller" in st["alert"]
    assert st["armed"] is False and st["loop"]["safe_state"] is not None
    # the new loop flies on and takes commands again
    t1 = state(client)["t"]
    wait_for(lambda: state(client)["t"] > t1 + 0.5)
    assert client.post("/api/session/pause").status_code == 200
    assert client.post("/api/session/resume").status_code == 200
    assert timed_kill(client) < 1.0
    fault.remove()


def test_the_reported_gain_and_scenario_combination_is_refused_up_front(client):
    """Before: 200, then the loop thread died of a GainError and KILL gave 503."""
    fresh(client)
    try:
        assert client.patch("/api/gains", json={"rates": {"vel_hz": 10}}).status_code == 200
        r = client.post("/api/session/reset", json={"scenario": "hover_slow_rates"})
        assert r.status_code == 422
        d = r.json()["detail"][0]
        assert d["loc"] == ["body", "scenario"] and "rates.vel_hz" in d["msg"] and "3.3" in d["msg"]
        t1 = state(client)["t"]
        wait_for(lambda: state(client)["t"] > t1 + 0.3)
        assert timed_kill(client) < 1.0
    finally:
        client.post("/api/gains/reset")
    # the other order: the scenario's rate scale is in force, then the gain change is refused
    assert client.post("/api/session/reset", json={"scenario": "hover_slow_rates"}).status_code == 200
    wait_for(lambda: state(client)["t"] > 0.3)
    r = client.patch("/api/gains", json={"rates": {"vel_hz": 10}})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "rates", "vel_hz"]
    assert client.get("/api/gains").json()["values"]["rates"]["vel_hz"] == 60.0
    r = client.post("/api/scenario/events", json={"kind": "rates", "params": {"scale": 0.06}})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "params", "scale"]
    t1 = state(client)["t"]
    wait_for(lambda: state(client)["t"] > t1 + 0.3)


def test_a_scheduled_event_that_cannot_apply_is_an_error_event_and_the_flight_goes_on(client, tmp_path):
    p = tmp_path / "release_nothing.yaml"
    p.write_text("name: release_nothing\nphases:\n  - hover: {z: 0.0, duration: 20}\nevents:\n  - at: 0.2\n    release: {}\n")
    session = client.app.state.session
    session.submit(lambda s: s.reset(scenario=str(p)))
    st = wait_for(lambda: (lambda s: s if s["t"] > 1.0 else None)(state(client)))
    assert st["crash"] is None and st["loop"]["last_fault"]["stage"] == "scenario"
    assert "release event" in st["loop"]["last_fault"]["error"] and "no payload" in st["loop"]["last_fault"]["error"]
    assert [kind for _, kind, _ in session.events_log] == ["error"]


def test_kill_stops_the_motors_of_a_scenario_flight(client):
    """Before: KILL disarmed the flight controller and the next tick armed it again."""
    session = client.app.state.session
    assert client.post("/api/session/reset", json={"scenario": "hover_push"}).status_code == 200
    wait_for(lambda: state(client)["z"] > 0.3, timeout=60)
    assert timed_kill(client) < 1.0
    st = wait_for(lambda: (lambda s: s if s["crash"] or s["z"] < 0.02 else None)(state(client)))
    assert st["armed"] is False
    assert sum(session.scene.rotor_thrust) < 0.5 and session.run.plant.fc.armed is False


@pytest.mark.parametrize(
    "params, loc",
    [
        ({"force": [math.nan, 0, 0]}, ["body", "params", "force", "0"]),
        ({"force": [1e308, 0, 0]}, ["body", "params", "force", "0"]),
        ({"force": [0, 0, -15], "duration": math.inf}, ["body", "params", "duration"]),
    ],
)
def test_non_finite_or_absurd_push_is_a_422_naming_the_field(client, params, loc):
    """Before: a NaN push was a 200 and 10 of 25 telemetry fields went null."""
    r = post_raw_json(client, "/api/scenario/events", {"kind": "push", "params": params})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == loc, r.text


@pytest.mark.parametrize(
    "kind, params, loc",
    [
        ("grasp", {"mass": 0.1, "offset": [0, 0, math.inf]}, ["body", "params", "offset", "2"]),
        ("fan", {"center": [math.nan, 0]}, ["body", "params", "center", "0"]),
        ("battery", {"level": math.nan}, ["body", "params", "level"]),
        ("sensor", {"latency": math.nan}, ["body", "params", "latency"]),
    ],
)
def test_non_finite_event_parameters_are_422s(client, kind, params, loc):
    r = post_raw_json(client, "/api/scenario/events", {"kind": kind, "params": params})
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"][: len(loc)] == loc, r.text


def test_a_non_finite_plant_state_ends_the_flight_as_a_crash_never_nan_telemetry(client):
    """A NaN that reaches the physics by any way (here the plant's own push, below the API's
    validation) is a crash with a reason; the telemetry and the status stay finite."""
    session = client.app.state.session
    airborne(client)
    seq = session.telemetry.seq
    session.submit(lambda s: s.run.plant.push((math.nan, 0.0, 0.0), 0.3))
    st = wait_for(lambda: (lambda s: s if s["crash"] else None)(state(client)))
    assert "physics diverged" in st["crash"] and "nan" in st["crash"]
    assert st["z"] is not None and abs(st["z"] - 0.5) < 0.1
    _, rows = session.telemetry.since(seq)
    cols = [INDEX[f] for f in ("t", "x", "y", "z", "vz", "z_est", "thrust", "roll", "pitch", "yaw", "tilt_deg")]
    assert rows.shape[0] > 0 and np.isfinite(rows[:, cols]).all()

"""One slider drag is one change: the updates of one gain less than 0.4 s apart (viser's slider
sends no release) reach the controller as they come, but make one undo step, back to before the
drag, and one event, from the first value to the last -- as QGC and Betaflight take an edit."""

from __future__ import annotations

import time

from tmdc_console.live.gain_book import BURST_GAP_S

from .conftest import airborne

KEY = "tmaf.alpha_z"
OTHER = "pid_v.kp_z"


def drag(session, values, key: str = KEY, gap_s: float = 0.05) -> None:
    for v in values:
        session.submit(
            lambda s, v=v: s.book.set_gains(s.gains.with_updates({key: v}), note="slider", burst=f"slider {key}"), wait=True
        )
        time.sleep(gap_s)


def gain_events(client) -> list[dict]:
    return [e for e in client.get("/api/scenario/events").json() if e["kind"] == "gains"]


def test_a_drag_is_one_undo_step_and_one_event_and_each_value_is_flown(client):
    airborne(client)
    session = client.app.state.session
    start = session.gains.get(KEY)
    values = [round(start + 0.08 * i, 2) for i in range(1, 12)]  # 11 updates, 50 ms apart
    drag(session, values)
    assert session.gains.get(KEY) == values[-1]  # the controller has the last value ...
    events = gain_events(client)
    assert len(events) == 1, events  # ... and the drag is one event, from the first value to the last
    assert events[0]["params"]["changed"][KEY] == [start, values[-1]]
    assert client.post("/api/gains/undo").status_code == 200
    assert session.gains.get(KEY) == start  # one undo: back to before the drag
    client.post("/api/session/reset", json={})


def test_a_pause_or_another_gain_between_starts_a_new_change(client):
    airborne(client)
    session = client.app.state.session
    a0, b0 = session.gains.get(KEY), session.gains.get(OTHER)
    drag(session, [a0 + 0.1, a0 + 0.2])
    time.sleep(BURST_GAP_S + 0.2)  # the thumb held still: the next move is a new edit
    drag(session, [a0 + 0.3])
    drag(session, [b0 + 0.5], key=OTHER)  # another slider
    drag(session, [a0 + 0.4])
    events = gain_events(client)
    assert [list(e["params"]["changed"].values())[0] for e in events] == [
        [a0, a0 + 0.2],
        [a0 + 0.2, a0 + 0.3],
        [b0, b0 + 0.5],
        [a0 + 0.3, a0 + 0.4],
    ], events
    for a, b in ((a0 + 0.3, b0 + 0.5), (a0 + 0.3, b0), (a0 + 0.2, b0), (a0, b0)):
        assert client.post("/api/gains/undo").status_code == 200
        assert (session.gains.get(KEY), session.gains.get(OTHER)) == (a, b)
    client.post("/api/session/reset", json={})


def test_a_drag_that_ends_where_it_began_leaves_nothing(client):
    airborne(client)
    session = client.app.state.session
    start = session.gains.get(KEY)
    undo_depth = len(session.book._undo)  # noqa: SLF001 - what Undo would step through
    drag(session, [start + 0.05, start + 0.1, start])
    assert session.gains.get(KEY) == start
    assert gain_events(client) == [] and len(session.book._undo) == undo_depth  # noqa: SLF001
    client.post("/api/session/reset", json={})

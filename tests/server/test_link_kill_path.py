"""KILL and the failsafe on a MAVLink link do not depend on the console's loop: the project's test
vehicle (a separate process on UDP loopback) is force-disarmed while the loop is stuck in a tick,
and a loop that dies or hangs stops the set points and asks the vehicle to land."""

from __future__ import annotations

import time

import pytest

from .conftest import wait_for
from .test_console_link import console, link, vehicle  # noqa: F401 - the module's fixtures
from .test_supervised_loop import Fault, LoopKiller, state, timed_kill

pytestmark = pytest.mark.slow


def armed(c) -> None:
    """Dry run off, armed in OFFBOARD (from wherever the session is)."""
    if link(c)["state"] in ("killed", "failsafe"):
        assert c.post("/api/link/reconnect").status_code == 200
    wait_for(lambda: link(c)["state"] == "connected" and not link(c)["vehicle_armed"], timeout=30)
    assert c.put("/api/link/dry_run", json={"on": False}).status_code == 200
    assert c.post("/api/flight/arm", json={"confirm": True}).status_code == 200
    wait_for(lambda: link(c)["state"] == "armed" and link(c)["vehicle_mode"] == "OFFBOARD", timeout=30)


def test_a_dead_loop_on_a_link_stops_the_set_points_and_asks_the_vehicle_to_land(console):  # noqa: F811
    wait_for(lambda: link(console)["vehicle_seen"], timeout=30)
    armed(console)
    session = console.app.state.session
    Fault(session, "controller", LoopKiller("the loop thread dies"), times=1)
    st = wait_for(lambda: (lambda s: s if s["loop"]["restarts"] >= 1 else None)(state(console)), timeout=10)
    assert "restarted" in st["alert"]
    ln = wait_for(lambda: (lambda s: s if s["state"] == "failsafe" else None)(link(console)), timeout=5)
    assert ln["last_failsafe"]["kind"] == "control_fault" and "control loop stopped" in ln["last_failsafe"]["reason"]
    sent = ln["setpoints_sent"]
    time.sleep(1.0)
    assert link(console)["setpoints_sent"] == sent  # the restarted loop does not stream again
    wait_for(lambda: link(console)["vehicle_mode"] == "AUTO.LAND" or not link(console)["vehicle_armed"], timeout=10)


def test_kill_reaches_the_vehicle_while_the_loop_is_stuck_in_a_tick(console):  # noqa: F811
    armed(console)
    assert console.post("/api/flight/takeoff", json={"z": 0.5}).status_code == 200
    wait_for(lambda: (lambda s: s["flight"] == "flying" and abs(s["z"] - 0.5) < 0.08)(state(console)), timeout=60)
    session = console.app.state.session
    fault = Fault(session, "controller", sleep=3.0, times=1)
    wait_for(lambda: fault.calls == 1, timeout=5)
    t_stuck = time.monotonic()
    assert fault.sleeping
    kill_s = timed_kill(console)
    print(f"\nKILL on the link with the loop stuck: {1000 * kill_s:.1f} ms")
    assert kill_s < 1.0  # generous (a shared machine); the point: the force-disarm reaches the vehicle
    assert link(console)["state"] == "killed"
    # the vehicle disarms (the force-disarm went out from the link's own thread) before the
    # stuck tick has even returned
    wait_for(lambda: not link(console)["vehicle_armed"], timeout=2.5)
    assert fault.sleeping, f"the tick returned first ({time.monotonic() - t_stuck:.2f} s)"
    sent = link(console)["setpoints_sent"]
    wait_for(lambda: not fault.sleeping, timeout=10)
    time.sleep(0.5)
    assert link(console)["setpoints_sent"] == sent  # and no set point left after the kill
    assert console.post("/api/link/reconnect").status_code == 200

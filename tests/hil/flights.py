"""Shared flight helpers for the HIL tests: short scenarios and what a good flight looks like."""

from __future__ import annotations

from typing import Any

from tmdc_console.hil.session import HilResult, HilSession
from tmdc_console.scenarios import scenario_from_mapping


def short_scenario(
    hover: float = 5.0, push_at: float | None = None, z: float = 0.5, name: str = "hil_test", events: tuple[dict, ...] = ()
) -> Any:
    """Take off to z (m), hover ``hover`` s (a 15 N downward push for 0.3 s ``push_at`` s into
    the hover, and any other ``events``, as a scenario file writes them), land at 0.2 m/s.
    Short, so the whole module stays within minutes."""
    data: dict[str, Any] = {
        "name": name,
        "phases": [{"takeoff": {"z": z}}, {"hover": {"z": z, "duration": hover}}, {"land": {"vz": -0.2}}],
    }
    data["events"] = list(events)
    if push_at is not None:
        data["events"].append({"at": {"phase": "hover", "after": push_at}, "push": {"force": [0, 0, -15], "duration": 0.3}})
    return scenario_from_mapping(data, "<test>")


def fly(plant: Any, scenario: Any, arm: bool = True, max_time: float = 90.0, **kw: Any) -> HilResult:
    return HilSession(plant, scenario, arm=arm, **kw).run(max_time=max_time)


def trace_text(res: HilResult, every: float = 1.0) -> str:
    """The flight at one line per ``every`` s, and the session's events (for failure messages)."""
    lines, next_t = [], -1e9
    for t, p, zsp, thr, live in zip(res.t, res.p, res.z_sp, res.thrust, res.live, strict=True):
        if t >= next_t:
            next_t = t + every
            lines.append(f"{t:6.1f} s z {p[2]:+.3f} z* {zsp:.2f} thrust {thr:5.1f} % {'plan' if live else 'idle'}")
    ev = [f"{t:6.1f} s {k} {p}" for t, k, p in res.events if k != "link_statustext"]
    phases = [(r.kind, round(r.start, 1), r.end and round(r.end, 1), r.reached and round(r.reached, 1)) for r in res.plan.phases]
    crash = [f"world crash: {res.world['crash']}"] if res.world and res.world.get("crash") else []
    return "\n".join([*lines, *ev, f"phases {phases}", *crash])


def assert_good_flight(res: HilResult, z: float = 0.5) -> dict[str, Any]:
    """Took off, hovered at z within a few cm, landed and disarmed: generous bounds, behaviour only."""
    s = res.summary()
    assert res.reason == "plan_done", f"{res.reason} {res.status.last_failsafe} {res.status.last_error}\n{trace_text(res)}"
    assert s["hover"], "the hover set point was never reached"
    h = s["hover"][0]
    assert abs(h["z_mean"] - z) < 0.04, s
    assert h["z_rmse"] < 0.06, s
    assert s["z_max"] < z + 0.2, s
    assert s["landed"], s
    assert not res.status.vehicle_armed, "the vehicle should be disarmed after landing"
    return s

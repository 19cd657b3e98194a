"""Closed loop on the full simulated vehicle (PyBullet + flight controller + sensors + EKF)
with the paper's gains. Numbers print with ``pytest -s``; ``docs/simulation.md`` quotes them."""

import pytest

from tmdc_console.core import PRESETS
from tmdc_console.loop.headless import run_headless

RUNS: dict[tuple[str, str], object] = {}


def run(scenario, controller="tmdc", seed=None):
    key = (scenario, controller, seed)
    if key not in RUNS:
        RUNS[key] = run_headless(scenario, controller, seed=seed)
    return RUNS[key]


def test_tmdc_takes_off_hovers_and_lands_in_the_open_workspace():
    r = run("thl_open")
    m = r.metrics
    assert m.crash is None
    assert [p["phase"] for p in m.phases] == ["takeoff", "hover", "land"]
    hover = m.phase("hover")
    print(
        f"\nthl_open tmdc: hover RMSE x {hover['rmse_x'] * 100:.1f} y {hover['rmse_y'] * 100:.1f} z {hover['rmse_z'] * 100:.1f} cm"
    )
    assert hover["rmse_z"] < 0.03 and hover["rmse_x"] < 0.03 and hover["rmse_y"] < 0.03
    assert abs(r.trace.p[-1, 2]) < 0.01  # back on the ground


def test_tmdc_holds_z_within_3cm_rmse_in_hover_with_the_gripper():
    hover = run("hover_gripper").metrics.phase("hover")
    print(f"\nhover_gripper tmdc: z RMSE {hover['rmse_z'] * 100:.2f} cm")
    assert hover["rmse_z"] < 0.03


def test_tmdc_survives_a_15N_push_and_recovers():
    ev = run("hover_push").metrics.event("push")
    print(f"\nhover_push tmdc: peak {ev['peak_z'] * 100:.1f} cm, recovered after {ev['recovery_z_s']:.2f} s")
    assert ev["peak_z_signed"] < 0  # pushed down
    assert ev["peak_z"] < 0.15
    assert ev["recovery_z_s"] is not None


def test_tmdc_returns_within_2cm_after_a_07kg_centre_grasp():
    m = run("grasp_centre").metrics
    grasp = m.event("grasp")
    print(f"\ngrasp_centre tmdc: peak {grasp['peak_z'] * 100:.1f} cm, back within 2 cm after {grasp['recovery_z_s']:.2f} s")
    assert grasp["recovery_z_s"] is not None
    assert m.crash is None


@pytest.mark.parametrize("controller", [c for c in PRESETS if c != "tmdc"])
def test_the_baselines_complete_the_same_runs_and_report(controller):
    r = run("hover_push", controller)
    m = r.metrics.as_dict()
    ev = r.metrics.event("push")
    crash = m["crash"]["reason"] if m["crash"] else "no crash"
    print(
        f"\nhover_push {controller}: {crash}, push peak {ev.get('peak_z', float('nan')) * 100:.1f} cm, recovery {ev.get('recovery_z_s')}"
    )
    assert r.trace.t[-1] > 10.0  # it flew; whether it coped is the report's business
    assert {"phases", "events", "max_tilt_deg"} <= set(m)


def test_same_scenario_and_seed_give_identical_metrics_another_seed_changes_only_the_noise():
    a = run_headless("hover_push", seed=3).metrics.as_dict()
    b = run_headless("hover_push", seed=3).metrics.as_dict()
    assert a == b
    c = run_headless("hover_push", seed=4).metrics.as_dict()
    assert c != a
    # the same flight: same phases and events, nearly the same timing and outcome
    assert [p["phase"] for p in c["phases"]] == [p["phase"] for p in a["phases"]]
    assert [e["kind"] for e in c["events"]] == [e["kind"] for e in a["events"]]
    assert abs(c["events"][0]["t"] - a["events"][0]["t"]) < 0.5
    assert abs(c["events"][0]["peak_z"] - a["events"][0]["peak_z"]) < 0.03

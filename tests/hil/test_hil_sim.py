"""HIL simulation mode on loopback: the console's PyBullet world feeds the test vehicle's
attitude loop with HIL_SENSOR (250 Hz) / HIL_STATE_QUATERNION / HIL_GPS, the vehicle answers
every sample with HIL_ACTUATOR_CONTROLS (lockstep), and TMDC flies it offboard -- through the
same link run the console flies, so the scenario's world events (a grasp) happen in the HIL world."""

from __future__ import annotations

from tmdc_console.hil.async_recorder import AsyncRecorder
from tmdc_console.hil.plant import LinkState, MavlinkPlant
from tmdc_console.hil.profile import HilOptions, resolve_profile
from tmdc_console.hil.world import HilWorld
from tmdc_console.recording import Recorder, load_recording

from .conftest import free_port
from .flights import assert_good_flight, fly, short_scenario

GRASP_AT = 6.5  # s into the hover, after the push has settled


def test_hil_takeoff_hover_push_land_in_lockstep(procs, tmp_path):
    port = free_port()
    procs.vehicle(f"udpin:127.0.0.1:{port}", "--mode", "hil")
    prof = resolve_profile(f"udpout:127.0.0.1:{port}", hil={})
    pl = MavlinkPlant(prof, world=HilWorld(HilOptions()), tlog=tmp_path / "session.tlog")
    try:
        assert pl.wait_until(lambda s: s.state == LinkState.CONNECTED and s.state_age is not None and s.state_age < 0.2, 20), (
            pl.status()
        )
        events = (
            {"at": {"phase": "hover", "after": GRASP_AT}, "grasp": {"mass": 0.3, "where": "centre", "name": "box"}},
            {"at": {"phase": "hover", "after": 1.0}, "rates": {"scale": 0.5}},  # the vehicle's loops are its own
        )
        rec = AsyncRecorder(Recorder(tmp_path / "recording", {"test": "hil sim"}))
        try:
            res = fly(pl, short_scenario(hover=10.0, push_at=3.0, events=events), recorder=rec)
            carried = [pl_.name for pl_ in pl.world.plant.payloads.values()]
        finally:
            rec.close()
        s = assert_good_flight(res)
        assert res.source == "truth"  # the world's ground truth, not the vehicle's telemetry
        flying = res.p[:, 2] > 0.2
        offset = (res.p - res.p_est)[flying].mean(axis=0)  # truth vs what TMDC flew on (FC telemetry)
        assert abs(offset).max() < 0.03, offset
        push = s["pushes"][0]
        assert 0.01 < push["dip"] < 0.25 and push["recovered_after"] is not None, push
        w = res.world
        rate = w["hil_sensor"] / w["t_sim"]
        lost = w["hil_sensor_answerable"] - w["answered"]
        print(
            f"\nHIL: {rate:.0f} HIL_SENSOR/s, {lost} unanswered of {w['hil_sensor_answerable']}, hover {s['hover'][0]}, truth - estimate {offset}"
        )
        assert 240 <= rate <= 251  # 250 Hz held for the whole flight
        assert w["lockstep"] and lost <= 2  # every sample answered, since the vehicle's first answer
        stats = pl.vehicle_stats()
        assert stats["hil_gap"] == 0, stats  # and none lost on the way in
        # the grasp happened in the world: it carried the box and needed more thrust to hold z
        assert carried == ["box"]
        hover = res.plan.phases[1]
        t_grasp = hover.start + GRASP_AT
        before = res.thrust[(res.t > t_grasp - 1.5) & (res.t < t_grasp)].mean()
        after = res.thrust[(res.t > hover.end - 1.5) & (res.t < hover.end)].mean()
        assert after > before * 1.04, (before, after)  # +9 % mass on the 3.4 kg frame
        skipped = [p for _, k, p in res.events if k == "event_skipped"]
        assert len(skipped) == 1 and "rates" in skipped[0]["reason"], res.events
        # recorded like a simulation: the world's truth, the events by their scenario names
        r = load_recording(tmp_path / "recording")
        kinds = [k for _, k, _ in r.events]
        assert kinds.count("grasp") == kinds.count("push") == 1 and "link_armed" in kinds, kinds
        assert len(r.truth["t"]) == len(r.estimate["t"]) > 1000
    finally:
        pl.close()

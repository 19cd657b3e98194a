"""HIL simulation mode on loopback: the console's PyBullet world feeds the test vehicle's
attitude loop with HIL_SENSOR (250 Hz) / HIL_STATE_QUATERNION / HIL_GPS, the vehicle answers
every sample with HIL_ACTUATOR_CONTROLS (lockstep), and TMDC flies it offboard."""

from __future__ import annotations

from tmdc_console.hil.plant import LinkState, MavlinkPlant
from tmdc_console.hil.profile import HilOptions, resolve_profile
from tmdc_console.hil.world import HilWorld

from .conftest import free_port
from .flights import assert_good_flight, fly, short_scenario


def test_hil_takeoff_hover_push_land_in_lockstep(procs, tmp_path):
    port = free_port()
    procs.vehicle(f"udpin:127.0.0.1:{port}", "--mode", "hil")
    prof = resolve_profile(f"udpout:127.0.0.1:{port}", hil={})
    pl = MavlinkPlant(prof, world=HilWorld(HilOptions()), tlog=tmp_path / "session.tlog")
    try:
        assert pl.wait_until(lambda s: s.state == LinkState.CONNECTED and s.state_age is not None and s.state_age < 0.2, 20), (
            pl.status()
        )
        res = fly(pl, short_scenario(hover=8.0, push_at=4.0))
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
    finally:
        pl.close()

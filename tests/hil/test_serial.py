"""The same over a serial link: a real pty pair (socat) between the console and the vehicle."""

from __future__ import annotations

from tmdc_console.hil.plant import LinkState

from .flights import assert_good_flight, fly, short_scenario


def _connected(pl, timeout=15.0):
    assert pl.wait_until(lambda s: s.state == LinkState.CONNECTED and s.state_age is not None and s.state_age < 0.2, timeout), (
        pl.status()
    )


def test_serial_dry_run_with_garbage_on_the_line(procs, plants, pty_pair):
    a, b = pty_pair
    procs.vehicle(f"{a},921600", "--garbage-hz", "5")
    pl = plants(f"{b},921600")
    _connected(pl)
    res = fly(pl, short_scenario(), arm=False, duration=3.0)
    st = pl.status()
    assert res.reason == "duration" and st.state == LinkState.CONNECTED and st.link_ok
    assert st.setpoints_sent == 0 and st.would_send > 150 and not st.vehicle_armed
    assert sum(st.rejected.values()) > 0, st.rejected  # garbage seen and skipped
    stats = pl.vehicle_stats()
    assert stats["sp_rx"] == 0 and stats["arm_cnt"] == 0


def test_serial_takeoff_hover_land(procs, plants, pty_pair):
    a, b = pty_pair
    procs.vehicle(f"{a},921600")
    pl = plants(f"{b},921600")
    _connected(pl)
    res = fly(pl, short_scenario(hover=4.0))
    s = assert_good_flight(res)
    print(f"\nserial flight: hover {s['hover'][0]}, latency {s['latency_ms']}")
    assert res.status.setpoints_sent > 800 and res.status.dropped < 20

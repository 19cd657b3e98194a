"""The third transport: TCP (the vehicle as the server, like a SITL's TCP port)."""

from __future__ import annotations

import socket

from tmdc_console.hil.plant import LinkState

from .conftest import free_port
from .flights import fly, short_scenario


def test_tcp_dry_run(procs, plants):
    port = free_port(socket.SOCK_STREAM)
    pl = plants(f"tcp:127.0.0.1:{port}")  # started first: the client waits for the server
    procs.vehicle(f"tcpin:127.0.0.1:{port}")
    assert pl.wait_until(lambda s: s.state == LinkState.CONNECTED and s.state_age is not None and s.state_age < 0.2, 15), (
        pl.status()
    )
    res = fly(pl, short_scenario(), arm=False, duration=2.0)
    st = pl.status()
    assert res.reason == "duration" and st.link_ok and st.setpoints_sent == 0 and st.would_send > 100
    assert (
        st.rates_in.get("HIGHRES_IMU", 0) > 30 and st.rtt_ms is not None
    )  # the stream flows (its exact rate is the machine's: 52 Hz seen on a loaded 2-core box)
    assert pl.vehicle_stats()["sp_rx"] == 0

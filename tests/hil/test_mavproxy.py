"""An independent MAVLink router in the middle: MAVProxy (its own venv, --no-deps) forwards
vehicle <-> console, and the offboard flight still works through it."""

from __future__ import annotations

import time

from tmdc_console.hil.plant import LinkState

from .conftest import free_port
from .flights import assert_good_flight, fly, short_scenario


def test_offboard_hover_through_mavproxy(procs, plants, mavproxy, tmp_path):
    a, b = free_port(), free_port()
    # vehicle -> udp a -> MAVProxy (master) -> udp b -> console; replies take the way back
    router = procs.start(
        [
            str(mavproxy.parent / "python"),
            str(mavproxy),
            f"--master=udpin:127.0.0.1:{a}",
            f"--out=udpout:127.0.0.1:{b}",
            "--daemon",
            "--non-interactive",
            "--no-state",
            "--default-modules=",
            "--streamrate=-1",
            "--source-system=254",
            "--nowait",
        ],
        "mavproxy",
        cwd=tmp_path,
    )
    pl = plants(f"udpin:127.0.0.1:{b}")
    time.sleep(1.0)
    procs.vehicle(f"udpout:127.0.0.1:{a}")
    ok = pl.wait_until(lambda s: s.state == LinkState.CONNECTED and s.state_age is not None and s.state_age < 0.2, 20)
    assert ok, (pl.status(), router.text()[-2000:])
    res = fly(pl, short_scenario(hover=4.0))
    s = assert_good_flight(res)
    print(f"\nthrough MAVProxy: hover {s['hover'][0]}, latency {s['latency_ms']}, rtt {res.status.rtt_ms} ms")
    assert router.alive()
    assert "SET_ATTITUDE_TARGET" not in pl.status().rejected

"""A fuzzer over every message the test vehicle and the console's MAVLink plant parse: random
field values (NaN, inf, extremes), torn frames, short payloads with a valid CRC, other message
types. The vehicle process never dies and its handlers never fail; the console's link thread
survives, its estimate and HIL world stay finite, and a real vehicle connects afterwards."""

from __future__ import annotations

import math
import socket
import time

import numpy as np
import pytest

from tmdc_console.hil.link import MavLink
from tmdc_console.hil.plant import LinkState, MavlinkPlant
from tmdc_console.hil.profile import resolve_profile
from tmdc_console.hil.world import HilWorld

from .conftest import free_port
from .mavfuzz import Fuzzer

#: what the test vehicle parses (HIL_* in --mode hil)
VEHICLE_PARSES = (
    "SET_ATTITUDE_TARGET",
    "SET_POSITION_TARGET_LOCAL_NED",
    "COMMAND_LONG",
    "COMMAND_INT",
    "PARAM_REQUEST_LIST",
    "PARAM_REQUEST_READ",
    "PARAM_SET",
    "TIMESYNC",
    "HIL_SENSOR",
    "HIL_STATE_QUATERNION",
)
# not 185 (flight termination): it would end every other path for the rest of the run
VEHICLE_COMMANDS = (20, 21, 22, 176, 179, 192, 400, 511, 512, 520, 31010, 31011)
#: what the console's plant parses from a vehicle
PLANT_PARSES = (
    "HEARTBEAT",
    "ATTITUDE",
    "LOCAL_POSITION_NED",
    "ODOMETRY",
    "HIGHRES_IMU",
    "SCALED_IMU",
    "EXTENDED_SYS_STATE",
    "COMMAND_ACK",
    "STATUSTEXT",
    "TIMESYNC",
    "NAMED_VALUE_INT",
    "NAMED_VALUE_FLOAT",
    "HIL_ACTUATOR_CONTROLS",
)


def _stats(gcs: MavLink) -> dict[str, int]:
    """The vehicle's counters (MAV_CMD_USER_2), asked for by its GCS (which heartbeats first:
    the vehicle obeys the GCS it locked to, and the fuzz comes from that GCS's socket)."""
    mod = gcs.mod
    out: dict[str, int] = {}
    end = time.monotonic() + 10.0
    next_ask = 0.0
    while "hil_gap" not in out and time.monotonic() < end:
        if time.monotonic() >= next_ask:
            next_ask = time.monotonic() + 0.5
            gcs.send(mod.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
            gcs.send(mod.MAVLink_command_long_message(1, 1, 31011, 0, *[0.0] * 7))
        for r in gcs.poll(0.05):
            if r.msg.get_type() == "NAMED_VALUE_INT":
                out[r.msg.name] = r.msg.value
    return out


@pytest.mark.parametrize("mode", ["sim", "hil"])
def test_fuzzing_every_message_the_vehicle_parses(procs, mode):
    port = free_port()
    veh = procs.vehicle(f"udpin:127.0.0.1:{port}", "--mode", mode)
    gcs = MavLink(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190)
    assert _stats(gcs).get("hdl_err") == 0, veh.text()[-2000:]
    fz = Fuzzer(seed=17 if mode == "sim" else 18, commands=VEHICLE_COMMANDS)
    sent = 0
    try:
        end = time.monotonic() + 7.0
        next_flight = 0.0
        while time.monotonic() < end:
            if time.monotonic() >= next_flight:  # now and then a good Hold + arm + take-off, so the
                next_flight = time.monotonic() + 1.0  # fuzz also meets a vehicle that flies
                for cmd, p in ((176, (1.0, 4.0, 3.0)), (400, (1.0,)), (22, ())):
                    msg = fz.mod.MAVLink_command_long_message(1, 1, cmd, 0, *p, *[float("nan")] * (7 - len(p)))
                    gcs.send_raw(msg.pack(fz.mav))
            for d in fz.datagrams(VEHICLE_PARSES, 40):
                gcs.send_raw(d)
                sent += 1
            gcs.poll(0.0)  # (what the vehicle answers is not looked at)
            time.sleep(0.02)
            assert veh.alive(), veh.text()[-3000:]
        time.sleep(0.5)
        assert veh.alive(), veh.text()[-3000:]
        st = _stats(gcs)
    finally:
        gcs.close()
    print(f"\nfuzzed the {mode} vehicle with {sent} datagrams: {st}")
    assert st, "the vehicle no longer answers"
    assert st["hdl_err"] == 0, [ln for ln in veh.text().splitlines() if "handler_error" in ln][:5]
    assert st["loop_err"] == 0, [ln for ln in veh.text().splitlines() if "loop_error" in ln][:5]
    assert st["cmd_rx"] > 500 and st["sp_bad"] > 30  # commands parsed and answered, non-finite set points dropped
    if mode == "sim":
        assert st["arm_cnt"] > 0  # the fuzz armed it too: the flying paths saw random input as well
    else:
        assert st["hil_rx"] > 100  # (its fuzzed HIL state is never "landed": it cannot arm)


def test_fuzzing_every_message_the_console_parses(procs, tmp_path):
    port = free_port()
    prof = resolve_profile(f"udpin:127.0.0.1:{port}").with_updates(hil={})
    pl = MavlinkPlant(prof, world=HilWorld(prof.hil))
    try:
        fz = Fuzzer(seed=5, src=(1, 1))  # as the vehicle (system 1, autopilot component)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sent, worst = 0, 0.0
        try:
            end = time.monotonic() + 7.0
            while time.monotonic() < end:
                for d in fz.datagrams(PLANT_PARSES, 40):
                    sock.sendto(d, ("127.0.0.1", port))
                    sent += 1
                est = pl.estimate()
                vals = [*est.p, *est.v, *est.a, est.roll, est.pitch, est.yaw, *est.omega]
                assert all(math.isfinite(float(x)) for x in vals), est
                tr = pl.truth()
                assert tr is not None and np.all(np.isfinite(tr.p)) and np.all(np.isfinite(tr.quat)), tr
                worst = max(worst, float(np.max(np.abs(est.p))))
                pl.status().as_dict()
                time.sleep(0.02)
        finally:
            sock.close()
        st = pl.status()
        print(f"\nfuzzed the console's plant with {sent} datagrams: rejected {st.rejected}")
        assert pl._thread.is_alive()  # noqa: SLF001 - the link thread must survive the fuzz
        assert st.rejected.get("handler_error", 0) == 0, st.last_error
        assert st.rejected.get("non_finite", 0) > 30  # NaN/inf samples refused, never flown on
        assert st.state in (LinkState.CONNECTING, LinkState.CONNECTED, LinkState.FAILSAFE)
        assert st.setpoints_sent == 0  # dry run: whatever it heard, nothing was sent
        # and the link still works: a real vehicle connects
        pl.reconnect()
        procs.vehicle(f"udpout:127.0.0.1:{port}")
        ok = pl.wait_until(lambda s: s.state == LinkState.CONNECTED and s.state_age is not None and s.state_age < 0.2, 20)
        assert ok, pl.status()
    finally:
        pl.close()

"""The pure safety checks: command limits and state freshness."""

from __future__ import annotations

import math

import numpy as np

from tmdc_console.core.types import Command, Diagnostics
from tmdc_console.hil.profile import Geofence, Safety
from tmdc_console.hil.safety import Freshness, limit_command

DIAG = Diagnostics(np.zeros(3), np.zeros(3), np.zeros(3), 0.0, 0.0, frozenset())


def cmd(thrust=50.0, roll=0.0, pitch=0.0, yaw_rate=0.0):
    return Command(0.0, thrust, roll, pitch, yaw_rate, DIAG)


def test_limits_clamp_thrust_tilt_and_yaw_rate():
    s = Safety(thrust_max=80, thrust_min=5, max_tilt=0.3, max_yaw_rate=0.5)
    lim = limit_command(cmd(99.0, 0.5, -0.9, 2.0), s)
    assert (lim.thrust, lim.roll, lim.pitch, lim.yaw_rate) == (80.0, 0.3, -0.3, 0.5)
    assert set(lim.clipped) == {"thrust", "roll", "pitch", "yaw_rate"}
    lim = limit_command(cmd(1.0, 0.1, 0.1, -0.1), s)
    assert lim.thrust == 5.0 and lim.clipped == ("thrust",)
    assert limit_command(cmd(50.0, 0.1), s).clipped == ()


def test_non_finite_commands_are_never_sent():
    s = Safety()
    for bad in (cmd(math.nan), cmd(roll=math.inf), cmd(yaw_rate=-math.inf)):
        assert limit_command(bad, s) is None


def test_geofence():
    g = Geofence(x=(-1, 1), y=(-2, 2), z_min=-0.5, z_max=1.5)
    assert g.contains((0, 0, 0.5)) and not g.contains((1.1, 0, 0.5)) and not g.contains((0, 0, 1.6))


def test_freshness_refuses_out_of_order_duplicates_and_delayed_samples():
    f = Freshness(stale_after=0.1)
    t_rx = 100.0
    for k in range(50):  # 100 Hz, 1 ms link latency
        assert f.check(k * 0.01, t_rx + k * 0.01 + 0.001) is None
    assert f.check(0.49, t_rx + 0.5) == "out_of_order"  # duplicate stamp
    assert f.check(0.30, t_rx + 0.5) == "out_of_order"  # older than the last accepted
    assert f.check(0.50, t_rx + 0.5 + 0.25) == "stale"  # newer, but 250 ms late
    assert f.check(0.51, t_rx + 0.511) is None  # the stream goes on
    f.reset()
    assert f.check(0.0, 5.0) is None  # after a reset (reconnect) anything new is accepted


def test_freshness_follows_a_clock_that_jumped_but_never_takes_duplicates():
    f = Freshness(stale_after=0.1)
    for k in range(50):
        assert f.check(1000.0 + k * 0.01, 5.0 + k * 0.01) is None
    # the clock goes back 900 s (a reboot): a few samples are refused, then its new time is followed
    verdicts = [f.check(100.0 + k * 0.01, 5.5 + k * 0.01) for k in range(20)]
    assert verdicts[0] == "out_of_order" and verdicts[-1] is None
    assert verdicts.index(None) <= Freshness.JUMP_SAMPLES and f.jumps == 1
    assert all(v is None for v in verdicts[verdicts.index(None) :])
    # a duplicate of every sample (two routes): each copy is refused, however long it goes on
    for k in range(100):
        t = 101.0 + k * 0.01
        assert f.check(t, 6.5 + k * 0.01) is None
        assert f.check(t, 6.5 + k * 0.01 + 0.001) == "out_of_order"
    # and a late, reordered burst from just before the last sample is never taken as a jump
    last = 101.0 + 99 * 0.01
    burst = [f.check(last - 0.05 + k * 0.005, 8.1 + k * 0.001) for k in range(10)]
    assert burst == ["out_of_order"] * 10 and f.jumps == 1

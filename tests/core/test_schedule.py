"""Multi-rate execution: each loop ticks at its declared rate whatever the caller's rate."""

import numpy as np
import pytest

from tmdc_console.core import Estimate, Setpoint, make_controller
from tmdc_console.core.schedule import LoopClock


def count_ticks(times):
    ctrl = make_controller("tmdc")
    counts = {"pos": 0, "vel": 0, "thrust": 0, "yaw": 0}
    per_call_max = 0
    for t in times:
        cmd = ctrl.update(Estimate(t=float(t), p=(0, 0, 0.5)), Setpoint.hover())
        for name in cmd.diag.ticked:
            counts[name] += 1
        per_call_max = max(per_call_max, len(cmd.diag.ticked & {"thrust"}))
    return counts, per_call_max


def test_called_at_1khz_each_loop_ticks_at_its_rate():
    counts, _ = count_ticks(np.arange(0, 10.0, 0.001))
    assert counts["pos"] == pytest.approx(300, abs=1)
    assert counts["vel"] == pytest.approx(600, abs=1)
    assert counts["thrust"] == pytest.approx(800, abs=1)
    assert counts["yaw"] == pytest.approx(300, abs=1)


def test_called_at_80hz_with_5ms_jitter_the_rates_hold():
    rng = np.random.default_rng(7)
    times = np.arange(0, 20.0, 1 / 80) + rng.uniform(-0.005, 0.005, 1600)
    counts, _ = count_ticks(np.sort(times))
    assert counts["thrust"] == 1600  # every call ticks TMAF once
    assert counts["vel"] == pytest.approx(1200, rel=0.01)
    assert counts["pos"] == pytest.approx(600, rel=0.01)


def test_called_at_50hz_the_faster_loops_tick_once_per_call():
    counts, per_call = count_ticks(np.arange(0, 4.0, 0.02))
    assert counts["thrust"] == 200 and counts["vel"] == 200 and per_call == 1
    assert counts["pos"] == pytest.approx(120, abs=1)


def test_dt_comes_from_timestamps_and_is_clamped_after_a_gap():
    clk = LoopClock(80.0, max_dt_factor=3.0)
    assert clk.poll(0.0) == pytest.approx(0.0125)  # first tick: one nominal period
    assert clk.poll(0.005) is None  # too early
    assert clk.poll(0.0131) == pytest.approx(0.0131)
    assert clk.poll(2.0) == pytest.approx(3 * 0.0125)  # a 2 s gap: clamped, no catch-up
    assert clk.poll(2.001) is None  # the grid re-anchored at the late call
    assert clk.poll(2.0125) == pytest.approx(0.0125)


def test_a_rate_change_takes_effect_on_the_next_tick():
    ctrl = make_controller("tmdc")
    n = 0
    for k in range(2000):
        t = k * 0.001
        if k == 1000:
            ctrl.set_gains(ctrl.gains.with_updates({"rates.thrust_hz": 40}))
        cmd = ctrl.update(Estimate(t=t, p=(0, 0, 0.5)), Setpoint.hover())
        n += k >= 1000 and "thrust" in cmd.diag.ticked
    assert n == pytest.approx(40, abs=1)

"""Gain changes, profile loads and preset switches in flight do not step the command."""

import numpy as np
import pytest

from tmdc_console.core import Gains, Setpoint

from .pointmass import fly
from .test_closed_loop import hover_state


def settle(ctrl, pl, seconds=4.0, t0=0.001):
    fly(ctrl, pl, Setpoint.hover(), seconds, t0=t0)
    return t0 + seconds


def next_thrust_tick(ctrl, pl, t):
    """Step until the thrust loop ticks; return its command."""
    dt = 0.001
    while True:
        t += dt
        cmd = ctrl.update(pl.estimate(t), Setpoint.hover())
        pl.step(cmd.thrust, dt)
        if "thrust" in cmd.diag.ticked:
            return cmd, t


@pytest.mark.parametrize(
    "change",
    [
        {"tmaf.alpha_z": 1.2, "tmaf.beta_z": 0.05},
        {"pid_v.kp_z": 3.0, "pid_v.ki_z": 1.0, "pid_p.kp_z": 2.0},
        {"pid_v.kd_z": 1.0},
        {"rates.thrust_hz": 120.0, "rates.vel_hz": 90.0},
        {"options.tmaf_accel_filter": True, "tmaf.accel_cutoff_hz": 5.0},
    ],
)
def test_a_gain_change_mid_hover_moves_thrust_by_less_than_1pct(change):
    ctrl, pl = hover_state("tmdc", 3.4, accel_noise=0.08)
    t = settle(ctrl, pl)
    before, t = next_thrust_tick(ctrl, pl, t)
    ctrl.set_gains(ctrl.gains.with_updates(change))
    after, _ = next_thrust_tick(ctrl, pl, t)
    assert abs(after.thrust - before.thrust) < 1.0


@pytest.mark.parametrize("change", [{"px4.mpc_z_vel_p_acc": 8.0}, {"px4.mpc_z_p": 0.5, "px4.mpc_z_vel_d_acc": 0.5}])
def test_a_px4_z_loop_gain_change_is_absorbed(change):
    ctrl, pl = hover_state("px4-hte", 3.4, accel_noise=0.08)
    t = settle(ctrl, pl)
    before, t = next_thrust_tick(ctrl, pl, t)
    ctrl.set_gains(ctrl.gains.with_updates(change))
    after, _ = next_thrust_tick(ctrl, pl, t)
    assert abs(after.thrust - before.thrust) < 1.0


def test_da_mu_change_is_absorbed_by_its_integral():
    ctrl, pl = hover_state("da", 3.4)
    t = settle(ctrl, pl)
    before, t = next_thrust_tick(ctrl, pl, t)
    ctrl.set_gains(ctrl.gains.with_updates({"da.mu": 4.0}))  # -25 % feed-forward
    after, _ = next_thrust_tick(ctrl, pl, t)
    assert abs(after.thrust - before.thrust) < 1.0


@pytest.mark.parametrize(
    "start, to",
    [
        ("tmdc", "da"),
        ("tmdc", "mi"),
        ("tmdc", "tmaf-gt"),
        ("da", "tmdc"),
        ("mi", "tmdc"),
        ("tmaf-gt", "mi"),
        ("px4-hte", "mi"),
        ("mi", "px4-hte"),
        ("tmaf-gt", "px4-hte"),
        ("px4-hte", "da"),
    ],
)
def test_a_preset_switch_mid_hover_moves_thrust_and_tilt_by_little(start, to):
    # MI's nominal mass is wrong by 0.3 kg here: the switch must still not jump
    ctrl, pl = hover_state(start, 3.7, accel_noise=0.08)
    t = settle(ctrl, pl)
    before, t = next_thrust_tick(ctrl, pl, t)
    ctrl.set_preset(to)
    after, t = next_thrust_tick(ctrl, pl, t)
    assert abs(after.thrust - before.thrust) < 1.0, (before.thrust, after.thrust)
    assert abs(after.pitch - before.pitch) < 0.01 and abs(after.roll - before.roll) < 0.01
    # and it keeps hovering under the new law
    ts, zs, *_ = fly(ctrl, pl, Setpoint.hover(), 3.0, t0=t + 0.001)
    assert np.abs(zs - 0.5).max() < 0.05


def test_a_profile_load_is_a_gain_change():
    ctrl, pl = hover_state("tmdc", 3.4)
    t = settle(ctrl, pl)
    before, t = next_thrust_tick(ctrl, pl, t)
    ctrl.set_gains(Gains.from_nested({"pid_v": {"kp_z": 2.5}, "tmaf": {"alpha_z": 0.9}}))
    after, _ = next_thrust_tick(ctrl, pl, t)
    assert abs(after.thrust - before.thrust) < 1.0

"""The Gains tab's logic: the filter, the paper's tuning order, units as one token, and the
per-block multiplier -- one change, so one Undo takes all of it back."""

from __future__ import annotations

import pytest

from tmdc_console.core import Gains, specs
from tmdc_console.live.session import Session
from tmdc_console.ui.gains_tab import block_order, gain_label, matches, scale_block, scaled_keys, unit_label


def test_blocks_come_in_the_papers_tuning_order_and_the_filter_finds_words():
    assert block_order()[:4] == ["tmaf", "pid_v", "pid_p", "yaw"] and set(block_order()) == {s.block for s in specs()}
    found = {s.key for s in specs() if s.kind == "gain" and matches(s, "jerk error")}
    assert found == {"tmaf.beta_x", "tmaf.beta_y", "tmaf.beta_z"}
    assert {s.key for s in specs() if matches(s, "alpha_z")} == {"tmaf.alpha_z"}
    assert "pid_v.kp_z" in {s.key for s in specs() if matches(s, "1/s velocity")}  # unit and description words


def test_a_unit_is_one_token_in_its_label():
    assert unit_label("%/(m/s^2)/tick") == "%\u2215(m\u2215s\u00b2)\u2215tick"
    label = gain_label(next(s for s in specs() if s.key == "tmaf.alpha_z"))
    assert "/" not in label.split(" ", 1)[1] and label.startswith("alpha_z (")  # viser breaks lines after '/'


def test_the_block_multiplier_scales_one_axis_group_and_undoes_in_one_step():
    g = Gains()
    assert scaled_keys("pid_v", "z") == ["pid_v.kp_z", "pid_v.ki_z", "pid_v.kd_z"]
    assert set(scaled_keys("pid_v", "x and y")) == {f"pid_v.k{t}_{a}" for t in "pid" for a in "xy"}
    assert set(scaled_keys("tmaf", "z")) == {"tmaf.alpha_z", "tmaf.beta_z"}
    assert scaled_keys("yaw", "all axes") == ["yaw.kp", "yaw.ki", "yaw.kd"]
    new = scale_block(g, "pid_v", "z", 1.2)
    assert new.diff(g) == {"pid_v.kp_z": (1.5, 1.8), "pid_v.ki_z": (0.25, 0.3), "pid_v.kd_z": (0.2, 0.24)}
    with pytest.raises(ValueError, match="positive"):
        scale_block(g, "pid_v", "z", 0.0)
    with pytest.raises(ValueError, match="no z loop gains"):
        scale_block(g, "yaw", "z", 1.1)
    s = Session(record=False)
    try:
        s.book.set_gains(g.with_updates({"tmaf.alpha_z": 0.7}))
        s.book.set_gains(scale_block(s.gains, "pid_v", "z", 1.2), note="pid_v x1.2 (z)")
        assert s.gains.get("pid_v.kd_z") == 0.24 and s.timeline.last().kind == "gains"
        assert s.book.undo()  # one step: all three back, the earlier edit kept
        assert s.gains.diff() == {"tmaf.alpha_z": (0.6, 0.7)}
    finally:
        s.stop()


def test_the_px4_block_shows_px4_parameter_names_and_a_filter_finds_them():
    px4 = [s for s in specs() if s.block == "px4"]
    labels = [gain_label(s).split(" ", 1)[0] for s in px4]
    assert labels == [
        "HTE_HT_NOISE",
        "HTE_ACC_GATE",
        "HTE_HT_ERR_INIT",
        "HTE_THR_RANGE",
        "HTE_VXY_THR",
        "HTE_VZ_THR",
        "MPC_THR_HOVER",
        "MPC_Z_P",
        "MPC_Z_VEL_P_ACC",
        "MPC_Z_VEL_I_ACC",
        "MPC_Z_VEL_D_ACC",
    ]
    assert all(s.key == f"px4.{s.label.lower()}" for s in px4)  # the dotted key is PX4's name, lower-cased
    assert {s.key for s in specs() if matches(s, "MPC_Z_VEL_I_ACC")} == {"px4.mpc_z_vel_i_acc"}
    assert {s.key for s in specs() if matches(s, "hover thrust estimator")} >= {"px4.hte_ht_noise"}  # the block title
    assert gain_label(next(s for s in specs() if s.key == "pid_v.kp_z")).startswith("kp_z (")  # others keep their names

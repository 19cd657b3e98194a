"""The px4-hte preset: PX4's hover thrust estimator against hand-computed numbers, then in closed
loop on the vertical point mass (whose mass the controller is never told).

Numbers printed here are the ones quoted in docs/px4-hte.md (run with ``pytest -s``).
"""

import numpy as np
import pytest

from tmdc_console.core import Gains, Setpoint, make_controller
from tmdc_console.core.hover_thrust import HoverThrustEkf, HteLaw, hover_range

from .pointmass import G, VerticalPointMass, fly

THRUST_MAX = 64.0  # N, the default vehicle's


def hover_pct(mass):
    return 100 * mass * G / THRUST_MAX


# ---- the EKF, step by step ---------------------------------------------------------------------
def test_one_fusion_matches_the_hand_computed_px4_update():
    ekf = HoverThrustEkf()
    ekf.reset(Gains())  # h = MPC_THR_HOVER 0.5, P = HTE_HT_ERR_INIT^2 = 0.01, R = 5
    ekf.predict(0.02)  # P += 0.0036^2 * 0.02^2
    assert ekf.state_var == pytest.approx(0.01 + 5.184e-9, rel=1e-12)
    ekf.fuse_acc_z(0.5, 0.55)
    # by hand: H = -9.81 * 0.55 / 0.25 = -21.582; S = H^2 P + R = 9.65783; innov = 0.5 - 0.981
    # = -0.481; K = P H / S = -0.0223468; h = 0.5 + K innov = 0.510749; P = (1 - K H) P = 0.0051771
    assert ekf.innov == pytest.approx(-0.481, abs=1e-12)
    assert ekf.innov_var == pytest.approx(9.657830, abs=1e-5)
    assert ekf.hover_thr == pytest.approx(0.510749, abs=1e-6)
    assert ekf.state_var == pytest.approx(0.0051771, abs=1e-7)
    # R: residual after the update -0.253898, its 1 s low-pass -0.0049785, R = (1 - b) 5 + b
    # ((res - lpf)^2 + H^2 P) with b = 0.02 / 2.02 -> 4.974984
    assert ekf.residual_lpf == pytest.approx(-0.0049785, abs=1e-7)
    assert ekf.acc_var == pytest.approx(4.974984, abs=1e-6)


def test_a_gated_measurement_moves_nothing_until_a_large_offset_persists_then_the_variance_is_bumped():
    ekf = HoverThrustEkf()
    ekf.reset(Gains())
    for _ in range(400):  # settle on a clean hover at h = 0.5
        ekf.predict(0.02)
        ekf.fuse_acc_z(0.0, 0.5)
    h, p = ekf.hover_thr, ekf.state_var
    ekf.predict(0.02)
    p_pred = ekf.state_var
    ekf.fuse_acc_z(-8.0, 0.5)  # an 8 m/s^2 outlier: far outside 3 sigma
    assert ekf.innov_test_ratio > 1.0
    assert ekf.hover_thr == h and ekf.state_var == p_pred  # rejected; no bump on one outlier
    assert p_pred > p
    bumped = False
    for _ in range(100):  # the same offset for 2 s: the signed test ratio's low-pass passes 0.2
        before = ekf.state_var
        ekf.predict(0.02)
        grown = ekf.state_var
        ekf.fuse_acc_z(-8.0, 0.5)
        if ekf.innov_test_ratio >= 1.0 and ekf.state_var > grown:
            assert ekf.state_var == pytest.approx(grown + 1e3 * 0.0036**2 * 0.02**2, rel=1e-9)
            assert abs(ekf.signed_innov_test_ratio_lpf) > 0.2
            bumped = True
        assert ekf.state_var >= before or ekf.innov_test_ratio < 1.0
    assert bumped


def test_the_estimate_stays_inside_mpc_thr_hover_plus_minus_hte_thr_range():
    g = Gains()
    assert hover_range(g) == pytest.approx((0.3, 0.7))
    ekf = HoverThrustEkf()
    ekf.reset(g)
    for _ in range(20000):  # 400 s of a vehicle that would need 0.9 to hover
        ekf.predict(0.02)
        ekf.fuse_acc_z(G * 0.6 / 0.9 - G, 0.6)
    assert ekf.hover_thr == pytest.approx(0.7)
    narrow = Gains.from_flat({"px4.hte_thr_range": 0.05})
    assert hover_range(narrow) == pytest.approx((0.45, 0.55))


def test_the_estimate_becomes_valid_only_after_2s_of_low_variance_and_is_handed_over_then():
    g = Gains()
    law = HteLaw(1, g)
    handed, low_var = [], None
    for k in range(400):  # 5 s at 80 Hz, a vehicle hovering at 0.55 commanded 0.55
        handed.append(law.observe(0.0, 0.55, (0.0, 0.0, 0.0), 0.0125, g, in_air=True))
        if low_var is None and law.ekf.state_var < 0.001:
            low_var = k
            assert not law.valid and law.hover_thrust == 0.5  # not handed over while not valid
    assert law.valid
    first = next(i for i, s in enumerate(handed) if s != 0.0)
    assert first - low_var == pytest.approx(2.0 / 0.0125, abs=1)  # PX4's 2 s hysteresis
    assert law.hover_thrust == law.ekf.hover_thr
    assert law.observe(0.0, 0.55, (0.0, 0.0, 0.0), 0.0125, g, in_air=False) == 0.0
    assert not law.valid  # on the ground: invalid at once


# ---- closed loop on the vertical point mass ----------------------------------------------------
def takeoff_and_hover(preset, mass, duration=30.0, seed=0, gains=None):
    ctrl = make_controller(preset, gains)
    pl = VerticalPointMass(mass=mass, accel_noise=0.08, rng=np.random.default_rng(seed))
    state = {"hover": False}

    def sp(t):
        state["hover"] = state["hover"] or pl.z >= 0.5
        return Setpoint.hover() if state["hover"] else Setpoint.vertical_velocity(0.2)

    ts, zs, th, gm = fly(ctrl, pl, sp, duration)
    return ctrl, pl, ts, zs, th, gm


def test_px4_hte_takes_off_hovers_and_learns_the_hover_thrust():
    ctrl, pl, ts, zs, th, gm = takeoff_and_hover("px4-hte", 3.4)
    print(f"\npx4-hte take-off: h = {gm[-1]:.2f} % (true {hover_pct(3.4):.2f} %), z {zs[-1]:.3f} m")
    assert ctrl.thrust_law.valid
    assert abs(zs[-1] - 0.5) < 0.02
    assert gm[-1] == pytest.approx(hover_pct(3.4), abs=1.0)  # learned: MPC_THR_HOVER was 50 %


def grasp(preset, m1, hold=60.0, m0=3.4, gains=None):
    ctrl, pl, ts, zs, th, gm = takeoff_and_hover(preset, m0, gains=gains)
    t0 = ts[-1] + 0.001
    ts, zs, th, gm = fly(ctrl, pl, Setpoint.hover(), hold, t0=t0, events=[(t0 + 1.0, lambda p: setattr(p, "mass", m1))])
    after = ts > t0 + 1.0
    err = zs - 0.5
    outside = np.flatnonzero(after & (np.abs(err) > 0.02))
    return {
        "peak": float(np.abs(err[after]).max()),
        "recovery_s": float(ts[outside[-1]] - t0 - 1.0) if outside.size else 0.0,
        "final": float(abs(err[-1])),
        "h": gm,
        "t": ts - t0 - 1.0,
        "ctrl": ctrl,
    }


def test_after_a_07kg_grasp_px4_hte_recovers_and_h_converges_to_the_new_hover_thrust():
    hte, tm = grasp("px4-hte", 4.1), grasp("tmdc", 4.1)
    target = hover_pct(4.1)
    h = hte["h"]
    tau = float(hte["t"][np.argmax(h >= h[0] + 0.632 * (target - h[0]))])
    print(
        f"\n0.7 kg grasp, point mass: px4-hte peak {hte['peak'] * 100:.1f} cm, within 2 cm after {hte['recovery_s']:.1f} s, "
        f"h {h[0]:.1f} -> {h[-1]:.2f} % (true {target:.2f} %, 63 % of the way after {tau:.1f} s); "
        f"tmdc peak {tm['peak'] * 100:.1f} cm, within 2 cm after {tm['recovery_s']:.1f} s"
    )
    assert hte["final"] < 0.02 and hte["recovery_s"] < 15.0
    assert hte["peak"] < 0.40  # bounded: PX4's soft default z loops sag, they do not fall
    assert h[-1] == pytest.approx(target, rel=0.03)
    assert 30.0 <= h.min() and h.max() <= 70.0  # MPC_THR_HOVER +- HTE_THR_RANGE
    assert tau > 3.0  # the estimator's seconds against TMAF's per-tick microsteps
    assert tm["peak"] < hte["peak"]


def test_a_payload_beyond_the_range_clamps_h_and_the_integrator_holds_the_rest():
    # HTE_THR_RANGE 0.01: h may not leave [49, 51] %, and the 0.7 kg grasp needs 62.8 %: the
    # vertical velocity integrator holds g (62.8 / 51 - 1) = 2.3 m/s^2, past the console's
    # 2 m/s^2 clamp of the other axes -- PX4 clamps it at g
    r = grasp("px4-hte", 4.1, hold=40.0, gains={"px4.hte_thr_range": 0.01})
    i_z = r["ctrl"].pid_v.integral[2]
    print(
        f"\n0.7 kg grasp, HTE_THR_RANGE 0.01: h ends at {r['h'][-1]:.2f} % (clamped), integrator {i_z:.2f} m/s^2, z error {r['final'] * 100:.2f} cm"
    )
    assert r["h"].max() == pytest.approx(51.0, abs=1e-9)
    assert i_z == pytest.approx(G * (hover_pct(4.1) / 51.0 - 1.0), rel=0.05)
    assert r["final"] < 0.02


def test_a_vehicle_heavier_than_mpc_thr_hover_takes_off_on_the_vertical_integrator():
    ctrl, pl, ts, zs, th, gm = takeoff_and_hover("px4-hte", 4.1, duration=40.0)  # hovers at 62.8 %, not 50 %
    lift = ts[np.argmax(zs > 0.005)]
    print(f"\npx4-hte, 4.1 kg from the ground: lift-off after {lift:.2f} s, h {gm[-1]:.2f} % (true {hover_pct(4.1):.2f} %)")
    assert lift < 8.0
    assert abs(zs[-1] - 0.5) < 0.02
    assert gm[-1] == pytest.approx(hover_pct(4.1), abs=1.0)


def test_a_15N_push_is_gated_and_does_not_move_h():
    ctrl, pl, ts, zs, th, gm = takeoff_and_hover("px4-hte", 3.4)
    h0 = gm[-1]
    t0 = ts[-1] + 0.001
    push = [(t0 + 1.0, lambda p: setattr(p, "external", -15.0)), (t0 + 1.3, lambda p: setattr(p, "external", 0.0))]
    ts, zs, th, gm = fly(ctrl, pl, Setpoint.hover(), 10.0, t0=t0, events=push)
    print(f"\n15 N push for 0.3 s: h moved at most {np.abs(gm - h0).max():.3f} %, z peak {np.abs(zs - 0.5).max() * 100:.1f} cm")
    assert np.abs(gm - h0).max() < 0.15  # a 10-sigma gate would fuse it and move h 0.3 %
    assert abs(zs[-1] - 0.5) < 0.02


@pytest.mark.parametrize("first, second", [("tmdc", "px4-hte"), ("px4-hte", "tmdc")])
def test_switching_between_tmdc_and_px4_hte_in_flight_is_bumpless(first, second):
    ctrl, pl, ts, zs, th, gm = takeoff_and_hover(first, 3.4)
    t0 = ts[-1] + 0.001
    before = th[-1]
    ctrl.set_preset(second)
    ts, zs, th, gm = fly(ctrl, pl, Setpoint.hover(), 8.0, t0=t0)
    jump = float(np.abs(np.diff(np.r_[before, th[:200]])).max())
    print(f"\n{first} -> {second}: largest thrust change in 0.2 s {jump:.3f} %, z within {np.abs(zs - 0.5).max() * 100:.2f} cm")
    assert jump < 0.5
    assert np.abs(zs - 0.5).max() < 0.02
    assert abs(gm[0] - gm[-1]) < 1.5  # the estimate carries on from the thrust in force

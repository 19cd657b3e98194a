"""Closed loop on a vertical point mass whose mass the controller is never told.

Numbers printed here are the ones quoted in ``docs/controller.md`` (run with ``pytest -s``).
"""

import numpy as np
import pytest

from tmdc_console.core import Setpoint, make_controller

from .pointmass import G, VerticalPointMass, fly

THRUST_MAX = 64.0  # N, the default vehicle's


def hover_state(preset, mass, gains=None, **plant):
    """A controller and plant already hovering at 0.5 m (accumulators seeded bumplessly)."""
    ctrl = make_controller(preset, gains)
    pl = VerticalPointMass(mass=mass, z=0.5, **plant)
    pl.force = mass * G
    hover_pct = 100 * mass * G / THRUST_MAX
    ctrl.update(pl.estimate(0.0), Setpoint.hover())
    ctrl._absorb_q(ctrl.thrust_law.seed(np.array([0, 0, hover_pct]), ctrl._world_q(), ctrl.gains))  # noqa: SLF001 - seeds the controller as its own start-up does
    ctrl.thrust = hover_pct
    return ctrl, pl


def grasp_response(preset, m0, m1, duration=12.0, gains=None, **plant):
    ctrl, pl = hover_state(preset, m0, gains, **plant)
    ts, zs, th, _ = fly(ctrl, pl, Setpoint.hover(), duration, t0=0.001, events=[(2.0, lambda p: setattr(p, "mass", m1))])
    err = zs - 0.5
    after = ts > 2.0
    outside = np.flatnonzero(after & (np.abs(err) > 0.02))
    recovery = (ts[outside[-1]] - 2.0) if outside.size else 0.0
    return {
        "peak": float(np.abs(err[after]).max()),
        "final": float(abs(err[-1])),
        "recovery_s": float(recovery),
        "thrust": float(th[-1]),
    }


def takeoff(preset, mass, gains=None, **plant):
    """The paper's take-off: x, y position mode, v_z* = 0.2 m/s, from the ground, then hover."""
    ctrl = make_controller(preset, gains)
    pl = VerticalPointMass(mass=mass, **plant)
    state = {"hover": False}

    def sp(t):
        state["hover"] = state["hover"] or pl.z >= 0.5
        return Setpoint.hover() if state["hover"] else Setpoint.vertical_velocity(0.2)

    ts, zs, th, gm = fly(ctrl, pl, sp, 15.0)
    return ts, zs, th, gm


def test_tmaf_takes_off_from_gamma0_zero_and_hovers():
    ts, zs, th, gm = takeoff("tmdc", 3.4)
    lift = ts[np.argmax(zs > 0.005)]
    reach = ts[np.argmax(zs >= 0.5)]
    hover = ts > reach + 2.0
    rmse = float(np.sqrt(np.mean((zs[hover] - 0.5) ** 2)))
    print(
        f"\ntake-off from Gamma_0 = 0: lift-off after {lift:.2f} s, 0.5 m at {reach:.2f} s, hover z RMSE {rmse * 100:.1f} cm, hover thrust {th[-1]:.1f} %"
    )
    # spool-up: alpha * Kp_v * v_z* = 0.6 * 1.5 * 0.2 = 0.18 %/tick = 14.4 %/s to ~52 % hover
    assert 2.5 < lift < 5.0
    assert rmse < 0.04
    assert abs(zs[-1] - 0.5) < 0.02
    assert th[-1] == pytest.approx(100 * 3.4 * G / THRUST_MAX, abs=0.5)  # found without the mass


def test_gamma0_near_hover_shortens_take_off():
    ts, zs, *_ = takeoff("tmdc", 3.4, {"tmaf.gamma0": 45.0})
    assert ts[np.argmax(zs > 0.005)] < 1.0


@pytest.mark.parametrize(
    "m0, m1, label",
    [(3.4, 4.1, "0.7 kg grasp on 3.4 kg (+21 %)"), (2.5, 4.1, "bare 2.5 kg to 4.1 kg (+64 %)")],
)
def test_tmaf_recovers_from_a_grasp_to_within_2cm(m0, m1, label):
    r = grasp_response("tmdc", m0, m1, duration=14.0)
    print(
        f"\nTMDC {label}: peak {r['peak'] * 100:.1f} cm, back within 2 cm after {r['recovery_s']:.2f} s, final {r['final'] * 1000:.1f} mm, thrust {r['thrust']:.1f} %"
    )
    assert r["final"] < 0.02
    assert r["recovery_s"] < 10.0
    assert r["thrust"] == pytest.approx(100 * m1 * G / THRUST_MAX, abs=0.5)


def test_mi_with_its_nominal_mass_shows_the_offset_tmaf_removes():
    mi = grasp_response("mi", 3.4, 3.74, duration=8.0)  # +10 %: MI survives but sags
    tm = grasp_response("tmdc", 3.4, 3.74, duration=8.0)
    print(f"\n+10 % mass, 6 s after: MI offset {mi['final'] * 100:.1f} cm vs TMDC {tm['final'] * 100:.2f} cm")
    assert mi["final"] > 0.10  # still sagging: only the slow PID integrators fight it
    assert tm["final"] < 0.02


def test_da_at_80hz_recovers_and_we_record_how_fast():
    r = grasp_response("da", 3.4, 4.1, duration=12.0)
    print(f"\nDA (lambda = 120) +21 % at 80 Hz: peak {r['peak'] * 100:.1f} cm, within 2 cm after {r['recovery_s']:.2f} s")
    assert r["final"] < 0.02 and r["recovery_s"] < 10.0


def test_on_the_ground_nothing_integrates_sensor_bias():
    # idle on the ground for 10 s with a biased accelerometer and a "stay" set point
    ctrl = make_controller("tmdc")
    pl = VerticalPointMass(mass=3.4, accel_bias=0.05)
    ts, zs, th, _ = fly(ctrl, pl, Setpoint.vertical_velocity(0.0), 10.0)
    assert th.max() == 0.0 and zs.max() == 0.0
    assert ctrl.pid_v.integral == [0.0, 0.0, 0.0] and ctrl.thrust_law.gamma[2] == 0.0
    # and the same controller still takes off normally afterwards
    ts, zs, *_ = fly(ctrl, pl, Setpoint.vertical_velocity(0.2), 8.0, t0=10.0)
    assert zs[-1] > 0.3


def test_tmaf_bandwidth_scales_with_its_rate_unless_compensated():
    slow = grasp_response("tmdc", 3.4, 4.1, gains={"rates.thrust_hz": 40})
    fast = grasp_response("tmdc", 3.4, 4.1)
    comp = grasp_response("tmdc", 3.4, 4.1, gains={"rates.thrust_hz": 40, "options.tmaf_rate_compensation": True})
    print(
        f"\ngrasp peak: TMAF 80 Hz {fast['peak'] * 100:.1f} cm, 40 Hz {slow['peak'] * 100:.1f} cm, 40 Hz compensated {comp['peak'] * 100:.1f} cm"
    )
    assert slow["peak"] > 1.3 * fast["peak"]  # half the rate: half the microsteps per second
    assert comp["peak"] < 1.15 * fast["peak"]

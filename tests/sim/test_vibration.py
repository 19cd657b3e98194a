"""Rotor vibration on the accelerometer: the 80 Hz IMU aliases each rotor's imbalance to a slow
wobble that the controller sees, and TMDC still hovers and rides out the 15 N push through it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tmdc_console.bench.experiments import scenario_variant
from tmdc_console.estimation.vibration import RotorVibration
from tmdc_console.flights.case import Case, crashed, metric_value, run_case
from tmdc_console.loop.runner import SimRun
from tmdc_console.scenarios import scenario_from_mapping
from tmdc_console.scenarios.model import ScenarioError
from tmdc_console.vehicle import load_vehicle


def test_the_imu_sees_one_rotor_as_its_alias_at_the_size_its_averaging_leaves():
    """65 Hz sampled at 80 Hz by a window mean: a 15 Hz wobble, attenuated by the window's sinc."""
    vib = RotorVibration(3.0, 65.0, 8.0, (1, -1, 1, -1), np.random.default_rng(0))
    x = np.array([vib.window_mean([8.0, 0.0, 0.0, 0.0], 1 / 80)[0] for _ in range(8000)])
    w_s = 2 * math.pi * 65 / 80
    expected_rms = 3.0 * abs(2 * math.sin(w_s / 2) / w_s) / math.sqrt(2)
    assert x.std() == pytest.approx(expected_rms, rel=0.02)
    freqs = np.fft.rfftfreq(x.size, 1 / 80)
    assert freqs[np.abs(np.fft.rfft(x)).argmax()] == pytest.approx(15.0, abs=0.1)


def hover_run(vibration: float, seconds: float = 8.0) -> tuple[SimRun, np.ndarray]:
    """Closed-loop TMDC hover at 0.5 m; returns the run and the acceleration the controller saw
    (m/s^2, world, gravity removed) over the last ``seconds``."""
    sc = scenario_from_mapping(
        {
            "name": "vibration_hover",
            "phases": [{"takeoff": {"z": 0.5}}, {"hover": {"z": 0.5, "duration": 4.0 + seconds}}],
            "events": [{"at": 0, "sensor": {"vibration": vibration}}],
        },
        "<test>",
    )
    run = SimRun(sc, load_vehicle("paper_quad"), "tmdc", seed=0)
    seen = []
    while not run.finished:
        run.step()
        if run.plan.phases[-1].kind == "hover" and run.plant.time > run.plan.phases[-1].start + 4.0:
            seen.append(run.last_estimate.a.copy())
    return run, np.array(seen)


def test_a_hovering_vehicle_shakes_its_own_accelerometer_at_the_alias_of_its_rotor_speed():
    quiet_run, quiet = hover_run(0.0)
    shaken_run, shaken = hover_run(4.0)
    try:
        ax_quiet, ax_shaken = quiet[:, 0].std(), shaken[:, 0].std()
        print(f"\ncontroller's x acceleration in hover: {ax_quiet:.3f} m/s^2 RMS balanced, {ax_shaken:.3f} with 4 m/s^2 rotors")
        assert ax_shaken > 4 * ax_quiet
        # four rotors near hover speed (65 Hz at the mean thrust) alias to 80 - f, within a few Hz of 15
        freqs = np.fft.rfftfreq(shaken.shape[0], 1 / 80)
        peak = freqs[np.abs(np.fft.rfft(shaken[:, 0] - shaken[:, 0].mean())).argmax()]
        thrusts = shaken_run.plant.rotor_thrust
        rotor_hz = [shaken_run.plant.vibration.rotor_hz(f) for f in thrusts]
        print(f"  alias peak {peak:.1f} Hz; rotors at {', '.join(f'{h:.1f}' for h in rotor_hz)} Hz")
        assert min(80 - h for h in rotor_hz) - 1.0 <= peak <= max(80 - h for h in rotor_hz) + 1.0
        # and it is in the vehicle's flight: the truth moves far less than the accelerometer says
        assert shaken_run.metrics().phases[1]["rmse_z"] < 0.03
    finally:
        quiet_run.close()
        shaken_run.close()


def test_tmdc_rides_out_the_push_through_vibration_with_more_thrust_chatter():
    """The 15 N push with 0 and 4 m/s^2 of rotor vibration, paper gains, same seed."""
    rows = {
        vib: run_case(Case(scenario_variant("hover_push", f"+vib{vib:g}", [{"at": 0, "sensor": {"vibration": vib}}]), "tmdc", 0))
        for vib in (0.0, 4.0)
    }
    peak = {v: metric_value(r, "event:push:*:peak_z") for v, r in rows.items()}
    chatter = {v: metric_value(r, "run:chatter_thrust_pct") for v, r in rows.items()}
    rec = {v: metric_value(r, "event:push:*:recovery_z_s") for v, r in rows.items()}
    print(f"\npush peak {peak}, recovery {rec} s, thrust chatter {chatter} %")
    assert not any(crashed(r) for r in rows.values())
    assert peak[4.0] < 0.15 and rec[4.0] is not None
    assert chatter[4.0] > 3 * chatter[0.0]


def test_a_negative_vibration_is_refused_by_name():
    with pytest.raises(ScenarioError, match="vibration"):
        scenario_from_mapping(
            {"name": "bad", "phases": [{"hover": {"duration": 1}}], "events": [{"at": 0, "sensor": {"vibration": -1}}]},
            "bad.yaml",
        )


def test_tmafs_optional_input_filter_takes_out_part_of_the_wobble():
    """Not the paper's law, offered for shaky airframes: a 5 Hz low-pass on TMAF's accelerometer
    input cuts the thrust chatter that 8 m/s^2 of rotor vibration causes, and still holds the push."""
    vib = scenario_variant("hover_push", "+vib8", [{"at": 0, "sensor": {"vibration": 8.0}}])
    plain = run_case(Case(vib, "tmdc", 0))
    filtered = run_case(Case(vib, "tmdc", 0, overrides={"options.tmaf_accel_filter": True, "tmaf.accel_cutoff_hz": 5.0}))
    c_plain, c_filt = (metric_value(r, "run:chatter_thrust_pct") for r in (plain, filtered))
    peak = metric_value(filtered, "event:push:*:peak_z")
    print(f"\n8 m/s^2 vibration: thrust chatter {c_plain:.2f} % unfiltered, {c_filt:.2f} % through 5 Hz; push peak {peak:.3f} m")
    assert c_filt < 0.6 * c_plain
    assert not crashed(filtered) and peak < 0.15

"""`logs fit` measures a vehicle's rotor vibration from its hover accelerometer: flown with a known
imbalance and written as a mavros bag with rosbags, the fitted vehicle file gets it back."""

from __future__ import annotations

import pytest
import yaml

from tmdc_console.logio import fit_vehicle, load_log, write_vehicle
from tmdc_console.loop.headless import run_headless
from tmdc_console.vehicle import VEHICLE_DIR, load_vehicle

from . import realflight as RF

HOVER = {
    "name": "vib_hover",
    "vehicle": "paper_quad",
    "phases": [{"takeoff": {"z": 0.5}}, {"hover": {"z": 0.5, "duration": 10}}, {"land": {}}],
}


def flown_bag(tmp, vibration: float):
    data = yaml.safe_load((VEHICLE_DIR / "paper_quad.yaml").read_text())
    data["sensors"]["vibration"], data["name"] = vibration, f"shaky_{vibration:g}"
    vehicle = tmp / f"shaky_{vibration:g}.yaml"
    vehicle.write_text(yaml.safe_dump(data))
    scenario = tmp / "vib_hover.yaml"
    scenario.write_text(yaml.safe_dump(HOVER))
    run_headless(scenario, "tmdc", 3, tmp / f"run_{vibration:g}", vehicle=vehicle, plots=False)
    return RF.recording_to_mavros(tmp / f"run_{vibration:g}" / "recording", tmp / f"bag_{vibration:g}", 2.0)


@pytest.mark.parametrize("vibration", [0.0, 4.0])
def test_fit_recovers_the_rotor_vibration_a_flight_had(tmp_path, vibration):
    log = load_log(flown_bag(tmp_path, vibration))
    fit = fit_vehicle(log, load_vehicle("paper_quad"))
    print(
        f"\nflown with {vibration:g} m/s^2 per rotor: fitted {fit.vibration:.2f} m/s^2 ({fit.samples['vibration']} IMU samples)"
    )
    if vibration == 0:
        # the bag's own extra IMU noise and 37 Hz tone are all that is left: well under a balanced quad's 1 m/s^2
        assert fit.vibration < 0.8
    else:
        assert fit.vibration == pytest.approx(vibration, rel=0.15)
        fitted = load_vehicle(write_vehicle(fit, tmp_path / "fitted.yaml"))
        assert fitted.sensors.vibration == pytest.approx(fit.vibration, abs=1e-5)

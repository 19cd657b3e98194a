"""The land detector: it says "landed" only for a vehicle at rest on the ground -- never for one
holding itself up, however low its height estimate reads -- and lets go once it has clearly
left, also after a touch-down in a hover just above the ground."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tmdc_console.estimation import LandDetector
from tmdc_console.logio import load_log
from tmdc_console.loop.headless import run_headless

DT = 1 / 80
REAL = Path(__file__).resolve().parents[2] / "logs" / "fixtures" / "real-logs"


def feed(det: LandDetector, t0: float, zs, vz: float = 0.0) -> list[bool]:
    return [det.update(t0 + k * DT, float(z), vz) for k, z in enumerate(zs)]


def test_at_rest_with_estimator_noise_it_stays_landed():
    det = LandDetector()
    z = np.random.default_rng(0).normal(0.0, 0.01, 8000)  # 100 s of 1 cm noise on the ground
    assert all(feed(det, 0.0, z))


def test_take_off_and_touch_down():
    det = LandDetector()
    assert not feed(det, 0.0, np.linspace(0, 0.5, 40), vz=0.4)[-1]  # climbed through 8 cm
    out = feed(det, 1.0, np.full(40, 0.005))  # back on the ground, still
    assert out[int(0.3 / DT) - 2] is False and out[-1] is True  # after the 0.3 s dwell, not before


def test_a_touch_in_a_low_hover_does_not_latch_landed():
    """A hover at z* = 0.10 m that dips to 5 mm, then holds at 6 cm (integrators held while
    landed): 6 cm for 0.3 s is not resting on the ground, so the detector lets go."""
    det = LandDetector()
    feed(det, 0.0, np.linspace(0, 0.3, 30), vz=0.4)
    assert feed(det, 1.0, np.full(40, 0.005))[-1] is True  # the touch: at rest for 0.5 s
    out = feed(det, 2.0, np.full(40, 0.06))
    assert out[10] is True and out[-1] is False
    assert feed(det, 3.0, np.full(40, 0.03))[-1] is False  # and it is not "landed" again at 3 cm while flying


def test_low_and_still_on_its_flown_thrust_is_flying():
    """Hovering 0.5 m below the take-off point (it took off from a stand) on the thrust it flew
    on: low and still, but holding itself up -- never "landed" (that would idle the motors)."""
    det = LandDetector()
    det.command(60.0)
    feed(det, 0.0, np.linspace(0, 0.5, 40), vz=0.4)
    det.command(50.0)
    feed(det, 1.0, np.linspace(0.5, 1.0, 80), vz=0.4)  # the flown thrust follows the hover's
    out = []
    for k in range(8000):  # 100 s below the take-off point, thrust within 10 % of the hover's
        det.command(50.0 * (1 + 0.1 * np.sin(k / 40)))
        out.append(det.update(3.0 + k * DT, -0.5, 0.0))
    assert not any(out)


def test_touch_down_lands_once_the_thrust_winds_down():
    det = LandDetector()
    det.command(50.0)
    feed(det, 0.0, np.linspace(0, 0.5, 40), vz=0.4)
    feed(det, 0.5, np.linspace(0.5, 0.0, 400), vz=-0.1)  # 5 s descent at 0.1 m/s on 50 %
    out = []
    for k, thrust in enumerate(np.linspace(50.0, 20.0, 160)):  # on the ground, winding down over 2 s
        det.command(float(thrust))
        out.append(det.update(5.5 + k * DT, 0.0, 0.0))
    below = int(np.argmax(np.linspace(50.0, 20.0, 160) < 0.85 * 50.0))
    assert not any(out[: below + int(0.3 / DT) - 2]) and out[-1]


@pytest.mark.parametrize("drift", [0.0, 0.5, 0.9, 1.2, 2.0])
def test_a_real_flight_with_a_drifting_height_is_never_landed_in_the_air(drift):
    """A PX4 flight (hover at 0.84 m, landing at 60.4 s by PX4's own detector), its height
    estimate drifting down by ``drift`` m over the flight, as a barometer does: fed what the
    flight's estimate and thrust were, the detector never says "landed" in the air, and says it
    on the ground. Height alone would have cut the motors in the 0.84 m hover (checked)."""
    log = load_log(REAL / "yuneec_parameterchange.ulg")
    pose = log["pose"]
    t, z, vz = pose.t, pose["p"][:, 2] - pose["p"][0, 2], pose["v"][:, 2]
    thrust = np.interp(t, log["thrust"].t, log["thrust"]["thrust"])
    up, down = 18.0, 60.4  # PX4's land detector (the fixtures' README)
    z = z - drift * np.clip((t - up) / (down - up), 0.0, 1.0)

    def landed(weigh_thrust: bool) -> np.ndarray:
        det, out = LandDetector(), np.zeros(len(t), dtype=bool)
        for k in range(len(t)):
            out[k] = det.update(float(t[k]), float(z[k]), float(vz[k]))
            if weigh_thrust:
                det.command(float(thrust[k]))
        return out

    out = landed(True)
    aloft = (t > up + 0.5) & (t < down - 0.2)
    assert not out[aloft].any(), t[aloft][out[aloft]][:3]
    assert out[-1]  # and on the ground at the end of the log
    if drift >= 0.9:  # the hazard is real in this input: the height rule alone lands it aloft
        assert landed(False)[aloft].any()


@pytest.mark.parametrize("controller, seed", [("tmdc", 2), ("tmdc", 4), ("da", 4)])
def test_the_ground_effect_hover_flies_to_its_landing(controller, seed):
    """The hover at z* = 0.10 m, one rotor diameter over the floor: the flights that once
    latched "landed" there and then dropped from 6 cm now hold the hover and land."""
    m = run_headless("hover_ground_effect", controller, seed=seed).metrics
    low = m.phases[2]
    print(f"\nground effect {controller} seed {seed}: z RMSE at 0.10 m {low['rmse_z'] * 100:.1f} cm")
    assert m.crash is None
    assert [p["phase"] for p in m.phases][-1] == "land"
    assert low["rmse_z"] < 0.05

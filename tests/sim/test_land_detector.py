"""The land detector: it says "landed" only for a vehicle at rest on the ground, and lets go
once it has clearly left -- also after a touch-down in a hover just above the ground."""

from __future__ import annotations

import numpy as np
import pytest

from tmdc_console.estimation import LandDetector
from tmdc_console.loop.headless import run_headless

DT = 1 / 80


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

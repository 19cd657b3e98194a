"""Pin the units: TMAF adds alpha e_a + beta de_a/dt once per tick, in % of max thrust."""

import math

import numpy as np
import pytest

from tmdc_console.core import Gains
from tmdc_console.core.tmaf import TmafLaw


def test_microsteps_match_a_hand_computation_with_the_papers_gains():
    g = Gains()  # alpha = 0.6 %/(m/s^2)/tick, beta = 0.02 %/(m/s^3)/tick, 80 Hz
    law = TmafLaw(1, g)
    dt = 1 / 80
    q = np.array([0.0, 0.0, 1.0])  # a*_z = 1 m/s^2
    a_z = [0.0, 0.2, 0.5]  # measured, gravity removed
    steps = []
    for a in a_z:
        before = law.gamma[2]
        law.tick(q, np.array([0.0, 0.0, a]), dt, g, fz_max=100.0, spool=False)
        steps.append(law.gamma[2] - before)
    w0, w1 = 1.0, math.cos(math.radians(20))
    jerk2 = -(0.2 - 0.0) / dt  # -da/dt = -16 m/s^3 (derivative on the measurement)
    jerk3 = (w0 * -(0.5 - 0.2) / dt + w1 * jerk2) / (w0 + w1)  # cosine-weighted over 2 samples
    expected = [0.6 * 1.0, 0.6 * 0.8 + 0.02 * jerk2, 0.6 * 0.5 + 0.02 * jerk3]
    assert steps == pytest.approx(expected, abs=1e-12)
    assert expected == pytest.approx([0.6, 0.16, -0.1024873], abs=1e-6)
    assert law.gamma[2] == pytest.approx(sum(expected))  # Gamma_0 = 0 plus the microsteps


def test_the_accumulator_stops_at_the_thrust_range():
    g = Gains()
    law = TmafLaw(1, g)
    for _ in range(1000):
        law.tick(np.array([0, 0, 5.0]), np.zeros(3), 1 / 80, g, fz_max=90.0, spool=False)
    assert law.gamma[2] == 90.0
    law.tick(np.array([0, 0, -5.0]), np.zeros(3), 1 / 80, g, fz_max=90.0, spool=False)
    assert law.gamma[2] < 90.0  # unwinds on the very next tick: nothing stored past the limit


def test_rate_compensation_makes_the_microstep_per_second_rate_independent():
    g = Gains().with_updates({"options.tmaf_rate_compensation": True})
    per_second = []
    for hz in (40.0, 80.0, 160.0):
        law = TmafLaw(1, g)
        for _ in range(int(hz)):
            law.tick(np.array([0, 0, 0.5]), np.zeros(3), 1 / hz, g, fz_max=100.0, spool=False)
        per_second.append(law.gamma[2])
    assert per_second == pytest.approx([24.0] * 3, rel=1e-6)  # 0.6 * 0.5 * 80 per second
    plain = Gains()
    law = TmafLaw(1, plain)
    for _ in range(40):
        law.tick(np.array([0, 0, 0.5]), np.zeros(3), 1 / 40, plain, fz_max=100.0, spool=False)
    assert law.gamma[2] == pytest.approx(12.0)  # the paper's law: half the rate, half the gain

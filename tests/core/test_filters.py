"""The cosine-weighted derivative filter and the low-pass DA uses."""

import math

import numpy as np
import pytest

from tmdc_console.core.filters import BackwardDerivative, CosineAverage, LowPass, cosine_weights


def test_paper_weights_are_cosines_of_20_degree_steps():
    w = cosine_weights(4, 80.0)
    raw = np.cos(np.radians([0, 20, 40, 60]))
    assert w == pytest.approx(raw / raw.sum())
    assert w[0] > w[1] > w[2] > w[3]  # the newest sample weighs most
    assert w.sum() == pytest.approx(1.0)


def test_zero_spread_is_a_plain_average():
    assert cosine_weights(4, 0.0) == pytest.approx([0.25] * 4)


def test_average_passes_a_constant_from_the_first_sample():
    f = CosineAverage(1)
    assert [float(f(np.array([2.0]))[0]) for _ in range(6)] == pytest.approx([2.0] * 6)


def test_derivative_of_a_ramp_is_its_slope_and_lags_a_step_by_the_weights():
    d = BackwardDerivative(1)
    dt = 0.0125
    outs = [float(d(np.array([3.0 * k * dt]), dt)[0]) for k in range(10)]
    assert outs[0] == 0.0  # no previous sample yet
    assert outs[-1] == pytest.approx(3.0)
    # a unit step in the rate: the filtered rate climbs through the cumulative weights
    d = BackwardDerivative(1)
    x, outs = 0.0, []
    for k in range(8):
        x += (0.0 if k < 3 else 1.0) * dt
        outs.append(float(d(np.array([x]), dt)[0]))
    w = cosine_weights()
    # samples 1, 2 enter the window at rate 0; sample 3 is the first at rate 1
    assert outs[3] == pytest.approx(w[0] / w[:3].sum())
    assert outs[4] == pytest.approx(w[0] + w[1])
    assert outs[6] == pytest.approx(1.0)


def test_filter_cuts_white_noise_on_the_derivative():
    rng = np.random.default_rng(3)
    x = rng.normal(0.0, 1.0, 20000)
    raw = np.diff(x)
    d = BackwardDerivative(1)
    filt = np.array([float(d(np.array([v]), 1.0)[0]) for v in x])[5:]
    # for white input the variance ratio is sum of w_i w_j over the difference's correlation
    assert np.var(filt) < 0.45 * np.var(raw)


def test_lowpass_cutoff_attenuates_by_3db():
    f_c, fs = 5.0, 1000.0
    lp = LowPass(1, f_c)
    t = np.arange(0, 4.0, 1 / fs)
    y = np.array([float(lp(np.array([math.sin(2 * math.pi * f_c * ti)]), 1 / fs)[0]) for ti in t])
    amp = np.abs(y[len(y) // 2 :]).max()
    assert amp == pytest.approx(1 / math.sqrt(2), rel=0.05)


def test_every_window_the_gains_allow_fits_the_filter_and_passes_a_constant():
    from tmdc_console.core.filters import MAX_WINDOW
    from tmdc_console.core.gains import spec

    assert spec("filter.window").max == MAX_WINDOW  # the filter's fixed capacity is the gain's range
    for window in range(1, MAX_WINDOW + 1):
        f = CosineAverage(3, window)
        outs = [f((1.5, -2.0, 0.25)) for _ in range(window + 2)]
        assert all(o == pytest.approx([1.5, -2.0, 0.25]) for o in outs)
    with pytest.raises(ValueError, match="window"):
        CosineAverage(3, MAX_WINDOW + 1)

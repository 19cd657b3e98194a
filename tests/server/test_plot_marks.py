"""Event markers on the live plots: each event is one vertical line across the chart, in its
class's series, and the data series read exactly as without markers -- over random windows,
sample rates, gaps (NaN) and event times, including events on a sample and several at once."""

from __future__ import annotations

import numpy as np
import pytest

from tmdc_console.ui.plots import MARKS, PLOTS, mark_class, with_marks, y_range

KINDS = ["push", "grasp", "gains", "kill", "release", "error", "setpoint", "fan", "crash"]


@pytest.mark.parametrize("seed", range(25))
def test_every_event_is_one_vertical_line_and_the_data_is_untouched(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 400))
    x = np.sort(rng.uniform(-5, 60, n)) if seed % 3 else np.linspace(0, 20, n)  # irregular and regular rates
    ys = [rng.normal(size=n), np.where(rng.uniform(size=n) < 0.2, np.nan, rng.normal(size=n))]
    times = list(rng.uniform(x[0], x[-1], int(rng.integers(0, 6))))
    if seed % 4 == 0 and n > 2:
        times += [float(x[n // 2])] * 2  # on a sample, twice
    marks = [(float(t), KINDS[int(rng.integers(len(KINDS)))]) for t in times]
    yr = (-3.0, 4.0)
    out = with_marks(x, ys, marks, yr)
    xo, data, cls = out[0], out[1 : 1 + len(ys)], out[1 + len(ys) :]
    assert len(cls) == len(MARKS) and all(a.shape == xo.shape for a in out)
    assert np.all(np.diff(xo) >= 0)  # x stays sorted: uPlot draws in order
    assert xo.size == x.size + 3 * len(marks)
    for y, yo in zip(ys, data, strict=True):  # the data at its own x is what it was, in order
        kept = yo[np.isin(xo, x) & ~np.isin(xo, times)]
        np.testing.assert_array_equal(kept, y[~np.isin(x, times)])
    for c, col in enumerate(cls):  # per class: a foot and a head at each of its events, nothing else
        want = sorted(t for t, k in marks if mark_class(k) == c)
        feet = xo[col == yr[0]]
        heads = xo[col == yr[1]]
        assert np.isfinite(col).sum() == 2 * len(want)
        np.testing.assert_array_equal(np.sort(feet), want)
        np.testing.assert_array_equal(np.sort(heads), want)
        # a foot is followed by its head at the same x: a vertical segment
        idx = np.flatnonzero(col == yr[0])
        assert all(col[i + 1] == yr[1] and xo[i + 1] == xo[i] for i in idx)
        # and a gap after each head, so consecutive events are never joined
        assert all(i + 2 >= col.size or not np.isfinite(col[i + 2]) for i in idx)


def test_a_window_without_events_sends_empty_marker_series():
    x = np.linspace(0, 10, 50)
    out = with_marks(x, [np.sin(x)], [], (-1.0, 1.0))
    assert len(out) == 2 + len(MARKS) and all(np.isnan(c).all() for c in out[2:])
    np.testing.assert_array_equal(out[1], np.sin(x))


def test_kill_and_faults_have_their_own_class_and_unknown_kinds_fall_into_the_last():
    names = [m[0] for m in MARKS]
    assert names[mark_class("kill")] == names[mark_class("error")] == "events: KILL, fault"
    assert mark_class("push") == mark_class("grasp") != mark_class("gains") != mark_class("kill")
    assert mark_class("something new") == len(MARKS) - 1


@pytest.mark.parametrize("seed", range(20))
def test_the_thrust_axis_shows_every_sample_and_no_impossible_thrust(seed):
    """Hover, KILL (thrust 0), a full-throttle climb, in random windows: the axis holds every
    sample, at least its minimum span, and never runs below 0 % or above 100 %."""
    rng = np.random.default_rng(seed)
    spec = next(p for p in PLOTS if p.name == "thrust")
    prev = None
    for _ in range(30):
        kind = rng.integers(3)
        data = [rng.normal(52, 2, 50), np.zeros(50), np.clip(rng.normal(95, 5, 50), 0, 100)][kind]
        lo, hi = float(data.min()), float(data.max())
        prev = y_range(lo, hi, prev, spec.min_span, spec.bounds)
        assert prev[0] <= lo and hi <= prev[1], (lo, hi, prev)
        assert prev[1] - prev[0] >= spec.min_span
        assert 0.0 <= prev[0] and prev[1] <= 100.0, prev

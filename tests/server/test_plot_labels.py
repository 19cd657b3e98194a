"""The thrust plot's estimate series says which estimate it is: TMAF's Gamma, or PX4-HTE's hover
thrust estimate -- relabelled when the preset is switched in flight."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from tmdc_console.live.telemetry import FIELDS, INDEX
from tmdc_console.ui.plots import PLOTS, LivePlots, series_label


class Chart:
    def __init__(self, series):
        self.labels = [s["label"] for s in series]  # viser's uPlot series are typed dicts
        self.data = None

    def remove(self):
        pass


class Gui:
    def __init__(self):
        self.charts = {}

    def add_uplot(self, data, series, **_kw):
        chart = Chart(series)
        self.charts[len(self.charts)] = chart
        return chart


def session(preset):
    rows = np.zeros((50, len(FIELDS)))
    rows[:, INDEX["t"]] = np.linspace(0.0, 5.0, 50)
    rows[:, INDEX["gamma"]] = 52.0
    ring = SimpleNamespace(window=lambda seconds: rows)
    return SimpleNamespace(
        telemetry=ring,
        compare=SimpleNamespace(reference=None),
        armed_at=None,
        events_log=[],
        preset=preset,
        reference_shift=lambda: (0.0,),
    )


def thrust_labels(plots):
    return plots.handles["thrust"].labels


def test_the_estimate_series_is_gamma_under_tmaf_and_h_under_px4_hte():
    assert series_label("Γ", "gamma", "tmdc") == series_label("Γ", "gamma", "da") == "Γ"
    assert series_label("Γ", "gamma", "px4-hte") == "100 h (PX4 HTE)"
    assert series_label("thrust", "thrust", "px4-hte") == "thrust"


def test_a_preset_switch_relabels_the_live_thrust_plot():
    gui = Gui()
    plots = LivePlots(gui, None)
    plots.update(session("tmdc"))
    assert "Γ" in thrust_labels(plots) and "100 h (PX4 HTE)" not in thrust_labels(plots)
    plots.update(session("px4-hte"))
    assert "100 h (PX4 HTE)" in thrust_labels(plots) and "Γ" not in thrust_labels(plots)
    assert [p.name for p in PLOTS] == list(plots.handles)  # every chart made again

"""The live plots of one browser tab: what each plot draws, its A/B overlay, and a y range that
reads well (never narrower than the plot's resolution, so tick labels never repeat, and held
until the data leaves it, so the axis does not jump every frame).

x is flight time (s since arming; the sim clock before the first arming). The A series (a kept
flight or a flight log) is drawn at B's x minus the alignment shift, NaN where A has no data.
Events are vertical lines on every plot, one colour per class of event (named in the legend,
which shows the class when the cursor is on a line), as PlotJuggler and Flight Review draw them.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser.uplot as uplot

from ..core import PRESETS
from ..live.session import Session
from ..live.telemetry import INDEX
from ..live.timeline import TUNING_KINDS

#: points per series sent to the page (the window is decimated to this)
PLOT_POINTS = 240
A_DASH = (5.0, 3.0)
#: the classes of event marked on every plot: legend label, colour, the kinds in it (a kind in
#: none is marked with the last class)
MARKS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("events: payload, disturbance", "#d62728", ("grasp", "release", "push", "fan", "gusts", "battery", "rates", "sensor")),
    ("events: tuning", "#9467bd", TUNING_KINDS),
    ("events: KILL, fault", "#111111", ("kill", "error")),
)
MARK_DASH = (2.0, 2.0)


@dataclass(frozen=True)
class PlotSpec:
    """One chart: its series (label, colour, key), y label, and the smallest y span it shows."""

    name: str
    y_label: str
    series: tuple[tuple[str, str, str], ...]
    min_span: float  # y units: the axis never shows less, so its ticks stay distinct
    ref: tuple[str, ...] = ()  # keys of the A series overlaid (see references.SERIES)
    height: int = 140
    #: what the quantity can be at all (y units): the axis never runs past it
    bounds: tuple[float, float] = (-math.inf, math.inf)


PLOTS = (
    PlotSpec("z", "z (m)", (("z", "#1f77b4", "z"), ("z*", "#222222", "z_sp")), 0.1, ("z",)),
    PlotSpec(
        "thrust",
        "thrust %",
        (("thrust", "#d62728", "thrust"), ("Γ", "#ff9f40", "gamma")),
        4.0,
        ("thrust", "gamma"),
        bounds=(0.0, 100.0),
    ),
    PlotSpec("tmaf", "dΓ %, e_a", (("dΓ (%)", "#2ca02c", "d_gamma"), ("e_a (m/s²)", "#9467bd", "e_a")), 0.5, ("d_gamma", "e_a")),
    PlotSpec("xy", "error (m)", (("x - x*", "#1f77b4", "x_err"), ("y - y*", "#ff7f0e", "y_err")), 0.04, ("x_err", "y_err")),
    PlotSpec(
        "tilt",
        "deg",
        (("tilt", "#8c564b", "tilt_deg"), ("roll*", "#e377c2", "roll_cmd_deg"), ("pitch*", "#17becf", "pitch_cmd_deg")),
        4.0,
        ("tilt_deg", "roll_cmd_deg", "pitch_cmd_deg"),
    ),
)
#: the thrust plot's estimate series (the diagnostics' gamma) under a thrust law that is not
#: TMAF: PX4-HTE reports its hover thrust estimate there (100 h, %)
ESTIMATE_LABELS = {"hte": "100 h (PX4 HTE)"}


def series_label(label: str, key: str, preset: str | None) -> str:
    """A live series' legend label: the gamma series says which estimate it is under ``preset``."""
    if key != "gamma" or preset not in PRESETS:
        return label
    return ESTIMATE_LABELS.get(PRESETS[preset].thrust_law, label)


A_COLOURS = {"z": "#8fb4d9", "thrust": "#e39a9b", "gamma": "#f2c89b", "d_gamma": "#96cc96", "e_a": "#c4b1dc"}
A_COLOURS |= {
    "x_err": "#8fb4d9",
    "y_err": "#f5bf8f",
    "tilt_deg": "#c3a59f",
    "roll_cmd_deg": "#f0b6df",
    "pitch_cmd_deg": "#8ed4de",
}


def live_series(rows: np.ndarray) -> dict[str, np.ndarray]:
    """Every plotted series of the live flight from telemetry rows. An axis without a position
    set point (velocity mode) plots its set point on the vehicle (zero error): a page cannot
    draw a gap from a numpy array."""
    col = lambda name: rows[:, INDEX[name]]  # noqa: E731
    sp = {a: np.where(np.isfinite(col(f"{a}_sp")), col(f"{a}_sp"), col(a)) for a in "xyz"}
    return {
        "z": col("z"),
        "z_sp": sp["z"],
        "thrust": col("thrust"),
        "gamma": col("gamma"),
        "d_gamma": col("d_gamma"),
        "e_a": col("e_a"),
        "x_err": col("x") - sp["x"],
        "y_err": col("y") - sp["y"],
        "tilt_deg": col("tilt_deg"),
        "roll_cmd_deg": np.degrees(col("roll_cmd")),
        "pitch_cmd_deg": np.degrees(col("pitch_cmd")),
    }


def nice_step(span: float) -> float:
    """1, 2 or 5 x 10^k near span / 5."""
    raw = max(span, 1e-12) / 5.0
    mag = 10 ** math.floor(math.log10(raw))
    return next(m * mag for m in (1, 2, 5, 10) if m * mag >= raw)


def y_range(
    lo: float,
    hi: float,
    prev: tuple[float, float] | None,
    min_span: float,
    bounds: tuple[float, float] = (-math.inf, math.inf),
) -> tuple[float, float]:
    """A y range for data in [lo, hi]: at least ``min_span`` wide, rounded outward to a nice
    step and cut at ``bounds`` (a thrust axis shows no negative thrust, however its data sit);
    ``prev`` is kept while the data stays inside it and fills more than a third of it."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return prev or (max(-min_span / 2, bounds[0]), min(min_span / 2, bounds[1]))
    need = max(hi - lo, min_span)
    if prev is not None and prev[0] <= lo and hi <= prev[1] and (prev[1] - prev[0]) <= 3.0 * need:
        return prev
    mid = 0.5 * (lo + hi)
    span = need * 1.3
    step = nice_step(span)
    y0, y1 = math.floor((mid - span / 2) / step) * step, math.ceil((mid + span / 2) / step) * step
    return (max(y0, min(bounds[0], lo)), min(y1, max(bounds[1], hi)))


class LivePlots:
    """The charts of one tab. ``update`` is called by the tab's pump, so a slow page gets
    fewer, fresher frames instead of a backlog."""

    def __init__(self, gui: Any, tab: Any) -> None:
        self.gui, self.tab = gui, tab
        self.handles: dict[str, Any] = {}
        self.ranges: dict[str, tuple[float, float]] = {}
        self.with_ref: bool | None = None
        self.preset: str | None = None  # the preset the charts' labels were made for
        self.window = 20.0
        self.frozen = False

    def _make(self, with_ref: bool) -> None:
        """Drop every chart; each is made again on its next frame (with or without A's series)."""
        for h in self.handles.values():
            h.remove()
        self.handles.clear()
        self.ranges.clear()
        self.with_ref = with_ref

    def _chart(self, i: int, p: PlotSpec, yr: tuple[float, float]) -> Any:
        """The chart of ``p`` with y range ``yr``. A new range makes a new chart: viser keeps a
        chart's x zoom across option changes in a way that freezes a live x axis, and a y range
        changes rarely (it is held until the data leaves it)."""
        h = self.handles.get(p.name)
        if h is not None and self.ranges.get(p.name) == yr:
            return h
        if h is not None:
            h.remove()
        series = [uplot.Series(label="t (s)")] + [
            uplot.Series(label=series_label(lab, k, self.preset), stroke=c, width=1.5) for lab, c, k in p.series
        ]
        if self.with_ref:
            series += [uplot.Series(label=f"A {k}", stroke=A_COLOURS.get(k, "#999999"), width=1.5, dash=A_DASH) for k in p.ref]
        series += [uplot.Series(label=lab, stroke=c, width=1.0, dash=MARK_DASH, spanGaps=False) for lab, c, _ in MARKS]
        ctx = self.tab if self.tab is not None else contextlib.nullcontext()
        with ctx:
            h = self._uplot(p.name, series, p.y_label, p.height, 10 + i, yr, x_label=i == len(PLOTS) - 1)
        self.handles[p.name], self.ranges[p.name] = h, yr
        return h

    def _uplot(self, name: str, series: list, y_label: str, height: int, order: float, yr: tuple, x_label: bool = False) -> Any:
        n = len(series)
        return self.gui.add_uplot(
            data=tuple([np.zeros(2)] * n),
            series=tuple(series),
            scales={"x": uplot.Scale(time=False, auto=True), "y": uplot.Scale(auto=False, range=yr)},
            axes=(
                uplot.Axis(label="flight time (s)" if x_label else "", size=28, labelSize=16 if x_label else 0, space=60),
                uplot.Axis(label=y_label, size=52, labelSize=18, labelGap=2, gap=3, space=24),
            ),
            legend=uplot.Legend(show=True),
            height=height,
            padding=(10, 24, 0, 0),  # room above the top tick label
            order=order,
        )

    def update(self, session: Session) -> None:
        if self.frozen:
            return
        rows = session.telemetry.window(self.window)
        ref = session.compare.reference
        has_ref = ref is not None and ref.t.size > 1
        if self.with_ref is None or has_ref != self.with_ref or session.preset != self.preset:
            self.preset = session.preset  # a switch to or from PX4-HTE relabels the estimate
            self._make(has_ref)
        if rows.shape[0] < 2:
            return
        rows = rows[:: max(1, rows.shape[0] // PLOT_POINTS)]
        t = rows[:, INDEX["t"]]
        x = t - session.armed_at if session.armed_at is not None else t
        live = live_series(rows)
        shift = session.reference_shift()[0] if has_ref else 0.0
        t0 = session.armed_at if session.armed_at is not None else 0.0
        marks = [(te - t0, kind) for te, kind, _ in session.events_log if x[0] <= te - t0 <= x[-1]]
        for p in PLOTS:
            ys = [live[k] for _, _, k in p.series]
            if has_ref:
                xa = x - shift
                for k in p.ref:
                    if k in ref.series:
                        a = np.interp(xa, ref.t, ref.series[k])
                        a[(xa < ref.t[0]) | (xa > ref.t[-1])] = np.nan
                    else:
                        a = np.full_like(x, np.nan)
                    ys.append(a)
            both = np.concatenate([y[np.isfinite(y)] for y in ys] or [np.zeros(1)])
            lo, hi = (float(both.min()), float(both.max())) if both.size else (math.nan, math.nan)
            yr = y_range(lo, hi, self.ranges.get(p.name), p.min_span, p.bounds)
            self._chart(PLOTS.index(p), p, yr).data = with_marks(x, ys, marks, yr)


def mark_class(kind: str) -> int:
    """The index in :data:`MARKS` of the class an event kind is marked with."""
    return next((i for i, (_, _, kinds) in enumerate(MARKS) if kind in kinds), len(MARKS) - 1)


def with_marks(
    x: np.ndarray, ys: list[np.ndarray], marks: list[tuple[float, str]], yr: tuple[float, float]
) -> tuple[np.ndarray, ...]:
    """A chart's data with each event drawn as a vertical line across ``yr``: three x samples
    at the event's time (s, on the plots' x) -- the line's foot and head in its class's series
    and a gap after -- the other series read there by linear interpolation, so their lines run
    on unbroken. Returns (x, *ys, *one series per class of :data:`MARKS`)."""
    n = len(MARKS)
    if not marks:
        empty = np.full_like(x, np.nan)
        return (x, *ys, *([empty] * n))
    xm = np.repeat(np.array([m[0] for m in marks], float), 3)
    order = np.argsort(np.concatenate([x, xm]), kind="stable")  # a mark's three samples stay in order
    out = [np.concatenate([x, xm])[order]]
    out += [np.concatenate([y, np.interp(xm, x, y)])[order] for y in ys]
    foot_head = np.tile([yr[0], yr[1], np.nan], len(marks))
    cls = np.repeat([mark_class(k) for _, k in marks], 3)
    for c in range(n):
        col = np.full(x.size + xm.size, np.nan)
        col[x.size :] = np.where(cls == c, foot_head, np.nan)
        out.append(col[order])
    return tuple(out)


__all__ = [
    "MARKS",
    "PLOTS",
    "LivePlots",
    "PlotSpec",
    "live_series",
    "mark_class",
    "nice_step",
    "series_label",
    "with_marks",
    "y_range",
]

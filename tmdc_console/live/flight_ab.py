"""The live flight's side of an A/B comparison: keeping this flight as a reference (with the
gains it flew, piece by piece) and B -- this flight under the gains in force -- against A.
Functions of the session: they read its snapshots (telemetry ring, timeline), any thread."""

from __future__ import annotations

import math
from datetime import datetime
from typing import TYPE_CHECKING, Any

import numpy as np

from . import references as refs
from .comparison import AB_WINDOW_S
from .gain_book import gains_flown, gains_label
from .telemetry import INDEX
from .views import metrics_snapshot

if TYPE_CHECKING:
    from .session import Session


def keep_flight(session: Session, name: str, select: bool = True) -> refs.Reference:
    """Keep this flight (as far as the telemetry ring reaches) as reference ``name``: saved
    under logs/references/, so it outlives a restart; with ``select`` it becomes A. Any
    thread (it only reads snapshots); call it off the loop, the file takes a moment."""
    s = session
    rows = s.telemetry.newer_than(-math.inf)
    if rows.shape[0] < 2:
        raise ValueError("nothing flown yet to keep")
    started = s.recording_dir.parent.name[:17] if s.recording_dir else ""
    if started:
        started = datetime.strptime(started[:15], "%Y%m%d-%H%M%S").strftime("%Y-%m-%d %H:%M:%S")
    presets = [s.preset] + [e.params.get("to") for e in s.timeline.events if e.kind == "preset"]
    meta = {
        "kept": refs.now_label(),
        "flight_started": started or s.run_started,
        "recording": s.recording_dir.parent.name if s.recording_dir else None,
        "scenario": s.status.scenario,
        "vehicle": s.vehicle.name,
        "preset": s.preset,
        "presets_flown": sorted({p for p in presets if p}),
        "gains_changed": {k: v[1] for k, v in s.gains.diff().items()},
        "gains_flown": flown_over(s, rows),
        "armed_at": s.armed_at,
        "sim_t": float(rows[-1, INDEX["t"]]),
    }
    metrics = metrics_snapshot(s.live_metrics(), s.timeline)
    return s.compare.keep(name, rows, s.armed_at, meta, metrics, select)


def flown_over(session: Session, rows: np.ndarray) -> dict[str, Any]:
    """The gains the flight flew over the telemetry ``rows`` (from arming, if it armed)."""
    s = session
    t0 = s.armed_at if s.armed_at is not None else float(rows[0, INDEX["t"]])
    segments = [s.start_gains] + [(e.t, e.gains) for e in list(s.timeline.events)]
    before = [seg for seg in segments if seg[0] <= t0]
    at_t0 = (t0, before[-1][1] if before else s.start_gains[1])
    return gains_flown([at_t0] + [seg for seg in segments if seg[0] > t0], float(rows[-1, INDEX["t"]]))


def ab_metrics(session: Session) -> dict[str, Any]:
    """A and B side by side, like with like (see :meth:`~.comparison.Comparison.ab_metrics`), B
    being this flight under the gains in force."""
    s = session
    gains = s.book.in_force()
    label = f"live: {s.status.scenario} flight, {s.preset}, {gains_label(gains)}" + (
        f", flight time {s.flight_time(s.run.time):.0f} s" if s.armed_at is not None else ", not armed yet"
    )
    b = None
    if s.armed_at is not None:
        rows = s.telemetry.window(AB_WINDOW_S + 1.0)
        rows = rows[rows[:, INDEX["t"]] >= s.armed_at]
        b = refs.from_rows("B", rows, s.armed_at, {}, {}) if rows.shape[0] >= 2 else None
    return s.compare.ab_metrics(b, s.timeline.as_list(), gains, label)

"""A of the A/B comparison (B is the live flight): a kept flight or an imported flight log, how
it is lined up with B, and the two side by side."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..isolated import ChildLimits
from . import references as refs

PREVIOUS = "previous"  # the reference name a reset keeps the finished flight under
ALIGNS = ("flight time", "last event")
AB_WINDOW_S = 10.0  # s of flight time the RMSE rows compare, the same window on A and B
SAME_WITHIN = 0.05  # relative difference under which A and B did the same
MIN_COVER = 0.8  # share of the window a side's samples must span for its numbers to count


def _check_offset(offset: float) -> None:
    if not math.isfinite(offset) or abs(offset) > 3600:
        raise ValueError(f"offset must be a finite number of seconds within +-3600, got {offset!r}")


class Comparison:
    """The reference in force (A), the kept ones (saved under ``logs_dir``/references, so they
    outlive a restart) and the flight log loaded as A, if one is."""

    def __init__(self, logs_dir: Path, import_limits: ChildLimits, notify: Callable[[str], None]) -> None:
        self.reference: refs.Reference | None = None
        self.references = refs.ReferenceStore(logs_dir / "references")
        #: how A is lined up with B: "flight time" (both since arming) or "last event" (A's newest
        #: disturbance on B's newest of the same kind), plus ``reference_offset`` s
        self.reference_align = "flight time"
        self.reference_offset = 0.0
        self.overlay: dict[str, Any] | None = None  # the flight log loaded as the reference
        self.overlay_image: Any = None  # its review picture (RGB uint8), for the Logs tab
        #: memory and time a flight-log import may take (its child process's)
        self.import_limits = import_limits
        self.importing: str | None = None  # the log being imported, while it is
        self._notify = notify

    def keep(
        self,
        name: str,
        rows: np.ndarray,
        armed_at: float | None,
        meta: dict[str, Any],
        metrics: dict[str, Any],
        select: bool = True,
    ) -> refs.Reference:
        """Keep telemetry ``rows`` (two at least) as reference ``name``; with ``select`` it becomes A."""
        ref = refs.from_rows(name, rows, armed_at, meta, metrics)
        self.references.save(ref)
        if select:
            self.reference = ref
        self._notify("reference")
        return ref

    def select(self, name: str | None) -> refs.Reference | None:
        """Use a kept reference as A (None: no reference)."""
        self.reference = None if name is None else self.references.load(name)
        self._notify("reference")
        return self.reference

    def delete(self, name: str) -> None:
        self.references.delete(name)
        if self.reference is not None and self.reference.kind == "flight" and self.reference.name == name:
            self.reference = None
        self._notify("reference")

    def set_align(self, align: str, offset: float = 0.0) -> None:
        if align not in ALIGNS:
            raise ValueError(f"align must be one of {', '.join(ALIGNS)}, got {align!r}")
        _check_offset(offset)
        self.reference_align, self.reference_offset = align, float(offset)
        if self.overlay is not None and self.reference is not None and self.reference.kind == "log":
            self.overlay["offset"] = float(offset)

    def shift(self, b_events: list[dict[str, Any]]) -> tuple[float, str]:
        """Seconds to subtract from B's flight time to read A, and how it was lined up; B's
        events (the live timeline) place its newest disturbance."""
        ref = self.reference
        if ref is None:
            return 0.0, ""
        if self.reference_align == "last event":
            b = refs.last_event(b_events)
            a = refs.last_event(ref.metrics.get("events", []), b["kind"]) if b else None
            if a is not None and a.get("t_flight") is not None and b.get("t_flight") is not None:
                return b["t_flight"] - a["t_flight"] + self.reference_offset, f"A's last {b['kind']} on B's"
            return self.reference_offset, "no matching event in A and B: by flight time"
        return self.reference_offset, "by flight time"

    def ab_metrics(
        self, b_series: refs.Reference | None, b_events: list[dict[str, Any]], b_gains: dict[str, Any], b_label: str
    ) -> dict[str, Any]:
        """A and B side by side, like with like: RMSE and peak tilt over the same window of
        flight time on both (B's last :data:`AB_WINDOW_S` s, and A's window lined up with it),
        and for every kind of disturbance both have, A's newest one against B's newest one
        flown under the gains in force now. Each row has the delta (B - A) and which side did
        better (lower is better for every row; "same" within :data:`SAME_WITHIN`).

        ``b_series``: the live flight's recent telemetry as a reference (flight time since
        arming; None before arming); ``b_events``: its timeline; ``b_gains``: the gains in
        force (GainBook.in_force); ``b_label``: what B is."""
        ref = self.reference
        shift, how = self.shift(b_events)
        rows: list[dict[str, Any]] = []
        windows: dict[str, list[float] | None] = {"A": None, "B": None}
        if b_series is not None and b_series.t.size:
            b1 = float(b_series.t[-1])
            b0 = b1 - AB_WINDOW_S
            windows = {"A": [b0 - shift, b1 - shift], "B": [b0, b1]}
            wa = window_stats(ref, b0 - shift, b1 - shift) if ref is not None else {}
            wb = window_stats(b_series, b0, b1)
            for key, what in (*((f"rmse_{ax}", f"RMSE {ax} (m)") for ax in "xyz"), ("max_tilt_deg", "max tilt (deg)")):
                rows.append(_row(f"{what}, same {AB_WINDOW_S:g} s of flight time", wa.get(key), wb.get(key)))
        a_events = ref.metrics.get("events", []) if ref is not None else []
        for k in refs.DISTURBANCES:
            ea = refs.last_event(a_events, k)
            newest_b = refs.last_event(b_events, k)
            if ea is None or newest_b is None:
                continue
            eb = last_under(b_events, k, b_gains)
            note = None if eb is not None else f"B's {k}s all flew under other gains than those in force"
            for key, what in (("peak_z", "peak z (m)"), ("recovery_z_s", "back within 2 cm (s)"), ("peak_xy", "peak xy (m)")):
                rows.append(_row(f"last {k}: {what}", ea.get(key), (eb or {}).get(key), note))
        return {
            "A": ref.label if ref is not None else None,
            "A_kind": ref.kind if ref is not None else None,
            "A_name": ref.name if ref is not None else None,
            "B": b_label,
            "align": self.reference_align,
            "shift_s": shift,
            "aligned": how,
            "windows": windows,
            "rows": rows,
        }

    # ---- flight-log overlay -------------------------------------------------------------------
    def load_overlay(self, path: str | Path, offset: float = 0.0) -> dict[str, Any]:
        """Import a flight log (bag, MCAP, ULog, or one of our recordings) as A on the plots,
        shifted by ``offset`` s. Returns the log's summary. Raises LogError."""
        from .log_import import import_for_overlay  # noqa: PLC0415 - the isolated importer, when a log is loaded

        self.importing = str(path)
        try:  # in a child process under import_limits: this thread only waits for it
            log = import_for_overlay(Path(path), self.import_limits)
        finally:
            self.importing = None
        self.reference = refs.from_trace(Path(path).name, log.trace, 0.0, {"file": Path(path).name, "path": str(path)})
        self.reference_align = "flight time"
        self.overlay = {"name": Path(path).name, "path": str(path), "summary": log.summary, "metrics": log.metrics}
        self.overlay_image = log.review_image
        self.set_overlay_offset(offset)
        return self.overlay

    def set_overlay_offset(self, offset: float) -> None:
        """Shift the loaded log on the time axis (s): log time + offset = plot time."""
        _check_offset(offset)
        if self.overlay is None or self.reference is None or self.reference.kind != "log":
            raise ValueError("no log loaded: load one first")
        self.reference_offset = float(offset)
        self.overlay["offset"] = offset


def window_stats(ref: refs.Reference, t0: float, t1: float) -> dict[str, float | None]:
    """RMSE per axis (m) and peak tilt (deg) of ``ref`` over flight time ``t0`` .. ``t1`` (s),
    computed the same way for A and B (from the plotted series); None where the reference does
    not span :data:`MIN_COVER` of the window or lacks the series."""
    t = ref.t
    m = (t >= t0) & (t <= t1)
    if m.sum() < 10 or float(t[m][-1] - t[m][0]) < MIN_COVER * (t1 - t0):
        return {}
    s = ref.series
    err = {"x": s.get("x_err"), "y": s.get("y_err"), "z": s["z"] - s["z_sp"] if "z" in s and "z_sp" in s else None}
    out: dict[str, float | None] = {}
    for ax, e in err.items():
        v = e[m] if e is not None else None
        out[f"rmse_{ax}"] = float(np.sqrt(np.nanmean(v**2))) if v is not None and np.isfinite(v).any() else None
    tilt = s.get("tilt_deg")
    out["max_tilt_deg"] = float(np.nanmax(tilt[m])) if tilt is not None and np.isfinite(tilt[m]).any() else None
    return out


def same_gains(a: dict[str, Any] | None, b: dict[str, Any]) -> bool:
    """Whether an event flew under the gains ``b`` (preset and every gain off the paper's)."""
    return a is not None and a.get("preset") == b.get("preset") and (a.get("off_paper") or {}) == (b.get("off_paper") or {})


def last_under(events: list[dict[str, Any]], kind: str, gains: dict[str, Any]) -> dict[str, Any] | None:
    """The newest event of ``kind`` that flew under ``gains``, or None."""
    for e in reversed(events):
        if e["kind"] == kind and same_gains(e.get("gains"), gains):
            return e
    return None


def _row(metric: str, a: float | None, b: float | None, note: str | None = None) -> dict[str, Any]:
    """One A/B row: the values, B - A, and the better side (lower is better)."""
    delta = better = None
    if a is not None and b is not None:
        delta = b - a
        scale = max(abs(a), abs(b))
        better = "same" if scale == 0 or abs(delta) <= SAME_WITHIN * scale else ("B" if delta < 0 else "A")
    row: dict[str, Any] = {"metric": metric, "A": a, "B": b, "delta": delta, "better": better}
    if note:
        row["note"] = note
    return row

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

    def ab_metrics(self, b: dict[str, Any], b_label: str) -> dict[str, Any]:
        """A and B side by side: what each is, RMSE over their last 10 s in position hold, and
        for every kind of disturbance either has, the newest one's peak and recovery. ``b``:
        the live flight's metrics snapshot (with its ``events``)."""
        ref = self.reference
        a = ref.metrics if ref is not None else {}
        rows: list[dict[str, Any]] = [
            {"metric": f"RMSE {ax} (m, last {b.get('window_s') or 10:g} s)", "A": a.get(f"rmse_{ax}"), "B": b.get(f"rmse_{ax}")}
            for ax in "xyz"
        ]
        rows.append({"metric": "max tilt (deg)", "A": a.get("max_tilt_deg"), "B": b.get("max_tilt_deg")})
        kinds = [k for k in refs.DISTURBANCES if any(e["kind"] == k for e in a.get("events", []) + b["events"])]
        for k in kinds:
            ea, eb = refs.last_event(a.get("events", []), k), refs.last_event(b["events"], k)
            for key, what in (("peak_z", "peak z (m)"), ("recovery_z_s", "back within 2 cm (s)"), ("peak_xy", "peak xy (m)")):
                rows.append({"metric": f"last {k}: {what}", "A": (ea or {}).get(key), "B": (eb or {}).get(key)})
        shift, how = self.shift(b["events"])
        return {
            "A": ref.label if ref is not None else None,
            "A_kind": ref.kind if ref is not None else None,
            "B": b_label,
            "align": self.reference_align,
            "shift_s": shift,
            "aligned": how,
            "rows": rows,
        }

    # ---- flight-log overlay -------------------------------------------------------------------
    def load_overlay(self, path: str | Path, offset: float = 0.0) -> dict[str, Any]:
        """Import a flight log (bag, MCAP, ULog, or one of our recordings) as A on the plots,
        shifted by ``offset`` s. Returns the log's summary. Raises LogError."""
        from .log_import import import_for_overlay

        self.importing = str(path)
        try:  # in a child process under import_limits: this thread only waits for it
            log = import_for_overlay(Path(path), self.import_limits)
        finally:
            self.importing = None
        self.reference = refs.from_trace(Path(path).name, log.trace, 0.0, {"file": Path(path).name, "path": str(path)})
        self.reference_align = "flight time"
        self.overlay = {"name": Path(path).name, "path": str(path), "summary": log.summary, "metrics": log.metrics}
        self.set_overlay_offset(offset)
        return self.overlay

    def set_overlay_offset(self, offset: float) -> None:
        """Shift the loaded log on the time axis (s): log time + offset = plot time."""
        _check_offset(offset)
        if self.overlay is None or self.reference is None or self.reference.kind != "log":
            raise ValueError("no log loaded: load one first")
        self.reference_offset = float(offset)
        self.overlay["offset"] = offset

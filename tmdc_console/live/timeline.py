"""The console's event timeline: what happened in a live flight and how the vehicle answered.

Disturbances (grasp, push, fan, ...) and tuning actions (a gain change, a preset switch, a
profile load, a set-point change) are events alike. Each event opens a window in which its
response is measured -- the peak offset from the set point and the recovery time, exactly as
the headless runner measures them (:func:`~tmdc_console.analysis.metrics.event_response`) --
and the window closes, freezing the numbers, when the vehicle has recovered (z and horizontal
back within 2 cm for 1 s), when the next event starts, when the flight ends, or after
:data:`WINDOW_S`. So a later preset switch is never charged to an earlier grasp.

Times are the sim clock (s); ``t_flight`` is the same instant counted from the latest arming.
Written by the session's loop thread only; readers get copies (:meth:`Timeline.as_list`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..analysis.metrics import RECOVERY_HOLD, event_response
from .telemetry import INDEX, TelemetryRing

WINDOW_S = 20.0  # s: an event's window closes after this long at the latest
#: kinds that are the console user's own actions, not disturbances
TUNING_KINDS = ("gains", "preset", "profile", "setpoint")
#: how many closed events a flight keeps (the oldest are dropped)
KEEP = 200


@dataclass
class TimelineEvent:
    """One event and its (live, then frozen) response. Lengths m, times s."""

    kind: str
    t: float
    t_flight: float | None
    params: dict[str, Any] = field(default_factory=dict)
    label: str = ""
    open: bool = True
    closed_at: float | None = None
    closed_by: str | None = None
    in_flight: bool | None = None
    peak_z: float | None = None
    peak_z_signed: float | None = None
    peak_xy: float | None = None
    recovery_z_s: float | None = None
    recovery_xy_s: float | None = None
    recovered: bool = False
    #: the gains flying when it happened (for a gain change: after it): preset, profile, edits
    #: and the gains off the paper's table (see GainBook.in_force)
    gains: dict[str, Any] | None = None

    @property
    def tuning(self) -> bool:
        return self.kind in TUNING_KINDS

    def as_dict(self) -> dict[str, Any]:
        return asdict(self) | {"tuning": self.tuning}


class Timeline:
    """Events of one flight, oldest first; at most one is open (the newest)."""

    def __init__(self) -> None:
        self.events: list[TimelineEvent] = []

    def add(
        self,
        ring: TelemetryRing,
        kind: str,
        t: float,
        t_flight: float | None,
        params: dict[str, Any],
        label: str = "",
        gains: dict[str, Any] | None = None,
    ) -> TimelineEvent:
        """A new event at sim time ``t``, with the ``gains`` in force: the open one is measured
        up to ``t`` and frozen."""
        self._close_open(ring, t, f"next event: {label or kind}")
        ev = TimelineEvent(kind=kind, t=t, t_flight=t_flight, params=params, label=label or kind, gains=gains)
        self.events.append(ev)
        del self.events[:-KEEP]
        return ev

    def end_flight(self, ring: TelemetryRing, t: float, why: str) -> None:
        """The flight ended (landed, disarmed, crashed): freeze the open event."""
        self._close_open(ring, t, why)

    def update(self, ring: TelemetryRing, now: float) -> None:
        """Measure the open event up to ``now``; close it once recovered or its window is over."""
        ev = self._open()
        if ev is None:
            return
        end = min(now, ev.t + WINDOW_S)
        self._measure(ring, ev, end)
        if ev.recovered:
            done = ev.t + max(ev.recovery_z_s or 0.0, ev.recovery_xy_s or 0.0) + RECOVERY_HOLD
            self._freeze(ev, min(done, end), "recovered")
        elif now >= ev.t + WINDOW_S:
            self._freeze(ev, ev.t + WINDOW_S, f"window ({WINDOW_S:g} s) over, not recovered")

    def as_list(self) -> list[dict[str, Any]]:
        return [e.as_dict() for e in list(self.events)]

    def last(self) -> TimelineEvent | None:
        return self.events[-1] if self.events else None

    # ---- internals ------------------------------------------------------------------------
    def _open(self) -> TimelineEvent | None:
        ev = self.last()
        return ev if ev is not None and ev.open else None

    def _close_open(self, ring: TelemetryRing, t: float, why: str) -> None:
        ev = self._open()
        if ev is None:
            return
        end = min(t, ev.t + WINDOW_S)
        self._measure(ring, ev, end)
        self._freeze(ev, end, why)

    @staticmethod
    def _freeze(ev: TimelineEvent, at: float, why: str) -> None:
        ev.open, ev.closed_at, ev.closed_by = False, float(at), why

    @staticmethod
    def _measure(ring: TelemetryRing, ev: TimelineEvent, end: float) -> None:
        rows = ring.newer_than(ev.t - 1e-9)
        if rows.shape[0] == 0:
            return
        t = rows[:, INDEX["t"]]
        rows = rows[t <= end + 1e-9]
        if rows.shape[0] == 0:
            return
        t = rows[:, INDEX["t"]]
        flying = rows[:, INDEX["flying"]] > 0.5
        pos = (rows[:, INDEX["pos_x"]] > 0.5) & (rows[:, INDEX["pos_y"]] > 0.5) & (rows[:, INDEX["pos_z"]] > 0.5)
        ev.in_flight = bool(flying[0] and pos[0])
        w = flying & pos
        if not ev.in_flight or not w.any():
            return
        err = np.stack([rows[w, INDEX[a]] - rows[w, INDEX[f"{a}_sp"]] for a in "xyz"], axis=1)
        ok = np.isfinite(err).all(axis=1)
        if not ok.any():
            return
        for k, v in event_response(t[w][ok], err[ok], ev.t).items():
            setattr(ev, k, v if not isinstance(v, float) or math.isfinite(v) else None)


def describe_event(kind: str, params: dict[str, Any]) -> str:
    """A short label for a scenario event on the timeline."""
    if kind == "push":
        f = params.get("force") or (0, 0, 0)
        return f"push {math.sqrt(sum(x * x for x in f)):.0f} N for {params.get('duration', 0):g} s"
    if kind == "grasp":
        return f"grasp {params.get('mass', 0):g} kg" + (f" ({params['where']})" if params.get("where") else "")
    return kind


__all__ = ["KEEP", "TUNING_KINDS", "WINDOW_S", "Timeline", "TimelineEvent", "describe_event"]

"""What the live session shows, read from snapshots by any thread: the 3D scene and the
flight's live metrics."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..loop.runs import FanView, PayloadView
from .steps import StepResult
from .telemetry import INDEX, TelemetryRing
from .timeline import Timeline


@dataclass
class SceneState:
    """What the 3D view needs, swapped in whole by the loop each tick (readers never see a
    half-updated one). Positions m (world ENU), quaternion (w, x, y, z)."""

    t: float = 0.0
    p: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    p_sp: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotor_thrust: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    #: each payload carried
    payloads: tuple[PayloadView, ...] = ()
    #: the fan, or None without one
    fan: FanView | None = None
    #: body origin above the ground contact when landed (m): where the ground is drawn from
    gear_height: float = 0.0
    crashed: str | None = None


def live_metrics(
    telemetry: TelemetryRing,
    timeline: Timeline,
    flight_time: Callable[[float], float | None],
    steps: list[StepResult],
    window: float = 10.0,
) -> dict[str, Any]:
    """RMSE over the last ``window`` s in position hold, this flight's events with their peak
    and recovery (``last_event`` the newest), the last tuning steps -- from the telemetry ring;
    times on the sim clock, ``t_flight`` / ``flight_t`` since arming."""
    rows = telemetry.window(60.0)
    out: dict[str, Any] = {"window_s": window}
    if rows.shape[0] < 2:
        return out
    t = rows[:, 0]
    recent = (t >= t[-1] - window) & (rows[:, INDEX["flying"]] > 0.5)
    for ax in "xyz":
        m = recent & (rows[:, INDEX[f"pos_{ax}"]] > 0.5)
        err = rows[m, INDEX[ax]] - rows[m, INDEX[f"{ax}_sp"]]
        out[f"rmse_{ax}"] = float(np.sqrt(np.mean(err**2))) if err.size > 10 else None
    out["max_tilt_deg"] = float(np.nanmax(rows[recent, INDEX["tilt_deg"]])) if recent.any() else None
    events = timeline.as_list()
    if events:
        # measured from the timeline: each event's window is frozen when it closes, so a later
        # event is never charged to an earlier one
        out["last_event"] = events[-1]
        out["events"] = events[-12:]
    out["flight_t"] = flight_time(float(t[-1]))
    out["steps"] = [s.__dict__ for s in steps[-6:]]
    return out


def metrics_snapshot(metrics: dict[str, Any], timeline: Timeline) -> dict[str, Any]:
    """What a kept reference (and B of the A/B table) holds of the live metrics."""
    return {k: metrics.get(k) for k in ("window_s", "rmse_x", "rmse_y", "rmse_z", "max_tilt_deg")} | {
        "events": timeline.as_list()
    }

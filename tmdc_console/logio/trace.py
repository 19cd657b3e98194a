"""A log as the simulation runner's :class:`~tmdc_console.analysis.metrics.Trace`, so the runner's
metrics and plots (and the console's overlays) apply to real flights unchanged."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..analysis.metrics import Metrics, Trace, compute_metrics
from .loader import grid
from .model import FlightLog, LogEvent
from .normalize import Grid
from .phases import phase_indices


@dataclass(frozen=True)
class _Params:
    values: dict[str, Any]

    def model_dump(self) -> dict[str, Any]:
        return dict(self.values)


@dataclass(frozen=True)
class _Event:
    """What compute_metrics expects of an event: ``kind`` and ``params.model_dump()``."""

    kind: str
    params: _Params


def trace_events(events: list[LogEvent], kinds: tuple[str, ...] = ("grasp", "release", "push")) -> list[tuple[float, _Event]]:
    """The disturbances among ``events`` as the runner's (t, event) pairs (touchdowns are landings)."""
    return [(e.t, _Event(e.kind, _Params(e.params))) for e in events if e.kind in kinds]


def to_trace(log: FlightLog, rate: float = 100.0, g: Grid | None = None) -> Trace:
    """An overlay-ready trace of the log (``rate`` Hz): p, v, rpy from the log; the set point from
    its set-point topic, else each phase's held position (hover/move: all axes; take-off and landing:
    x, y only, z in velocity mode); thrust = the commanded thrust (%, NaN if not logged)."""
    g = g or grid(log, rate)
    n = len(g.t)
    phase_idx = np.full(n, -1, dtype=int)
    flying = np.zeros(n, bool)
    p_sp = np.full((n, 3), np.nan)
    pos_mode = np.ones((n, 3), bool)
    for i, (i0, i1, ph) in enumerate(phase_indices(g, log.phases)):  # the phases partition the grid
        phase_idx[i0:i1] = i
        flying[i0:i1] = ph.kind != "ground"
        p_sp[i0:i1] = ph.target
        if ph.kind in ("takeoff", "land", "ground"):
            pos_mode[i0:i1, 2] = False
    if "setpoint" in g.have:
        have = np.isfinite(g.p_sp)
        p_sp = np.where(have, g.p_sp, p_sp)
        pos_mode = np.where(np.isfinite(g.p_sp).any(axis=1)[:, None], g.pos_mode, pos_mode)
    p_sp = np.where(np.isfinite(p_sp), p_sp, g.p)
    phase_idx[phase_idx < 0] = max(len(log.phases) - 1, 0)
    yaw_sp = np.where(np.isfinite(g.yaw_sp), g.yaw_sp, np.nan_to_num(g.rpy[:, 2]))
    nan = np.full(n, np.nan)
    return Trace(
        t=g.t,
        p=g.p,
        v=g.v,
        rpy=np.nan_to_num(g.rpy),
        p_sp=p_sp,
        yaw_sp=yaw_sp,
        pos_mode=pos_mode,
        thrust=g.thrust,
        gamma=g.thrust,
        d_gamma=nan,
        e_a=nan,
        p_est=g.p,
        phase=phase_idx,
        flying=flying,
    )


def log_metrics(log: FlightLog, rate: float = 100.0) -> Metrics:
    """The simulation runner's metrics on a log: RMSE per phase, peaks and recovery after each
    grasp/release/push, max tilt, time at thrust saturation (0 or 100 %) while flying.

    A thrust command of exactly 0 is motors stopped -- on the ground, whatever a lagging land
    detector still says -- so it never counts as flying (nor as saturated)."""
    tr = to_trace(log, rate)
    tr = dataclasses.replace(tr, flying=tr.flying & ~(tr.thrust == 0.0))
    return compute_metrics(tr, log.phases, trace_events(log.events), None, (0.0, 100.0))

"""The tuning assistant's set-point steps: each one's rise time, overshoot and settling, measured
from the telemetry ring :data:`STEP_SETTLE` s after the step. Loop thread."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..analysis.metrics import step_response
from .telemetry import INDEX, TelemetryRing

STEP_SETTLE = 6.0  # s of response the tuning assistant waits for after a set-point step
AXES = ("x", "y", "z", "yaw")


@dataclass
class StepResult:
    """One tuning-assistant step: the response metrics and the gains in force. ``t`` sim time
    (s); ``start`` / ``end`` the set point before and after (m, or rad for yaw)."""

    axis: str
    t: float
    start: float
    end: float
    rise_s: float | None = None
    overshoot_pct: float | None = None
    settling_s: float | None = None
    gains_changed: dict[str, Any] = field(default_factory=dict)
    done: bool = False


class TuningSteps:
    """This flight's steps, measured as their responses come in; ``notify("step")`` on each."""

    def __init__(self, telemetry: TelemetryRing, notify: Callable[[str], None]) -> None:
        self.telemetry = telemetry
        self._notify = notify
        self.results: list[StepResult] = []

    def clear(self) -> None:
        self.results = []

    def add(self, result: StepResult) -> StepResult:
        self.results.append(result)
        return result

    def finish(self, t: float) -> None:
        """At sim time ``t``: measure every step whose STEP_SETTLE s have passed."""
        for s in self.results:
            if s.done or t < s.t + STEP_SETTLE:
                continue
            rows = self.telemetry.window(STEP_SETTLE + 1.0)
            col = INDEX["yaw"] if s.axis == "yaw" else INDEX[s.axis]
            y = np.unwrap(rows[:, col]) if s.axis == "yaw" else rows[:, col]
            r = step_response(rows[:, 0], y, s.t, s.start, s.end)
            s.rise_s, s.overshoot_pct, s.settling_s, s.done = r["rise_s"], r["overshoot_pct"], r["settling_s"], True
            self._notify("step")

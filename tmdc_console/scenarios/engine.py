"""Run a scenario's phases as a mission: set points from the time and the estimate, and the
events due at each moment. The same engine drives headless runs and the console."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..core.types import AxisMode, Estimate, Setpoint
from .model import Circle, Event, Hover, Land, PhaseRef, Scenario, Step, Takeoff, Velocity

#: After landing, the plan idles this long (s) before it reports done, so the touchdown is recorded.
LANDED_IDLE = 1.0


@dataclass
class PhaseRecord:
    """One phase as it was flown: kind, its index among phases of that kind, start/end (s),
    and the set point it held (for hover: the target z) or reached."""

    kind: str
    index: int
    start: float
    end: float | None = None
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    reached: float | None = None  # first time the vehicle reached this phase's set point


@dataclass
class FlightPlan:
    """The scenario's phases, advanced by :meth:`setpoint` on each controller call."""

    scenario: Scenario
    phases: list[PhaseRecord] = field(default_factory=list)
    done: bool = False

    def __post_init__(self) -> None:
        self._i = -1
        self._sp = Setpoint(p=(0.0, 0.0, 0.0), modes=(AxisMode.POSITION, AxisMode.POSITION, AxisMode.VELOCITY))
        self._landed_at: float | None = None
        self._pending = list(self.scenario.events)
        self._fired: list[tuple[float, Event]] = []
        self._counts: dict[str, int] = {}

    # ---- phases ---------------------------------------------------------------------------
    @property
    def current(self) -> PhaseRecord | None:
        return self.phases[-1] if self.phases else None

    def _start(self, t: float) -> None:
        if self.phases:
            self.phases[-1].end = t
        self._i += 1
        if self._i >= len(self.scenario.phases):
            self.done = True
            return
        ph = self.scenario.phases[self._i]
        n = self._counts.get(ph.kind, 0)
        self._counts[ph.kind] = n + 1
        self.phases.append(PhaseRecord(ph.kind, n, t, target=tuple(self._sp.p)))
        self._phase_t0 = t
        self._phase_held: Setpoint | None = None
        self._phase_p0 = tuple(self._sp.p)
        self._phase_yaw0 = self._sp.yaw

    def setpoint(self, t: float, est: Estimate) -> Setpoint:
        """The set point in force at time t (s); advances phases whose end condition is met."""
        if not self.phases and not self.done:
            self._start(t)
        while not self.done:
            sp = self._phase_setpoint(t, est)
            if sp is not None:
                self._sp = sp
                rec = self.phases[-1]
                if rec.reached is None and rec.kind in ("hover", "step") and abs(est.p[2] - sp.p[2]) < 0.02:
                    rec.reached = t
                return sp
            self._start(t)
        return self._sp

    def _held(self, make) -> Setpoint:  # noqa: ANN001 - a zero-argument Setpoint factory
        """A phase whose set point does not change makes it once (it is immutable)."""
        if self._phase_held is None:
            self._phase_held = make()
        return self._phase_held

    def _phase_setpoint(self, t: float, est: Estimate) -> Setpoint | None:
        """Set point of the current phase, or None when the phase has ended."""
        params = self.scenario.phases[self._i].params
        el = t - self._phase_t0
        x0, y0, z0 = self._phase_p0
        rec = self.phases[-1]
        if isinstance(params, Takeoff):
            if est.p[2] >= params.z - params.handover or el > params.timeout:
                self._sp = Setpoint.hover(params.x, params.y, params.z, params.yaw)
                return None
            rec.target = (params.x, params.y, params.z)
            return self._held(lambda: Setpoint.vertical_velocity(params.vz, params.x, params.y, params.yaw))
        if isinstance(params, Hover):
            if el >= params.duration:
                return None
            rec.target = (params.x, params.y, params.z)
            return self._held(lambda: Setpoint.hover(params.x, params.y, params.z, params.yaw))
        if isinstance(params, Step):
            if el >= params.duration:
                return None
            p = [x0, y0, z0]
            yaw = self._phase_yaw0
            if params.axis == "yaw":
                yaw = params.to if params.to is not None else yaw + params.by
            else:
                i = "xyz".index(params.axis)
                p[i] = params.to if params.to is not None else p[i] + params.by
            rec.target = tuple(p)
            return self._held(lambda: Setpoint(p=p, yaw=yaw))
        if isinstance(params, Circle):
            period = params.period
            if el >= params.laps * period:
                return None
            cx, cy = params.center if params.center is not None else (x0 - params.radius, y0)
            w = 2 * math.pi / period
            ang = w * el
            r = params.radius
            p = (cx + r * math.cos(ang), cy + r * math.sin(ang), params.z)
            v = (-r * w * math.sin(ang), r * w * math.cos(ang), 0.0)
            rec.target = p
            return Setpoint(p=p, v=v, yaw=self._phase_yaw0)
        if isinstance(params, Velocity):
            if el >= params.duration:
                self._sp = Setpoint(p=tuple(est.p), yaw=self._phase_yaw0)  # hold where it stopped
                return None
            return Setpoint(p=(x0, y0, z0), v=params.v, yaw=self._phase_yaw0, modes=(AxisMode.VELOCITY,) * 3)
        if isinstance(params, Land):
            if est.on_ground and self._landed_at is None:
                self._landed_at = t
            if (self._landed_at is not None and t - self._landed_at >= LANDED_IDLE) or el > params.timeout:
                self._sp = Setpoint.vertical_velocity(params.vz, x0, y0, self._phase_yaw0)
                return None
            # keep asking to descend after touchdown: that is what returns the motors to idle
            return self._held(lambda: Setpoint.vertical_velocity(params.vz, x0, y0, self._phase_yaw0))
        raise TypeError(f"unhandled phase {params!r}")  # pragma: no cover - model and engine agree

    # ---- events ---------------------------------------------------------------------------
    def event_time(self, ev: Event) -> float | None:
        """When an event fires (s), or None while its trigger phase has not started."""
        if isinstance(ev.at, PhaseRef):
            for rec in self.phases:
                if rec.kind == ev.at.phase and rec.index == ev.at.index:
                    return rec.start + ev.at.after
            return None
        return float(ev.at)

    def due_events(self, t: float) -> list[Event]:
        """Events whose time has come, each returned once, in file order."""
        due, keep = [], []
        for ev in self._pending:
            te = self.event_time(ev)
            (due if te is not None and te <= t + 1e-9 else keep).append(ev)
        self._pending = keep
        self._fired.extend((t, ev) for ev in due)
        return due

    def record_event(self, t: float, ev: Event) -> None:
        """Log an event applied from outside the file (the console's scenario panel)."""
        self._fired.append((t, ev))

    @property
    def fired(self) -> list[tuple[float, Event]]:
        """(time, event) for every event applied so far."""
        return list(self._fired)

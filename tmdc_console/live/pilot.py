"""The console's interactive flight plan: arm, take off, hover, set points per axis, land.

It has the same interface as a scenario's :class:`~tmdc_console.scenarios.engine.FlightPlan`
(``setpoint``, ``due_events``, ``fired``, ``phases``, ``done``), so the runner does not know
whether a person or a YAML file is flying. All methods are called from the loop thread.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..core.types import AxisMode, Estimate, Setpoint
from ..scenarios.engine import PhaseRecord
from ..scenarios.model import Event
from .script import Script, ScriptEntry

TAKEOFF_VZ = 0.20  # m/s, the paper's take-off
LAND_VZ = -0.10  # m/s, the paper's landing
HANDOVER = 0.2  # m below the target where take-off hands over to position mode (v_z* / Kp_p,z)

STATES = ("disarmed", "armed", "takeoff", "flying", "landing")


@dataclass
class ManualPilot:
    """Set points from the console's buttons; one :class:`PhaseRecord` per flying stretch."""

    state: str = "disarmed"
    target_z: float = 0.5
    modes: list[AxisMode] = field(default_factory=lambda: [AxisMode.POSITION] * 3)
    p: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    v: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    yaw: float = 0.0
    phases: list[PhaseRecord] = field(default_factory=list)
    done: bool = False
    #: called with a short description each time the person changes a set point (take-off,
    #: hover, land, an axis, yaw): the session puts it on its event timeline
    on_setpoint: Callable[[str], None] | None = None
    #: where each command is written down, with the sim time it was applied (a replay's source)
    script: Script | None = None

    def __post_init__(self) -> None:
        self._fired: list[tuple[float, Event]] = []
        self._counts: dict[str, int] = {}
        self._sp: Setpoint | None = None
        self._landed_at: float | None = None
        self._t = 0.0
        self._est: Estimate | None = None

    # ---- commands (loop thread) -------------------------------------------------------------
    @property
    def armed(self) -> bool:
        return self.state != "disarmed"

    def _log(self, what: str, **args: Any) -> None:
        if self.script is not None:
            self.script.append(ScriptEntry(self._t, what, args))

    def arm(self) -> None:
        self._log("arm")
        if self.state == "disarmed":
            self._enter("armed")

    def disarm(self) -> None:
        """Motors off. In the air this is the kill switch: the vehicle falls."""
        self._log("disarm")
        self._enter("disarmed")

    def takeoff(self, z: float = 0.5) -> None:
        if not math.isfinite(z) or not 0.05 <= z <= 3.0:
            raise ValueError(f"take-off height must be 0.05 .. 3.0 m, got {z!r}")
        if self.state == "disarmed":
            raise ValueError("arm first: the vehicle is disarmed")
        self._log("takeoff", z=z)
        self.target_z = z
        x, y = self._here()[:2]
        self.p = [x, y, z]
        self.v = [0.0, 0.0, 0.0]
        self.modes = [AxisMode.POSITION] * 3
        self._enter("takeoff")

    def hover(self) -> None:
        """Hold the current position (position mode on every axis)."""
        if self.state in ("disarmed", "armed"):
            raise ValueError("take off first: the vehicle is on the ground")
        self._log("hover")
        self.p = list(self._here())
        self.v = [0.0, 0.0, 0.0]
        self.modes = [AxisMode.POSITION] * 3
        self._enter("flying")

    def land(self) -> None:
        if self.state in ("disarmed", "armed"):
            return
        self._log("land")
        self.p = list(self._here())
        self._enter("landing")

    def set_axis(self, axis: str, mode: str, value: float) -> None:
        """Position set point (m) or velocity set point (m/s) on one axis (x, y, z)."""
        if axis not in ("x", "y", "z"):
            raise ValueError(f"axis must be x, y or z, got {axis!r}")
        if not math.isfinite(value):
            raise ValueError(f"{axis} set point must be a finite number, got {value!r}")
        if self.state not in ("flying", "takeoff"):
            raise ValueError("set points apply in flight: take off first")
        i = "xyz".index(axis)
        m = AxisMode(mode)
        was = self.modes[i]
        if m is AxisMode.POSITION:
            lim = (0.05, 3.0) if axis == "z" else (-3.5, 3.5)
            if not lim[0] <= value <= lim[1]:
                raise ValueError(f"{axis} position must be {lim[0]} .. {lim[1]} m, got {value}")
            self.p[i], self.v[i] = value, 0.0
        else:
            if abs(value) > 1.0:
                raise ValueError(f"{axis} velocity must be within +-1.0 m/s, got {value}")
            self.v[i] = value
            self.p[i] = float(self._here()[i])
        self._log("set_axis", axis=axis, mode=m.value, value=value)  # refused above: nothing to replay
        self.modes[i] = m
        if self.state == "takeoff":
            self.state = "flying"
        self._new_phase("step" if m is AxisMode.POSITION else "velocity")
        what = f"{axis}* = {value:g} m" if m is AxisMode.POSITION else f"v{axis}* = {value:g} m/s"
        self._said(what + (f" ({m.value} mode)" if was is not m else ""))

    def set_yaw(self, yaw: float) -> None:
        if not math.isfinite(yaw):
            raise ValueError(f"yaw set point must be a finite number, got {yaw!r}")
        self._log("set_yaw", yaw=yaw)
        self.yaw = math.remainder(yaw, 2 * math.pi)
        self._sp = None
        self._said(f"yaw* {math.degrees(self.yaw):.0f} deg")

    def step(self, axis: str, delta: float) -> tuple[float, float]:
        """A set-point step for the tuning assistant; returns (from, to)."""
        if axis == "yaw":
            before = self.yaw
            self.set_yaw(self.yaw + delta)
            return before, self.yaw
        i = "xyz".index(axis)
        before = self.p[i] if self.modes[i] is AxisMode.POSITION else float(self._here()[i])
        self.set_axis(axis, "position", before + delta)
        return before, before + delta

    # ---- the FlightPlan interface ------------------------------------------------------------
    def setpoint(self, t: float, est: Estimate) -> Setpoint:
        self._t, self._est = t, est
        if self.state == "takeoff" and est.p[2] >= self.target_z - HANDOVER:
            self._enter("flying", "take-off: hand-over to position hold")
        if self.state == "landing" and est.on_ground:
            self._landed_at = self._landed_at if self._landed_at is not None else t
            if t - self._landed_at > 1.0:
                self._enter("armed")  # touched down: back to idle, still armed
        rec = self.phases[-1] if self.phases else None
        if rec is not None and rec.reached is None and rec.kind in ("hover", "step") and abs(est.p[2] - self.p[2]) < 0.02:
            rec.reached = t
        if self._sp is None:
            self._sp = self._make_setpoint()
        return self._sp

    def due_events(self, t: float) -> list[Event]:
        return []

    def record_event(self, t: float, ev: Event) -> None:
        """Events injected from the console count as fired events for the metrics."""
        self._fired.append((t, ev))

    @property
    def fired(self) -> list[tuple[float, Event]]:
        return list(self._fired)

    # ---- internals ---------------------------------------------------------------------------
    def _here(self) -> tuple[float, float, float]:
        if self._est is None:
            return (0.0, 0.0, 0.0)
        return tuple(float(x) for x in self._est.p)  # type: ignore[return-value]

    def _make_setpoint(self) -> Setpoint:
        x, y, z = self.p
        if self.state in ("disarmed", "armed"):
            # on the ground: ask to stay down, which keeps the controller at idle thrust
            return Setpoint.vertical_velocity(LAND_VZ, x, y, self.yaw)
        if self.state == "takeoff":
            return Setpoint.vertical_velocity(TAKEOFF_VZ, x, y, self.yaw)
        if self.state == "landing":
            return Setpoint.vertical_velocity(LAND_VZ, x, y, self.yaw)
        return Setpoint(p=self.p, v=self.v, yaw=self.yaw, modes=tuple(self.modes))

    def _enter(self, state: str, why: str | None = None) -> None:
        self.state = state
        self._sp = None
        self._landed_at = None
        kind = {"takeoff": "takeoff", "flying": "hover", "landing": "land"}.get(state)
        if kind:
            self._new_phase(kind)
            self._said(why or {"takeoff": f"take off to {self.target_z:g} m", "hover": "hover here", "land": "land"}[kind])
        elif self.phases and self.phases[-1].end is None:
            self.phases[-1].end = self._t

    def _said(self, what: str) -> None:
        if self.on_setpoint is not None:
            self.on_setpoint(what)

    def _new_phase(self, kind: str) -> None:
        self._sp = None
        if self.phases and self.phases[-1].end is None:
            self.phases[-1].end = self._t
        n = self._counts.get(kind, 0)
        self._counts[kind] = n + 1
        self.phases.append(PhaseRecord(kind, n, self._t, target=tuple(self.p)))

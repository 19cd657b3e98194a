"""The flight's timeline (disturbances and tuning actions, each with its response), the live
metrics and the tuning assistant's steps. Times on the sim clock (s); ``t_flight`` / ``flight_t``
the same instant counted from the latest arming; lengths m (world ENU)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field

from .common import Body, Number


class GainsInForce(Body):
    """The gains flying at an event, as the A/B comparison matches them."""

    preset: str = Field(description="the controller preset")
    profile: str | None = Field(description="the profile they were loaded from; null for none")
    edited: int = Field(description="how many of the profile's gains were edited since it was loaded")
    off_paper: dict[str, Any] = Field(description="every gain off the paper's table: dotted key -> value")


class TimelineEvent(Body):
    """One event and its response: live while its window is open, then frozen."""

    kind: str = Field(
        description="a disturbance (grasp, release, push, fan, gusts, battery, rates, sensor), a tuning action "
        "(gains, preset, profile, setpoint), or kill, error"
    )
    t: Number = Field(description="when it happened (s, sim clock)")
    t_flight: Number | None = Field(description="the same, in s since the latest arming; null before one")
    params: dict[str, Any] = Field(description="the event's parameters (as in a scenario file, or what a tuning action changed)")
    label: str = Field(description="a short label for the plots")
    open: bool = Field(description="its response is still being measured")
    closed_at: Number | None = Field(description="when its window closed (s, sim clock); null while open")
    closed_by: str | None = Field(description="what closed it: recovered, the next event, the flight's end, or the window's 20 s")
    in_flight: bool | None = Field(description="the vehicle was flying in position hold when it happened; null until measured")
    peak_z: Number | None = Field(description="largest |z - z*| after it (m)")
    peak_z_signed: Number | None = Field(description="that offset with its sign (m, z up)")
    peak_xy: Number | None = Field(description="largest horizontal distance from the set point after it (m)")
    recovery_z_s: Number | None = Field(description="s after it until z was back within 2 cm for 1 s (s)")
    recovery_xy_s: Number | None = Field(description="s after it until x, y were back within 2 cm for 1 s (s)")
    recovered: bool = Field(description="back within 2 cm on every axis")
    gains: GainsInForce | None = Field(description="the gains flying when it happened (for a gain change: after it)")
    tuning: bool = Field(description="a tuning action (gains, preset, profile, setpoint), not a disturbance")


class InjectedEvent(Body):
    """POST /api/scenario/events: the event as applied."""

    kind: str = Field(description="the event's kind")
    t: Number = Field(description="when it was applied (s, sim clock)")
    params: dict[str, Any] = Field(description="its parameters, validated and with their defaults filled in (SI units, ENU)")


class StepResult(Body):
    """A tuning-assistant step: the set point before and after, and the response measured 6 s later."""

    axis: Literal["x", "y", "z", "yaw"] = Field(description="the axis stepped")
    t: Number = Field(description="when (s, sim clock)")
    start: Number = Field(description="set point before (m, or rad for yaw; world ENU)")
    end: Number = Field(description="set point after (m, or rad for yaw; world ENU)")
    rise_s: Number | None = Field(description="10-90 % rise time (s); null until measured, or never reached")
    overshoot_pct: Number | None = Field(description="overshoot past the new set point (% of the step)")
    settling_s: Number | None = Field(description="time to stay within the settling band (s)")
    gains_changed: dict[str, Any] = Field(description="the gains off the paper's table during the step, by dotted key")
    done: bool = Field(description="measured (6 s have passed)")


class LiveMetrics(Body):
    """RMSE over the last ``window_s`` s in position hold, this flight's events and the last tuning
    steps. All but ``window_s`` are left out until the telemetry holds two rows; the events only
    once there are some."""

    window_s: Number = Field(description="the RMSE window (s)")
    rmse_x: Number | None = Field(
        None, description="RMSE of x - x* in position hold over the window (m); null with too few samples"
    )
    rmse_y: Number | None = Field(None, description="RMSE of y - y* (m)")
    rmse_z: Number | None = Field(None, description="RMSE of z - z* (m)")
    max_tilt_deg: Number | None = Field(None, description="largest tilt over the window (deg); null when not flying")
    last_event: TimelineEvent | None = Field(None, description="the newest event")
    events: list[TimelineEvent] | None = Field(None, description="the newest 12 events, oldest first")
    flight_t: Number | None = Field(None, description="s since the latest arming at the newest row (s)")
    steps: list[StepResult] | None = Field(None, description="the last 6 tuning steps")

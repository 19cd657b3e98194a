"""The A/B comparison: kept references, the one shown as A, how it is lined up with the live
flight B, the two side by side, and a flight log loaded as A."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field

from .common import Body, Number


class ActiveReference(Body):
    name: str = Field(description="the reference's name")
    kind: str = Field(description="flight (a kept flight) or log (an imported flight log)")
    label: str = Field(description="one line saying what it is")
    meta: dict[str, Any] = Field(
        description="a kept flight: kept, flight_started (local times), recording, scenario, vehicle, preset, "
        "presets_flown, gains_changed, armed_at and sim_t (s, sim clock); a log: file, path"
    )


class KeptReference(Body):
    name: str = Field(description="the reference's name")
    kind: str = Field(description="flight or log")
    meta: dict[str, Any] = Field(description="as for the active one")


class References(Body):
    """The reference shown as A and those kept (newest first)."""

    active: ActiveReference | None = Field(description="A; null when none is shown")
    align: str = Field(description="'flight time' (both since arming) or 'last event' (A's newest disturbance on B's)")
    offset: Number = Field(description="s added to A's time (s)")
    kept: list[KeptReference] = Field(description="kept references, newest first (under logs/references/)")


class AbRow(Body):
    metric: str = Field(description="what is compared, with its unit, e.g. 'RMSE z (m), same 10 s of flight time'")
    A: Number | None = Field(description="A's value; null when A has none")
    B: Number | None = Field(description="B's (the live flight's) value; null when it has none")
    delta: Number | None = Field(description="B - A, in the row's unit; null unless both have a value")
    better: Literal["A", "B", "same"] | None = Field(
        description="the side with the lower value ('same' within 5 %); null unless both have a value"
    )
    note: str | None = Field(None, description="only when B's value is not comparable: why (e.g. flown under other gains)")


class AbWindows(Body):
    """The span of flight time each side's RMSE and tilt rows cover (s since arming)."""

    A: list[Number] | None = Field(description="[start, end] on A's flight time (s); null before B is armed")
    B: list[Number] | None = Field(description="[start, end] on B's flight time (s); null before B is armed")


class AbMetrics(Body):
    """A and B side by side, like with like."""

    A: str | None = Field(description="what A is; null without a reference")
    A_kind: str | None = Field(description="flight or log; null without a reference")
    A_name: str | None = Field(description="A's name; null without a reference")
    B: str = Field(description="what B, the live flight, is")
    align: str = Field(description="'flight time' or 'last event'")
    shift_s: Number = Field(description="s subtracted from B's flight time to read A (s)")
    aligned: str = Field(description="how A was lined up, in words ('' without a reference)")
    windows: AbWindows = Field(description="the flight-time span the RMSE and tilt rows compare on each side")
    rows: list[AbRow] = Field(
        description="RMSE x, y, z and max tilt over the same window, then for each kind of disturbance both have: "
        "peak z, recovery, peak xy of A's newest against B's newest flown under the gains in force"
    )


class Overlay(Body):
    """The flight log loaded as A."""

    name: str = Field(description="the log's file or folder name")
    path: str = Field(description="where it is (server path, under logs/)")
    summary: dict[str, Any] = Field(
        description="what the importer found: file, format, clock, duration_s (s), messages, roles (topic, type, samples, "
        "rate_hz per signal), phases (kind, start_s, end_s, target m ENU, reached_s), ..."
    )
    metrics: dict[str, Any] = Field(description="the log's metrics (RMSE m, peaks m, recoveries s), as for a headless flight")
    offset: Number = Field(description="s added to the log's time on the plots (s)")


class UploadedLog(Body):
    """A flight log uploaded into the logs folder."""

    name: str = Field(description="the file's name in logs/uploads (a number added if the name was taken)")
    path: str = Field(description="where it is, relative to logs/ (what POST /api/logs/overlay takes)")
    bytes: int = Field(description="its size (bytes)")


class SimulatedBeside(Body):
    """The log under review flown again in the simulator, on the console's vehicle and preset
    (what the Logs tab's "Fly this in the simulator" shows, without its picture)."""

    vehicle: str = Field(description="the vehicle file flown")
    controller: str = Field(description="the controller preset flown")
    problems: list[str] = Field(description="why the comparison does not hold; empty when it does")
    offset_s: Number = Field(description="log time = sim time + this (s)")
    residuals: dict[str, dict[str, Number]] = Field(
        description="per signal, log - sim: rmse, mean, max_abs (m, m/s, %, rad by signal) and the samples compared"
    )
    coverage: Number = Field(description="share of the log's airborne time compared (0..1)")
    notes: list[str] = Field(description="what was assumed or left out")

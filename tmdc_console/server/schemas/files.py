"""Telemetry rows, recorded flights, sweeps and auto-tunes, their specs and the console's jobs."""

from __future__ import annotations

from typing import Any

from pydantic import Field

from .common import Body, Number


class TelemetryRows(Body):
    seq: int = Field(description="the newest row's sequence number: pass it as since= for the next rows")
    fields: list[str] = Field(
        description="the name of each column (t in s sim clock; x, y, z m world ENU; angles deg or rad; ...)"
    )
    rows: list[list[Number | None]] = Field(
        description="rows, oldest first, one value per field (6 decimals); null for NaN or inf"
    )


class Recording(Body):
    """A recorded flight under logs/."""

    name: str = Field(description="the run's folder name (the download's name)")
    path: str = Field(description="the run's folder (server path)")
    mcap: str | None = Field(description="its MCAP file (server path); null when none was written")
    size_mb: Number = Field(description="size of the recording folder (MB, 10^6 bytes)")
    complete: bool = Field(description="closed properly (metadata.yaml written)")
    live: bool = Field(description="being written right now")
    recovered: bool = Field(description="recovered after a console that was killed left it unfinished")
    recovered_note: str | None = Field(description="what the recovery did; null when not recovered")
    stopped_note: str | None = Field(description="why it ended before the flight did (a full disk); null otherwise")
    mtime: Number = Field(description="last change of the folder (s since the Unix epoch)")


class SweepResult(Body):
    """A finished (or unfinished) sweep or auto-tune under logs/."""

    kind: str = Field(description="sweep or autotune")
    name: str = Field(description="its name")
    folder: str = Field(description="its folder (server path)")
    summary: str = Field(description="one line: what it found, or how far it got")
    images: list[str] = Field(description="its PNG figures, relative to the folder (GET .../figure/{image})")


class SweepSpec(Body):
    """A shipped sweep or auto-tune spec."""

    kind: str = Field(description="sweep or autotune")
    name: str = Field(description="its name")
    path: str = Field(description="its file (server path)")
    description: str = Field(description="what it explores")
    runs: int = Field(description="how many flights it plans")


class Job(Body):
    """A sweep or auto-tune started from the console."""

    id: int = Field(description="the job's number (DELETE /api/sweeps/jobs/{id} cancels it)")
    kind: str = Field(description="sweep or autotune")
    name: str = Field(description="the spec's name")
    state: str = Field(description="running, finished, failed or cancelled")
    done: int = Field(description="runs finished")
    total: int = Field(description="runs planned")
    stage: str = Field(description="what is running now")
    elapsed_s: Number = Field(description="time since it started, or its run time once ended (s, to 0.1 s)")
    out: str = Field(description="its output folder (server path)")
    error: str | None = Field(description="the last line it printed, when it failed; null otherwise")
    best: dict[str, Any] | None = Field(
        None,
        description="an auto-tune's best trial so far: trial (from 0), cost, params (gain key -> value), crashes; "
        "its gains are in best_so_far.yaml in the job's folder (POST /api/sweeps/jobs/{id}/load-best)",
    )

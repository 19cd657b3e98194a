"""GET /api/session (the status, :mod:`tmdc_console.live.status`, with the newest gain change), the
KILL answer, the pilot's set points and what a link command answers."""

from __future__ import annotations

from typing import Literal

from pydantic import ConfigDict, Field

from ...live.status import KillRecord, LinkStatus, Status
from .common import Body, Number


class GainChange(Body):
    """The newest gain change and when it took effect (wall clocks in s since the Unix epoch)."""

    keys: list[str] = Field(description="dotted gain keys changed")
    requested_wall: Number = Field(description="when the request was made (s, wall clock)")
    received_wall: Number = Field(description="when the loop took it (s, wall clock)")
    note: str = Field(description="who changed them: api, reset, undo, a profile, a slider gesture, ...")
    applied_tick_wall: Number | None = Field(description="wall clock of the first tick flown with them (s); null until then")
    applied_sim_t: Number | None = Field(None, description="sim time of that tick (s); only once applied")


class SessionState(Status):
    """GET /api/session: the status and the newest gain change."""

    last_gain_change: GainChange | None = Field(description="the newest gain change; null before any")


class Setpoint(Body):
    """The manual pilot's set point: per axis x, y, z (world ENU)."""

    modes: list[Literal["position", "velocity"]] = Field(description="x, y, z: held in position or in velocity")
    p: list[Number] = Field(description="position set point x, y, z (m, world ENU)")
    v: list[Number] = Field(description="velocity set point x, y, z (m/s, world ENU)")
    yaw: Number = Field(description="heading set point (rad, ENU: 0 along x, counter-clockwise)")


class PilotAnswer(Body):
    """What a flight command leaves: the pilot's state and set point."""

    flight: str = Field(description="the pilot's state: disarmed, armed, takeoff, flying, landing, ...")
    setpoint: Setpoint = Field(description="the set point now in force")


class KillAnswer(Body):
    """The KILL's answer (the pilot's own state follows on the loop's next pass)."""

    flight: Literal["disarmed"] = Field(description="always disarmed")
    motors: Literal["off"] = Field(description="always off")
    killed: KillRecord = Field(description="the kill record")
    link: LinkStatus | None = Field(description="the link's status; null in simulation")


class PresetAnswer(Body):
    preset: str = Field(description="the controller preset now in force")


class PlantAnswer(Body):
    """PUT /api/link: what the console now flies."""

    plant: str = Field(description="simulation or mavlink")
    link: LinkStatus | None = Field(description="the link's status; null in simulation")


class NoLink(Body):
    """PUT /api/link/dry_run and POST /api/link/reconnect answer the link's status, or an empty
    object when the console flies the simulator (the command then did nothing)."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"maxProperties": 0})


class Reproduction(Body):
    """A simulated flight written as a replay file."""

    path: str = Field(
        description="the replay file (server path): vehicle, seed, starting gains and every command, with its sim time"
    )
    command: str = Field(description="the shell command that flies it again headless, tick for tick")
    seed: int | None = Field(description="the flight's noise seed")
    t: Number = Field(description="sim time the replay runs to (s)")

"""Scenario files (YAML in ``sim/scenarios/``): flight phases plus timed or triggered events.

A scenario is data: the same file and seed give the same run, so two controllers can be
compared on exactly the same disturbance. Layout::

    name: push_hover
    description: ...
    vehicle: paper_quad          # optional (the CLI's --vehicle wins)
    workspace: open              # open | constrained | {kind: ..., ceiling: ..., wall_clearance: ...}
    seed: 0
    phases:
      - takeoff: {z: 0.5}        # x, y position mode; v_z* = 0.2 m/s until z >= 0.5
      - hover: {z: 0.5, duration: 20}
      - land: {}                 # v_z* = -0.10 m/s until the land detector says landed
    events:
      - at: {phase: hover, after: 8}     # or at: 12.5 (s from the start)
        push: {force: [0, 0, -15], duration: 0.3}

Units SI, world frame ENU/FLU; payload offsets in body FLU coordinates. Every number is
checked finite and in range when the file is read (and when the console applies an event),
with the key named in the error: nothing a file says can put a NaN into the physics or a
flight that never ends.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from ..datafiles import describe_validation, read_yaml, resolve_data_file

SCENARIO_DIR = Path(__file__).resolve().parent.parent.parent / "sim" / "scenarios"

#: The longest a phase, a timeout, an event's time or a whole scenario may be (s of simulated
#: flight): an hour, three battery packs. A scenario always ends.
MAX_DURATION = 3600.0
POS_LIMIT = 10.0  #: m, any horizontal position or centre (the simulator's box is +-4 m)
VEL_LIMIT = 10.0  #: m/s, per axis
YAW_LIMIT = 2 * math.pi  #: rad, a heading or a yaw step
FORCE_LIMIT = 200.0  #: N per axis of a push (the paper's is 15 N)
OFFSET_LIMIT = 2.0  #: m per body axis of a payload's centre

Vec3 = tuple[float, float, float]
Position = Annotated[float, Field(ge=-POS_LIMIT, le=POS_LIMIT)]
Heading = Annotated[float, Field(ge=-YAW_LIMIT, le=YAW_LIMIT)]
Seconds = Annotated[float, Field(gt=0, le=MAX_DURATION)]
Velocity3 = tuple[
    Annotated[float, Field(ge=-VEL_LIMIT, le=VEL_LIMIT)],
    Annotated[float, Field(ge=-VEL_LIMIT, le=VEL_LIMIT)],
    Annotated[float, Field(ge=-VEL_LIMIT, le=VEL_LIMIT)],
]
Force3 = tuple[
    Annotated[float, Field(ge=-FORCE_LIMIT, le=FORCE_LIMIT)],
    Annotated[float, Field(ge=-FORCE_LIMIT, le=FORCE_LIMIT)],
    Annotated[float, Field(ge=-FORCE_LIMIT, le=FORCE_LIMIT)],
]
Offset3 = tuple[
    Annotated[float, Field(ge=-OFFSET_LIMIT, le=OFFSET_LIMIT)],
    Annotated[float, Field(ge=-OFFSET_LIMIT, le=OFFSET_LIMIT)],
    Annotated[float, Field(ge=-OFFSET_LIMIT, le=OFFSET_LIMIT)],
]
Centre2 = tuple[Position, Position]


class ScenarioError(ValueError):
    """A scenario file was refused; the message names the file, the key and what is wrong."""


class _M(BaseModel):
    # allow_inf_nan=False: NaN and +-inf are refused in every float field, tuples included
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


# ---- phases -------------------------------------------------------------------------------
class Takeoff(_M):
    """x, y position mode at (x, y); z velocity mode at ``vz`` until z >= ``z - handover``, then
    hover at z.

    ``handover`` (m) is where position mode takes over: at vz / Kp_p,z (0.2 m with the paper's
    Kp_p,z = 1.0) the position loop asks for exactly the climb rate, so v* does not step and
    the vehicle eases into the hover instead of overshooting it.
    """

    z: float = Field(0.5, gt=0, le=3.0)
    vz: float = Field(0.20, gt=0, le=2.0)
    handover: float = Field(0.2, ge=0, le=2.0)
    x: Position = 0.0
    y: Position = 0.0
    yaw: Heading = 0.0
    timeout: Seconds = 30.0


class Hover(_M):
    """Position mode on all axes for ``duration`` s."""

    z: float = Field(0.5, ge=0, le=3.0)
    x: Position = 0.0
    y: Position = 0.0
    yaw: Heading = 0.0
    duration: Seconds = 10.0


class Step(_M):
    """A set-point step on one axis (position, or yaw in rad), held for ``duration`` s."""

    axis: Literal["x", "y", "z", "yaw"]
    by: float | None = Field(None, ge=-2 * POS_LIMIT, le=2 * POS_LIMIT)
    to: float | None = Field(None, ge=-POS_LIMIT, le=POS_LIMIT)
    duration: Seconds = 5.0

    @model_validator(mode="after")
    def _one(self) -> Step:
        if (self.by is None) == (self.to is None):
            raise ValueError("give exactly one of 'by' (relative) or 'to' (absolute)")
        if self.axis == "yaw" and abs(self.by if self.by is not None else self.to) > YAW_LIMIT:
            raise ValueError(f"a yaw step must be within +-{YAW_LIMIT:.4g} rad")
        if self.axis == "z" and self.to is not None and not 0.0 <= self.to <= 3.0:
            raise ValueError(f"'to' on z must be 0 .. 3 m, got {self.to}")
        return self


class Circle(_M):
    """Position set points on a horizontal circle with velocity feed-forward, counter-clockwise.

    Without ``center`` the circle starts where the vehicle's set point is (center = start - (radius, 0)).
    """

    radius: float = Field(0.7, gt=0, le=5.0)
    period: float = Field(20.0, gt=1.0, le=MAX_DURATION)
    laps: float = Field(1.0, gt=0, le=1000.0)
    z: float = Field(0.5, gt=0, le=3.0)
    center: Centre2 | None = None

    @model_validator(mode="after")
    def _bounded(self) -> Circle:
        if self.laps * self.period > MAX_DURATION:
            raise ValueError(f"laps x period is {self.laps * self.period:g} s, longer than {MAX_DURATION:g} s")
        return self


class Velocity(_M):
    """Velocity mode on all axes (visual servoing, a planner): v* (m/s, world) for ``duration`` s."""

    v: Velocity3
    duration: Seconds = 2.0


class Land(_M):
    """x, y position mode; z velocity mode at ``vz`` (< 0) until landed. Slower than 0.05 m/s,
    the land detector sees the touchdown only once the controller's thrust has wound down
    (:mod:`tmdc_console.estimation.land_detector`)."""

    vz: float = Field(-0.10, lt=0, ge=-2.0)
    timeout: Seconds = 30.0


PHASES: dict[str, type[_M]] = {
    "takeoff": Takeoff,
    "hover": Hover,
    "step": Step,
    "circle": Circle,
    "velocity": Velocity,
    "land": Land,
}


# ---- events -------------------------------------------------------------------------------
class Grasp(_M):
    """Attach a payload: ``mass`` kg with its centre at ``offset`` (m, body) or at a named place."""

    mass: float = Field(gt=0, le=20.0)
    offset: Offset3 | None = None
    where: Literal["centre", "jaw"] | None = None
    name: str = Field("payload", min_length=1, max_length=64)
    size: float = Field(0.08, gt=0, le=1.0)

    @model_validator(mode="after")
    def _place(self) -> Grasp:
        if (self.offset is None) == (self.where is None):
            raise ValueError("give exactly one of 'offset' (body coordinates, m) or 'where' (centre | jaw)")
        return self


class Release(_M):
    name: str | None = Field(None, min_length=1, max_length=64)


class PushEvent(_M):
    """``force`` N (world ENU) on the vehicle's centre of mass for ``duration`` s."""

    force: Force3 = (0.0, 0.0, -15.0)
    duration: float = Field(0.3, gt=0, le=60.0)


class FanEvent(_M):
    enabled: bool = True  # not "on": YAML 1.1 reads a bare on as the boolean true
    strength: float = Field(10.0, ge=0, le=200.0)
    turbulence: float = Field(2.0, ge=0, le=100.0)
    center: Centre2 = (0.0, 0.0)
    radius: float = Field(0.6, gt=0, le=10.0)


class Gusts(_M):
    rms: float = Field(0.4, ge=0, le=50.0, description="N per horizontal axis")
    tau: float = Field(0.5, gt=0, le=60.0, description="correlation time (s)")


class BatteryEvent(_M):
    """A named battery state, or a thrust factor in (0, 1] for the same command."""

    level: Literal["full", "half", "aged"] | Annotated[float, Field(gt=0, le=1.0)]


class RatesEvent(_M):
    """Scale every declared controller rate and jitter its execution times (uniform +- ms)."""

    scale: float = Field(1.0, gt=0.05, le=5.0)
    jitter_ms: float = Field(0.0, ge=0, le=50.0)


class SensorEvent(_M):
    latency: float | None = Field(None, ge=0, le=1.0, description="position latency (s)")
    dropout: float | None = Field(None, gt=0, le=600.0, description="lose position fixes for this long (s)")
    vibration: float | None = Field(
        None, ge=0, le=50.0, description="rotor vibration on the accelerometer (m/s^2 peak per rotor at hover thrust)"
    )


EVENTS: dict[str, type[_M]] = {
    "grasp": Grasp,
    "release": Release,
    "push": PushEvent,
    "fan": FanEvent,
    "gusts": Gusts,
    "battery": BatteryEvent,
    "rates": RatesEvent,
    "sensor": SensorEvent,
}


class PhaseRef(_M):
    """Trigger: ``after`` s after the start of the ``index``-th phase named ``phase``."""

    phase: str
    after: float = Field(0.0, ge=0, le=MAX_DURATION)
    index: int = Field(0, ge=0, description="which occurrence of that phase (0 = first)")

    @field_validator("phase")
    @classmethod
    def _known(cls, v: str) -> str:
        if v not in PHASES:
            raise ValueError(f"unknown phase {v!r}; phases are {', '.join(PHASES)}")
        return v


class Event(_M):
    at: float | PhaseRef
    kind: str
    params: Any

    @property
    def label(self) -> str:
        return self.kind


class Phase(_M):
    kind: str
    params: Any


class Workspace(_M):
    kind: Literal["open", "constrained"] = "open"
    ceiling: float = Field(2.5, gt=0.5, le=50.0)
    wall_clearance: float = Field(0.10, gt=0, le=5.0)


class Scenario(_M):
    name: str
    description: str = ""
    vehicle: str | None = None
    workspace: Workspace = Workspace()
    seed: int = Field(0, ge=0, le=2**32 - 1)
    duration: float | None = Field(None, gt=0, le=MAX_DURATION)
    phases: list[Phase]
    events: list[Event] = []
    source: str = Field("", exclude=True)

    @property
    def nominal_duration(self) -> float:
        """The flight's length (s) from its phases' nominal durations (take-off and landing at
        their climb rates, capped by their timeouts), or ``duration`` when it is given."""
        if self.duration:
            return self.duration
        total = 0.0
        for ph in self.phases:
            prm = ph.params
            if ph.kind == "takeoff":
                total += min(prm.z / prm.vz + 4.0, prm.timeout)
            elif ph.kind == "land":
                total += min(0.5 / abs(prm.vz) + 2.0, prm.timeout)
            elif ph.kind == "circle":
                total += prm.laps * prm.period
            else:
                total += getattr(prm, "duration", 0.0)
        return max(total, 1.0)


def _one_key(item: Any, table: dict[str, type[_M]], where: str, extra: tuple[str, ...] = ()) -> tuple[str, Any]:
    if not isinstance(item, dict):
        raise ScenarioError(f"{where}: expected a mapping like {{{next(iter(table))}: {{...}}}}, got {item!r}")
    keys = [k for k in item if k not in extra]
    if len(keys) != 1:
        raise ScenarioError(f"{where}: expected exactly one of {', '.join(table)}, got {', '.join(keys) or 'nothing'}")
    kind = keys[0]
    if kind not in table:
        raise ScenarioError(f"{where}: unknown {'event' if extra else 'phase'} {kind!r}; known: {', '.join(table)}")
    body = item[kind] if item[kind] is not None else {}
    if not isinstance(body, dict):
        raise ScenarioError(f"{where}.{kind}: expected a mapping of parameters, got {body!r}")
    bad = [k for k in body if not isinstance(k, str)]
    if bad:
        raise ScenarioError(
            f"{where}.{kind}: parameter names must be text, got {bad!r} (YAML reads bare on/off/yes/no as booleans)"
        )
    try:
        return kind, table[kind](**body)
    except ValidationError as exc:
        raise ScenarioError(f"{where}.{kind}: {describe_validation(exc)}") from None


def scenario_from_mapping(data: Any, source: str = "<scenario>") -> Scenario:
    """Validate a parsed scenario, naming ``source`` and the offending key in any error."""
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: a scenario must be a mapping, got {type(data).__name__}")
    data = dict(data)
    for req in ("name", "phases"):
        if req not in data:
            raise ScenarioError(f"{source}: missing required key '{req}'")
    raw_phases = data.pop("phases")
    if not isinstance(raw_phases, list) or not raw_phases:
        raise ScenarioError(f"{source}: phases: expected a non-empty list")
    phases = []
    for i, item in enumerate(raw_phases):
        kind, params = _one_key(item, PHASES, f"{source}: phases[{i}]")
        phases.append(Phase(kind=kind, params=params))
    events = []
    raw_events = data.pop("events", None) or []
    if not isinstance(raw_events, list):
        raise ScenarioError(f"{source}: events: expected a list")
    for i, item in enumerate(raw_events):
        where = f"{source}: events[{i}]"
        if not isinstance(item, dict) or "at" not in item:
            raise ScenarioError(f"{where}: missing 'at' (seconds from the start, or {{phase: NAME, after: SECONDS}})")
        kind, params = _one_key(item, EVENTS, where, extra=("at",))
        at = item["at"]
        try:
            at = PhaseRef(**at) if isinstance(at, dict) else float(at)
        except (ValidationError, TypeError, ValueError) as exc:
            detail = (
                describe_validation(exc)
                if isinstance(exc, ValidationError)
                else f"expected seconds or {{phase, after}}, got {at!r}"
            )
            raise ScenarioError(f"{where}.at: {detail}") from None
        if isinstance(at, float) and not 0 <= at <= MAX_DURATION:
            raise ScenarioError(f"{where}.at: must be a time of 0 .. {MAX_DURATION:g} s, got {at}")
        if isinstance(at, PhaseRef):
            count = sum(1 for p in phases if p.kind == at.phase)
            if at.index >= count:
                raise ScenarioError(
                    f"{where}.at: the scenario has {count} '{at.phase}' phase(s), index {at.index} does not exist"
                )
        events.append(Event(at=at, kind=kind, params=params))
    ws = data.pop("workspace", "open")
    try:
        workspace = Workspace(kind=ws) if isinstance(ws, str) else Workspace(**ws)
    except (ValidationError, TypeError) as exc:
        detail = describe_validation(exc) if isinstance(exc, ValidationError) else str(exc)
        raise ScenarioError(f"{source}: workspace: {detail}") from None
    try:
        sc = Scenario(**data, workspace=workspace, phases=phases, events=events, source=source)
    except ValidationError as exc:
        raise ScenarioError(f"{source}: {describe_validation(exc)}") from None
    if sc.nominal_duration > MAX_DURATION:
        raise ScenarioError(
            f"{source}: phases: the flight would last {sc.nominal_duration:.0f} s, longer than {MAX_DURATION:g} s "
            "(shorten its phases, or give 'duration')"
        )
    return sc


def resolve_scenario_path(name_or_path: str | Path) -> Path:
    """A path as given, or a name looked up in ``sim/scenarios/`` (with or without .yaml)."""
    return resolve_data_file(name_or_path, SCENARIO_DIR, "scenario", ScenarioError)


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Read and validate a scenario file (a path, or a name in ``sim/scenarios/``)."""
    path = resolve_scenario_path(name_or_path)
    return scenario_from_mapping(read_yaml(path, ScenarioError), str(path))

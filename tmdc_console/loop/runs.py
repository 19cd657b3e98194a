"""The one interface the live session flies: a :class:`Run` -- the simulator or a vehicle on a
MAVLink link -- and what each kind can do.

Everything the session does differently for a kind of plant is asked of the run (what it can
do, :class:`Capabilities`) or done by it (arm, KILL, the safe state, what the 3D view shows):
nothing above this interface checks which kind it has. A new kind of plant is a class that
implements :class:`Run`, and a branch in :func:`tmdc_console.live.run_factory.open_run`.

It sits below both the live session (``tmdc_console.live``) and the link (``tmdc_console.hil``):
the simulator's run lives with the session, the link's run with the link, and the headless HIL
flight (``tmdc-console hil fly``) drives the same link run the console does.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple, Protocol

from ..analysis.metrics import Trace
from ..core import Gains
from ..core.types import Command, Estimate, Setpoint
from ..plants.base import TruthState
from ..scenarios.engine import PhaseRecord
from ..scenarios.model import Event

if TYPE_CHECKING:  # annotations only: the link and the recorder import this module's neighbours
    from ..hil.status import LinkStatus
    from ..recording import Recorder


@dataclass(frozen=True)
class Capabilities:
    """What a kind of run can do; the session and the UI read these, never the run's type."""

    #: "simulation" or "mavlink" (the status's ``plant`` field)
    kind: str
    #: the session paces ticks to the wall clock (a simulation); False: the vehicle's state
    #: stream clocks them and the run waits for it (:meth:`Run.wait_tick`)
    paced: bool
    #: the flight can be paused and single-stepped
    can_pause: bool
    #: the speeds it flies at (x real time)
    speeds: tuple[float, ...]
    #: scenario files fly it (a link flies the console's manual controls only)
    scenarios: bool
    #: its set points stream to a vehicle: a stuck loop means they stopped (the failsafe follows)
    streams_setpoints: bool
    #: its port opens once: the old run closes before a new one opens
    exclusive: bool
    #: arming moves a real vehicle: it needs the user's explicit confirmation, before take-off
    confirm_arm: bool
    #: it writes down every command it is given (``script``), so a replay flies it again exactly
    replayable: bool


class PayloadView(NamedTuple):
    """What a scene shows of a payload."""

    name: str
    mass: float  #: kg
    offset: tuple[float, float, float]  #: m, body FLU
    size: float  #: m, the box's edge


class Conditions(NamedTuple):
    """What else decides a flight besides its commands; None where the plant has no such thing."""

    seed: int | None  #: the simulated flight's noise seed
    battery: float | None  #: thrust for the same command, 1 = a full battery


@dataclass(frozen=True)
class FanView:
    """The fan a scene draws: on, centre (m, world EN), radius (m)."""

    on: bool
    center: tuple[float, float]
    radius: float


class Plan(Protocol):
    """What produces a run's set points and timed events: a scenario's
    :class:`~tmdc_console.scenarios.engine.FlightPlan` or the console's pilot."""

    #: the phases flown so far, the one in force last
    phases: list[PhaseRecord]

    def setpoint(self, t: float, est: Estimate) -> Setpoint:
        """The set point in force at ``t`` (s); may advance the plan."""

    def due_events(self, t: float) -> list[Event]:
        """Scheduled events due at ``t`` (s), each returned once."""

    def record_event(self, t: float, ev: Event) -> None:
        """An event injected from outside the plan, counted as fired at ``t`` (s)."""


class Run(Protocol):
    """One flight the live session steps, tick by tick, on its loop thread."""

    caps: Capabilities
    #: what produces set points: the console's pilot, or a scenario's flight plan
    plan: Plan
    #: the stage of the step running now ("" between steps), for fault reports
    stage: str
    last_step_dt: float
    last_command: Command | None
    last_estimate: Estimate | None
    last_setpoint: Setpoint | None
    #: why the recording stopped early, or None
    recorder_error: str | None
    on_event: Callable[[float, Event], None] | None
    on_fault: Callable[[float, str, str], None] | None

    @property
    def time(self) -> float:
        """The plant's clock (s)."""

    @property
    def finished(self) -> bool:
        """A scenario's plan is done (or the vehicle crashed)."""

    @property
    def crash_reason(self) -> str | None:
        """Why the vehicle crashed, or None."""

    def step(self) -> Command:
        """One controller call: estimate, set point, command out."""

    def wait_tick(self, timeout: float) -> bool:
        """An unpaced run: wait up to ``timeout`` s for the vehicle's next state; True if it came."""

    def view(self) -> TruthState:
        """What the console shows: the truth where there is one, else the estimate."""

    def payloads(self) -> tuple[PayloadView, ...]:
        """Payloads carried now."""

    def fan(self) -> FanView | None:
        """The fan, if the plant has one."""

    def set_motors(self, armed: bool) -> None:
        """Loop thread, kill lock held: the motors may turn (the simulator's flight controller)."""

    def motors_on(self, pilot_armed: bool) -> bool:
        """Whether the motors turn, given the console's pilot armed or not (never after a crash)."""

    def arm(self, confirm: bool) -> None:
        """Arm the vehicle itself (a link's arming sequence); ValueError if refused."""

    def disarm(self) -> None:
        """Disarm the vehicle itself."""

    def kill(self) -> None:
        """Motors off now, from any thread (raises if it could not be sent)."""

    def in_safe_state(self, killed: bool) -> bool:
        """Motors off (``killed``) or nothing streaming."""

    def to_safe_state(self, reason: str) -> bool:
        """The plant's own safe state (a link's failsafe: set points stop, the vehicle lands);
        False when its safe state is KILL, which the caller then applies."""

    def refuse_switch(self) -> str | None:
        """Why the plant cannot be swapped now (a vehicle armed), or None."""

    def link_status(self) -> LinkStatus | None:
        """The link's state, or None without one."""

    def conditions(self) -> Conditions:
        """What else decides the flight (seed, battery)."""

    def live_recorder(self) -> Recorder | None:
        """The recorder writing this flight now (None: not recording, or it stopped)."""

    def set_dry_run(self, on: bool) -> None:
        """A link: stop (or start) sending commands; ValueError elsewhere."""

    def reconnect(self) -> None:
        """A link: open the connection again; ValueError elsewhere."""

    def set_gains(self, gains: Gains) -> None:
        """Apply gains between ticks (bumpless); GainError leaves them as they were."""

    def set_preset(self, preset: str) -> None: ...

    def inject(self, ev: Event) -> None:
        """Apply an event now; ValueError if this plant cannot."""

    def trace(self) -> Trace: ...

    def close(self) -> None: ...

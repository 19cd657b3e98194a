"""The simulator as a :class:`~tmdc_console.loop.runs.Run`: a :class:`SimRun` (PyBullet plant,
the controller, the recorder) with what the live session asks of any plant."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..core import Gains
from ..hil.status import LinkStatus
from ..loop.runner import SimRun
from ..loop.runs import Capabilities, Conditions, FanView, PayloadView
from ..plants.base import TruthState
from ..recording import Recorder
from ..scenarios.model import Event, Scenario
from ..vehicle import VehicleSpec
from .pilot import ManualPilot
from .script import Script, ScriptEntry

SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0)

CAPS = Capabilities(
    kind="simulation",
    paced=True,
    can_pause=True,
    speeds=SPEEDS,
    scenarios=True,
    streams_setpoints=False,
    exclusive=False,
    confirm_arm=False,
    replayable=True,
)


class ConsoleSimRun(SimRun):
    """A simulated flight flown by the console: its motors are the flight controller's arming,
    its safe state is KILL, and it has no link."""

    caps = CAPS

    @classmethod
    def build(
        cls,
        scenario: Scenario,
        manual: bool,
        vehicle: VehicleSpec,
        preset: str,
        gains: Gains,
        seed: int,
        folder: Path | None,
        run_info: dict[str, Any],
        pilot: ManualPilot,
        trace_window: float,
    ) -> ConsoleSimRun:
        """Fly ``scenario`` (its plan, or the ``pilot`` when ``manual``), recording into
        ``folder``/recording unless it is None."""
        recorder = Recorder(folder / "recording", run_info) if folder is not None else None
        try:
            run = cls(
                scenario,
                vehicle,
                preset,
                gains,
                seed=seed,
                recorder=recorder,
                plan=pilot if manual else None,
                trace_window=trace_window,
            )
        except BaseException:
            if recorder is not None:
                recorder.close()
            raise
        run.start_preset, run.start_gains = preset, gains
        run.script = pilot.script = []  # one list: the pilot's commands and the run's, in the order applied
        return run

    #: every command applied to this flight, in order (see .script): what a replay flies
    script: Script
    start_preset: str
    start_gains: Gains

    def _log(self, what: str, **args: Any) -> None:
        self.script.append(ScriptEntry(self.plant.time, what, args))

    def set_gains(self, gains: Gains) -> None:
        super().set_gains(gains)  # a refusal raises first: nothing is written down
        self._log("gains", off_paper={k: v for k, (_, v) in gains.diff().items()})

    def set_preset(self, preset: str) -> None:
        super().set_preset(preset)
        self._log("preset", preset=preset)

    def inject(self, ev: Event) -> None:
        super().inject(ev)
        self._log("event", kind=ev.kind, params=ev.params.model_dump(mode="json"))

    # ---- the Run surface beyond SimRun's -------------------------------------------------------
    @property
    def time(self) -> float:
        return self.plant.time

    @property
    def crash_reason(self) -> str | None:
        crash = self.plant.crash
        return crash.reason if crash is not None else None

    def wait_tick(self, timeout: float) -> bool:
        return True  # paced by the session, never waits for a plant

    def view(self) -> TruthState:
        return self.plant.truth()

    def payloads(self) -> tuple[PayloadView, ...]:
        return tuple(
            PayloadView(pl.name, pl.mass, tuple(float(x) for x in pl.offset), pl.size) for pl in self.plant.payloads.values()
        )

    def fan(self) -> FanView | None:
        fan = self.plant.fan
        return None if fan is None else FanView(on=fan.on, center=tuple(fan.center), radius=fan.radius)

    def set_motors(self, armed: bool) -> None:
        self.plant.fc.armed = armed

    def motors_on(self, pilot_armed: bool) -> bool:
        return self.plant.crash is None and bool(self.plant.fc.armed)

    def arm(self, confirm: bool) -> None:
        """The simulator arms with the pilot: nothing to ask of a vehicle."""

    def disarm(self) -> None:
        """The simulator disarms with the pilot."""

    def kill(self) -> None:
        self.plant.fc.armed = False  # the motors stop on the next physics step
        self._log("kill")

    def in_safe_state(self, killed: bool) -> bool:
        return killed

    def to_safe_state(self, reason: str) -> bool:
        return False  # the simulator's safe state is KILL

    def refuse_switch(self) -> str | None:
        return None

    def link_status(self) -> LinkStatus | None:
        return None

    def conditions(self) -> Conditions:
        return Conditions(seed=int(self.seed), battery=round(float(self.plant.battery_factor), 4))

    def live_recorder(self) -> Recorder | None:
        return self.recorder

    def set_dry_run(self, on: bool) -> None:
        raise ValueError("dry run applies to a MAVLink link; the simulator cannot hurt anybody")

    def reconnect(self) -> None:
        raise ValueError("reconnect applies to a MAVLink link")

"""A synthetic run: what a simulator would hand the Recorder, plus what the reader must return."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tmdc_console.core import AxisMode, Command, Estimate, Gains, Setpoint
from tmdc_console.core.types import Diagnostics
from tmdc_console.plants.base import TruthState
from tmdc_console.recording import Recorder
from tmdc_console.vehicle import load_vehicle

RATE = 80.0
RUN_INFO = {"version": "0.1.0", "git_commit": "056b8fd", "vehicle": "x500", "scenario": "hover", "seed": 7, "controller": "tmdc"}
EVENTS = [
    (0.5, "takeoff", {"vz": 0.4}),
    (1.25, "push", {"force": [1.0, 0.0, -2.5], "duration": 0.1}),
    (2.0, "preset", {"to": "da"}),
]


def _unit(q: np.ndarray) -> np.ndarray:
    return q / np.linalg.norm(q)


@dataclass
class Run:
    """All inputs of the run, kept for comparison with what is read back."""

    steps: int
    t: np.ndarray = field(init=False)
    truth: list[TruthState] = field(default_factory=list)
    estimate: list[Estimate] = field(default_factory=list)
    setpoint: list[Setpoint] = field(default_factory=list)
    command: list[Command] = field(default_factory=list)
    preset: list[str] = field(default_factory=list)
    imu: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    gains: list[tuple[float, str, Gains]] = field(default_factory=list)

    def __post_init__(self) -> None:
        rng = np.random.default_rng(42)
        self.t = np.arange(self.steps) / RATE
        for i, t in enumerate(self.t):
            r = rng.normal(size=(10, 3))
            self.truth.append(
                TruthState(
                    t,
                    p=r[0],
                    v=r[1],
                    a=r[2],
                    quat=_unit(rng.normal(size=4)),
                    omega=r[3],
                    rotor_thrust=8.0 + rng.normal(size=4),
                    mass=3.4 if t < 1.0 else 3.9,  # a payload is picked up
                    contact="ground" if t < 0.5 else "",
                )
            )
            rpy = rng.uniform(-1.0, 1.0, size=3) * (0.5, 0.5, 3.0)
            self.estimate.append(
                Estimate(t, p=r[4], v=r[5], a=r[6], roll=rpy[0], pitch=rpy[1], yaw=rpy[2], omega=r[7], on_ground=t < 0.5)
            )
            if t < 1.5:
                self.setpoint.append(Setpoint.hover(x=r[8][0], y=r[8][1], z=0.5, yaw=float(rpy[2])))
            else:
                self.setpoint.append(Setpoint.vertical_velocity(-0.3, x=1.0, yaw=-2.0))
            ticked = frozenset({"thrust"} | ({"vel"} if i % 3 == 0 else set()) | ({"pos", "yaw"} if i % 8 == 0 else set()))
            diag = Diagnostics(r[9], r[8], r[2], float(rng.normal()), 40.0 + i * 0.01, ticked)
            self.command.append(
                Command(t, 45.0 + float(rng.normal()), float(rpy[0]) / 5, float(rpy[1]) / 5, float(rng.normal()), diag)
            )
            self.preset.append("tmdc" if t < 2.0 else "da")
            self.imu.append((rng.normal(size=3) + (0, 0, 9.81), rng.normal(size=3)))
        self.gains = [
            (0.0, "tmdc", Gains()),
            (1.0, "tmdc", Gains.from_flat({"tmaf.alpha_z": 0.45, "options.d_on_measurement": False})),
        ]
        self.gains.append((2.0, "da", self.gains[-1][2]))

    def record(
        self,
        path: Path,
        stop_after: int | None = None,
        exc: type[BaseException] = RuntimeError,
        combined: bool = False,
        **kwargs: object,
    ) -> Recorder:
        """Write the run; with ``stop_after``, raise ``exc`` in the loop after that many steps.
        combined: each step's truth, estimate, set point and command in one Recorder.call."""
        with Recorder(path, RUN_INFO, **kwargs) as rec:
            rec.model(0.0, load_vehicle("paper_quad"))
            gains = list(self.gains)
            events = list(EVENTS)
            for i, t in enumerate(self.t):
                if stop_after is not None and i == stop_after:
                    raise exc("simulated crash in the loop")
                while gains and gains[0][0] <= t:
                    tg, preset, g = gains.pop(0)
                    rec.gains(tg, g, preset)
                while events and events[0][0] <= t:
                    rec.event(*events.pop(0))
                if combined:
                    rec.call(self.truth[i], self.estimate[i], self.setpoint[i], self.command[i], self.preset[i])
                    rec.imu(t, *self.imu[i])
                    continue
                rec.truth(self.truth[i])
                rec.estimate(self.estimate[i])
                rec.imu(t, *self.imu[i])
                rec.setpoint(t, self.setpoint[i])
                rec.command(self.command[i], self.preset[i])
        return rec


def modes_of(sp: Setpoint) -> list[str]:
    return [AxisMode(m).value for m in sp.modes]

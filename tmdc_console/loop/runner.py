"""The loop that owns time: plant <-> controller, scenario events, recording.

A run calls the controller at the fastest declared loop rate (the TMAF rate by default) --
like a companion computer woken by each IMU sample -- optionally with execution jitter; the
controller's own clocks decide which loops tick. Between calls the plant advances (physics,
flight controller, sensors, EKF). Everything random comes from the seed.

A step goes through the stages named in :data:`STAGES`; :attr:`SimRun.stage` says which one
is running, so a supervisor can say where a fault (or a stuck step) happened. A scheduled event
the run cannot apply, and a recorder that fails, are faults the run survives when it has an
``on_fault`` handler (the console): the event is skipped, the recording stops, the flight goes
on. Without a handler (headless runs) they raise, as before.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.metrics import Metrics, Trace, TraceRow, compute_metrics
from ..core import Controller, GainError, Gains, make_controller
from ..core.types import AxisMode, Command, Estimate, Setpoint
from ..plants.pybullet_plant import PyBulletPlant, PyBulletWorld, Workspace
from ..scenarios.engine import FlightPlan
from ..scenarios.model import Event, Scenario, ScenarioError
from ..vehicle import VehicleSpec
from .trace_window import TraceWindow

#: the stages of one step, in order ("plant" again at the end: the command goes out)
STAGES = ("plant", "scenario", "controller", "recorder")
RATE_KEYS = ("pos_hz", "vel_hz", "thrust_hz", "yaw_hz")


@dataclass
class RunResult:
    """What a finished run hands back: metrics, the sampled trace, and where files went."""

    metrics: Metrics
    trace: Trace
    plan: FlightPlan
    out_dir: Path | None = None
    files: dict[str, Path] = field(default_factory=dict)


def apply_event(ev: Event, plant: PyBulletPlant, run: SimRun | None = None) -> None:
    """Carry out one scenario event on the plant (and on the run, for rate changes)."""
    p = ev.params
    kind = ev.kind
    if kind == "grasp":
        offset = p.offset
        if offset is None:
            spec = plant.spec
            if p.where == "jaw":
                if spec.gripper is None:
                    raise ValueError("a 'jaw' grasp needs a vehicle with a gripper")
                offset = spec.gripper.jaw
            else:  # centre: hanging below the frame's centre
                offset = (0.0, 0.0, -0.25)
        plant.grasp(p.name, p.mass, offset, p.size)
    elif kind == "release":
        plant.release(p.name)
    elif kind == "push":
        plant.push(p.force, p.duration)
    elif kind == "fan":
        plant.set_fan(p.enabled, p.strength, p.turbulence, p.center, p.radius)
    elif kind == "gusts":
        plant.set_gusts(p.rms, p.tau)
    elif kind == "battery":
        plant.set_battery(p.level)
    elif kind == "sensor":
        plant.set_sensor(latency=p.latency, dropout=p.dropout, vibration=p.vibration)
    elif kind == "rates":
        if run is None:
            raise ValueError("rate events need a run")
        run.set_rates(p.scale, p.jitter_ms)
    else:  # pragma: no cover - the model refuses unknown kinds
        raise ValueError(f"unknown event {kind!r}")


def trace_row(t: float, p: Any, v: Any, rpy: Any, est: Estimate, sp: Setpoint, cmd: Command, phase: int) -> TraceRow:
    """The trace's row of one controller call at ``t`` (s): the pose shown (``p``, ``v``,
    ``rpy``: truth, or the estimate on hardware; m, m/s, rad, world ENU), the estimate, set
    point and command, and the index of the plan's phase in force."""
    mx, my, mz = sp.modes
    pos = AxisMode.POSITION
    d = cmd.diag
    # positional (a NamedTuple built by keyword costs more, on every call of every run): in
    # TraceRow's field order, which a test holds to Trace's
    return TraceRow(
        t,
        p,
        v,
        rpy,
        sp.p.copy(),
        sp.yaw,
        (mx is pos, my is pos, mz is pos),
        cmd.thrust,
        d.gamma,
        d.d_gamma,
        float(d.e_a[2]),
        est.p.copy(),
        phase,
        not est.on_ground,
    )


def scaled_rates(gains: Gains, scale: float) -> Gains:
    """``gains`` with every declared loop rate times ``scale`` (a rates event). Raises
    :class:`GainError` naming the rate that would leave its range, and by how much."""
    if scale == 1.0:
        return gains
    r = gains.rates
    try:
        return gains.with_updates({f"rates.{k}": getattr(r, k) * scale for k in RATE_KEYS})
    except GainError as exc:
        name = (exc.key or "").removeprefix("rates.")
        was = getattr(r, name, None)
        detail = f" takes {exc.key} from {was:g} to {was * scale:.3g} Hz" if was is not None else ""
        raise GainError(f"a rate scale of {scale:g}{detail}: {exc}", exc.key) from None


def check_scenario(scenario: Scenario, vehicle: VehicleSpec, gains: Gains) -> None:
    """Refuse, before take-off, a scenario whose events cannot be applied to this vehicle with
    these gains (a rate scale that takes a loop rate out of its range, a jaw grasp without a
    gripper). Raises :class:`ScenarioError` naming the event."""
    for i, ev in enumerate(scenario.events):
        where = f"{scenario.source or scenario.name}: events[{i}].{ev.kind}"
        if ev.kind == "rates":
            try:
                scaled_rates(gains, ev.params.scale)
            except GainError as exc:
                raise ScenarioError(f"{where}: scale: {exc}") from None
        elif ev.kind == "grasp" and ev.params.where == "jaw" and vehicle.gripper is None:
            raise ScenarioError(f"{where}: where: a 'jaw' grasp needs a vehicle with a gripper ({vehicle.name} has none)")


def expected_duration(scenario: Scenario) -> float:
    """A guess of a scenario's simulated length (s) from its phases' nominal durations
    (progress bars; the benchmark schedules the longest runs first by it)."""
    return scenario.nominal_duration


class SimRun:
    """One simulated flight of a scenario with one controller. Step it, or :meth:`run` it."""

    def __init__(
        self,
        scenario: Scenario,
        vehicle: VehicleSpec,
        preset: str = "tmdc",
        gains: Gains | None = None,
        seed: int | None = None,
        recorder: Any | None = None,
        plan: Any | None = None,
        trace_window: float | None = None,
        world: PyBulletWorld | None = None,
    ) -> None:
        """``trace_window``: keep only the last that many seconds of the trace (a console
        flight that may never end); None keeps the whole flight (metrics need it).
        ``world``: a PyBullet world shared with other runs (a sweep's batch); None: its own."""
        check_scenario(scenario, vehicle, gains or Gains())
        self.scenario = scenario
        self.vehicle = vehicle
        self.seed = scenario.seed if seed is None else seed
        ws = scenario.workspace
        self.plant = PyBulletPlant(
            vehicle, Workspace(kind=ws.kind, ceiling=ws.ceiling, wall_clearance=ws.wall_clearance), seed=self.seed, world=world
        )
        self.base_gains = gains or Gains()
        self.controller: Controller = make_controller(preset, self.base_gains)
        self.preset = preset
        #: what produces set points and timed events: the scenario's plan, or the console's pilot
        self.plan = plan if plan is not None else FlightPlan(scenario)
        self.recorder = recorder
        self.rate_scale = 1.0
        self.jitter_s = 0.0
        ss = np.random.SeedSequence([self.seed, 7])
        self._jitter_rng = np.random.default_rng(ss)
        self._call_k = 0
        self._t_grid = 0.0
        self._rows: list[tuple] | TraceWindow = [] if trace_window is None else TraceWindow(trace_window)
        self.last_step_dt = 0.0
        self.last_command: Command | None = None
        self.last_estimate: Estimate | None = None
        self.last_setpoint: Setpoint | None = None
        self.on_event: Callable[[float, Event], None] | None = None
        #: ``on_fault(t, stage, message)`` for a fault the run survives (a scheduled event refused, the
        #: recorder failing); None: such faults raise
        self.on_fault: Callable[[float, str, str], None] | None = None
        #: the stage of :data:`STAGES` running now ("" between steps)
        self.stage = ""
        #: why the recording stopped early (the recorder failed), or None
        self.recorder_error: str | None = None
        if recorder is not None:
            recorder.model(0.0, vehicle)
            recorder.gains(0.0, self.controller.gains, preset)

    # ---- controls -----------------------------------------------------------------------
    @property
    def call_period(self) -> float:
        r = self.controller.gains.rates
        return 1.0 / max(r.pos_hz, r.vel_hz, r.thrust_hz, r.yaw_hz)

    def set_rates(self, scale: float, jitter_ms: float) -> None:
        """Scale every declared loop rate of the controller and jitter its execution. Refused
        (GainError, nothing changed) when a scaled rate would leave its range."""
        g = scaled_rates(self.base_gains, scale)
        self.rate_scale, self.jitter_s = scale, jitter_ms / 1000.0
        self.controller.set_gains(g)
        self._record("gains", self.plant.time, g, self.preset)

    def set_gains(self, gains: Gains) -> None:
        """Apply new gains between ticks (bumpless, under the rate scale in force) and record
        them. Refused (GainError, nothing changed) when a scaled rate would leave its range."""
        g = scaled_rates(gains, self.rate_scale)
        self.base_gains = gains
        self.controller.set_gains(g)
        self._record("gains", self.plant.time, g, self.preset)

    def set_preset(self, preset: str) -> None:
        self.controller.set_preset(preset)
        self.preset = preset
        self._record("gains", self.plant.time, self.controller.gains, preset)

    def inject(self, ev: Event) -> None:
        """Apply an event now (from the console), recorded like a scheduled one."""
        apply_event(ev, self.plant, self)
        self.plan.record_event(self.plant.time, ev)
        self._log_event(self.plant.time, ev)

    def _log_event(self, t: float, ev: Event) -> None:
        self._record("event", t, ev.kind, ev.params.model_dump())
        if self.on_event is not None:
            self.on_event(t, ev)

    def _record(self, what: str, *args: Any) -> None:
        """One write to the recorder (if any); a failure stops the recording (see on_fault)."""
        rec = self.recorder
        if rec is None:
            return
        try:
            getattr(rec, what)(*args)
        except Exception as exc:
            if self.on_fault is None:
                raise
            self._recorder_failed(exc)

    def _recorder_failed(self, exc: Exception) -> None:
        """Stop recording after the recorder raised: what it wrote is closed and kept; writing on
        into a recorder in an unknown state could damage it."""
        rec, self.recorder = self.recorder, None
        self.recorder_error = f"{type(exc).__name__}: {exc}"
        try:
            rec.close()
        except Exception:  # noqa: BLE001 - already failing; the first error is the one reported
            pass
        kept = getattr(rec, "kept_until", None)
        if kept is not None:
            self.recorder_error += f"; the file is closed and holds the flight up to t = {kept:.1f} s"
        if self.on_fault is not None:
            self.on_fault(self.plant.time, "recorder", f"the recording stopped: {self.recorder_error}")

    def _apply_scheduled(self, t: float, ev: Event) -> None:
        """A scheduled event; refused (its parameters do not fit the state) is a fault the run
        survives when it has a handler: the event is skipped and reported."""
        try:
            apply_event(ev, self.plant, self)
        except ValueError as exc:  # GainError included
            if self.on_fault is None:
                raise
            self.on_fault(t, "scenario", f"{ev.kind} event at {t:.2f} s refused: {exc}")
            return
        self._log_event(t, ev)

    # ---- stepping -----------------------------------------------------------------------
    @property
    def finished(self) -> bool:
        end = self.scenario.duration
        return bool(self.plant.crash) or self.plan.done or (end is not None and self.plant.time >= end)

    def step(self) -> Command:
        """Advance to the next controller call, run it, hand the command to the plant."""
        self.begin_step()
        self.plant.advance(self._t_call)
        return self.finish_step()

    def begin_step(self) -> int:
        """The next controller call's time on the call grid (with jitter): physics steps to it.
        :meth:`step` is this, the plant's advance, then :meth:`finish_step`; a sweep's batch
        advances several runs' plants together in between."""
        self._call_k += 1
        self._t_grid += self.call_period
        t_call = self._t_grid
        if self.jitter_s > 0:
            t_call += float(self._jitter_rng.uniform(-self.jitter_s, self.jitter_s))
        t_call = max(t_call, self.plant.time + self.plant.dt)
        self._t_before, self._t_call = self.plant.time, t_call
        self.stage = "plant"
        return self.plant.steps_until(t_call)

    def finish_step(self) -> Command:
        """The controller call at the plant's time: estimate, set point, events, command."""
        self.stage = "plant"
        self.last_step_dt = self.plant.time - self._t_before
        t = self.plant.time
        est = self.plant.estimate()
        self.stage = "scenario"
        sp = self.plan.setpoint(t, est)
        for ev in self.plan.due_events(t):
            self._apply_scheduled(t, ev)
        self.stage = "controller"
        cmd = self.controller.update(est, sp)
        self.stage = "plant"
        self.plant.command(cmd)
        self.last_command, self.last_estimate, self.last_setpoint = cmd, est, sp
        self._sample(t, est, sp, cmd)
        self.stage = ""
        return cmd

    def _sample(self, t: float, est: Estimate, sp: Setpoint, cmd: Command) -> None:
        pl = self.plant
        rec = self.recorder
        if rec is not None:
            tr = pl.truth(arrays=False)
            p, v, rpy = tr.p, tr.v, tr.rpy
        else:
            p, v, rpy = pl.truth_pose()
        self._rows.append(trace_row(t, p, v, rpy, est, sp, cmd, len(self.plan.phases) - 1))
        if rec is not None:
            self.stage = "recorder"
            imu = pl.drain_imu()
            try:
                rec.call(tr, est, sp, cmd, self.preset)
                for t_imu, acc, gyro in imu:
                    rec.imu(t_imu, acc, gyro)
            except Exception as exc:
                if self.on_fault is None:
                    raise
                self._recorder_failed(exc)
        else:
            pl.drain_imu()

    def trace(self) -> Trace:
        rows = self._rows
        return rows.trace() if isinstance(rows, TraceWindow) else Trace.from_rows(rows)

    def metrics(self, trace: Trace | None = None) -> Metrics:
        """The run's metrics, from ``trace`` if the caller has already built it."""
        lim = self.controller.gains.limits
        trace = self.trace() if trace is None else trace
        return compute_metrics(trace, self.plan.phases, self.plan.fired, self.plant.crash, (lim.thrust_min, lim.thrust_max))

    def run(self, progress: Callable[[float, float], None] | None = None, max_time: float = 600.0) -> RunResult:
        """Fly until the plan is done, the scenario's duration passes, or a crash.

        progress(t, expected_total) is called about ten times per simulated second.
        """
        expected = self.expected_duration()
        next_report = 0.0
        while not self.finished and self.plant.time < max_time:
            self.step()
            if progress is not None and self.plant.time >= next_report:
                progress(self.plant.time, expected)
                next_report = self.plant.time + 0.1
        if progress is not None:
            progress(self.plant.time, expected)
        if self.plan.phases and self.plan.phases[-1].end is None:
            self.plan.phases[-1].end = self.plant.time
        trace = self.trace()
        return RunResult(self.metrics(trace), trace, self.plan)

    def expected_duration(self) -> float:
        """A guess of the run length (s) for progress bars: the phases' nominal durations."""
        return expected_duration(self.scenario)

    def close(self) -> None:
        self.plant.close()
        if self.recorder is not None:
            self.recorder.close()

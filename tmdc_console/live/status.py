"""The live session's status: what ``Session.status`` holds (rebuilt ten times a second on the
loop thread) and what ``GET /api/session`` and every session command answer. Times on the sim
clock (s), heights m in world ENU (z up).

The session builds these with ``model_construct`` (no validation on the loop thread: a status
that cannot be built must never count as a fault of the flight); the web server validates them
on the way out as it does every response."""

from __future__ import annotations

import statistics
from typing import TYPE_CHECKING, Literal

import numpy as np
from pydantic import Field

from ..hil.status import LinkStatus as LinkSnapshot
from ..records import Body, Number

if TYPE_CHECKING:
    from .session import Session


class Failsafe(Body):
    t: Number = Field(description="when streaming stopped (s, plant clock)")
    kind: str = Field(description="link_loss, stale_state, geofence, vehicle_mode, vehicle_disarmed or kill")
    reason: str = Field(description="one line: why")


class LinkStatus(Body):
    """A MAVLink link's snapshot. Rates in Hz (1-s window), times in s, latencies in ms."""

    state: Literal["connecting", "connected", "arming", "armed", "failsafe", "killed", "closed"] = Field(
        description="the console's side of the link session"
    )
    dry_run: bool = Field(description="true: set points are computed but nothing leaves")
    url: str = Field(description="the link URL in use")
    link_ok: bool = Field(description="state and heartbeats arriving within their timeouts")
    vehicle_seen: bool = Field(description="a HEARTBEAT from the vehicle has arrived")
    vehicle_armed: bool = Field(description="the vehicle says it is armed")
    vehicle_mode: str = Field(description="PX4 mode name from HEARTBEAT (e.g. OFFBOARD, AUTO.LAND)")
    base_mode: int = Field(description="HEARTBEAT base_mode bits")
    custom_mode: int = Field(description="HEARTBEAT custom_mode")
    system_status: int = Field(description="HEARTBEAT system_status (MAV_STATE)")
    landed_state: str = Field(description="EXTENDED_SYS_STATE landed state")
    arm_step: str = Field(description='what an arming sequence waits for ("" when not arming)')
    rates_in: dict[str, Number] = Field(description="messages received per s, by message name (Hz)")
    rates_out: dict[str, Number] = Field(description="messages sent per s, by message name (Hz)")
    setpoint_rate: Number = Field(description="SET_ATTITUDE_TARGET sent per s; would-send per s in dry run (Hz)")
    setpoints_sent: int = Field(description="set points sent since the link opened")
    would_send: int = Field(description="set points computed but not sent (dry run or not armed)")
    held: int = Field(description="set points blocked by a safety check (stale state, non-finite, failsafe)")
    clipped: int = Field(description="set points changed by the thrust/tilt/yaw-rate limits")
    rtt_ms: Number | None = Field(description="TIMESYNC round trip, median of the last 20 (ms); null before one")
    latency_ms: dict[str, Number] = Field(description="state arrival -> set point out: median, p99, max (ms) and n")
    dropped: int = Field(description="MAVLink sequence gaps (lost frames) from the vehicle")
    peer: str = Field(description='the vehicle the link is locked to (address, system, component); "" before the lock')
    strangers: int = Field(description="frames dropped because they were not the peer's")
    last_stranger: str = Field(description='the address of the latest of them ("" when none)')
    clock_jumps: int = Field(description="jumps of the vehicle's clock the state streams followed (reboot, glitch)")
    rejected: dict[str, int] = Field(
        description="frames/samples refused, by reason: signature, bad data, stale, out_of_order, ..."
    )
    state_age: Number | None = Field(description="s since the newest accepted state sample (s)")
    last_failsafe: Failsafe | None = Field(description="the latest failsafe, if any")
    last_error: str = Field(description='the latest link error ("" when none)')
    signing: bool = Field(description="MAVLink 2 message signing in use")
    signing_note: str = Field(description='"" on a signed link; else what that means and how to sign')
    statustext: str = Field(description="the vehicle's latest STATUSTEXT")
    time: Number = Field(description="plant clock of the snapshot (s)")


class KillRecord(Body):
    t: Number = Field(description="sim time of the KILL (s)")
    wall: Number = Field(description="wall clock of the KILL (s since the Unix epoch)")
    reason: str = Field(description="who or what killed the motors")
    error: str | None = Field(None, description="only when the forced disarm could not be sent to the plant: why")


class Fault(Body):
    t: Number = Field(description="sim time of the fault (s)")
    wall: Number = Field(description="wall clock (s since the Unix epoch)")
    stage: str = Field(description="the loop stage that raised (a control stage, telemetry, loop, ...)")
    error: str = Field(description="exception type and message")


class SafeState(Body):
    t: Number = Field(description="sim time the safe state was entered (s)")
    wall: Number = Field(description="wall clock (s since the Unix epoch)")
    reason: str = Field(description="why")


class LoopView(Body):
    """The control loop's health."""

    state: Literal["running", "stuck", "restarted"] = Field(description="running, stuck (no beat for 0.5 s) or restarted")
    cycles: int = Field(description="loop passes since the start")
    faults: int = Field(description="faults the loop survived (count)")
    last_fault: Fault | None = Field(description="the newest of them")
    restarts: int = Field(description="times the supervisor restarted a dead loop")
    note: str = Field(description='the supervisor\'s latest note ("" when none)')
    safe_state: SafeState | None = Field(description="the safe state the flight is in, if any")
    stuck_s: Number | None = Field(None, description="only while stuck: s without a beat (s)")
    stage: str | None = Field(None, description="only while stuck: the stage it is stuck in")


class Status(Body):
    """The live session. Times on the sim clock (s); heights m, world ENU (z up)."""

    t: Number = Field(description="sim clock (s, to the ms)")
    flight_t: Number | None = Field(description="s since the latest arming (s); null before the first")
    armed_at: Number | None = Field(description="sim time of the latest arming (s); null before the first")
    speed: Number = Field(description="wall-clock pacing factor (x1 real time)")
    paused: bool = Field(description="the simulation is paused (single steps only)")
    preset: str = Field(description="the controller preset in force (tmdc, tmaf-gt, da, mi, px4-hte)")
    vehicle: str = Field(description="the vehicle file flown")
    scenario: str = Field(description="the scenario flown, or 'manual'")
    flight: str = Field(
        description="a manual flight's pilot state (disarmed, armed, takeoff, flying, landing, ...); "
        "'scenario' while a scenario flies, 'done' when it has finished"
    )
    armed: bool = Field(description="armed, not killed, not crashed")
    crash: str | None = Field(description="why the vehicle crashed; null when it has not")
    z: Number = Field(description="height of the vehicle (m, world ENU, z up)")
    plant: str = Field(description="simulation, or mavlink for a vehicle on a link")
    thrust: Number = Field(description="collective thrust commanded (% of the motors' maximum); 0 with the motors off")
    motors: Literal["on", "off"] = Field(description="whether the motors turn")
    payloads: list[str] = Field(description="names of the payloads carried")
    seed: int | None = Field(
        description="the simulated flight's noise seed (with its script, it repeats exactly); null on a link"
    )
    battery: Number | None = Field(description="thrust for the same command, 1 = a full battery (simulation); null on a link")
    link: LinkStatus | None = Field(description="the MAVLink link's status; null in simulation")
    recording: str | None = Field(description="the folder this flight is recorded to (server path); null when not recording")
    recording_error: str | None = Field(description="why the recording stopped; null while it runs (or without one)")
    killed: KillRecord | None = Field(description="the KILL in force (until the next arm or flight); null when none")
    loop: LoopView = Field(description="the control loop's health")
    alert: str | None = Field(description="one line for the page when something needs attention; null when all is well")
    pacing_error_ms_median: Number | None = Field(description="median lateness of ticks against the wall clock (ms)")
    pacing_error_ms_p95: Number | None = Field(description="95th percentile of that lateness (ms)")


def link_view(st: LinkSnapshot) -> LinkStatus:
    """The link's snapshot as the status carries it (``state`` as its name)."""
    d = st.as_dict()
    fs = d.pop("last_failsafe")
    return LinkStatus.model_construct(**d, last_failsafe=Failsafe.model_construct(**fs) if fs is not None else None)


def status_of(session: Session) -> Status:
    """What the status says of ``session`` now (loop thread, or a thread that owns the loop's
    objects: the supervisor after the loop died)."""
    s, run = session, session.run
    pe = list(s.pace.errors)
    crash = run.crash_reason
    motors = s.motors_on
    cond = run.conditions()
    link = run.link_status()
    return Status.model_construct(
        t=round(run.time, 3),
        flight_t=None if s.armed_at is None else round(run.time - s.armed_at, 3),
        armed_at=s.armed_at,
        speed=s.speed,
        paused=s.paused,
        preset=s.preset,
        vehicle=s.vehicle.name,
        scenario=s.scenario.name if s.scenario else "manual",
        flight=s.pilot.state if s.manual else ("done" if run.finished else "scenario"),
        armed=(s.pilot.armed if s.manual else True) and s.killed is None and crash is None,
        crash=crash,
        z=round(float(s.scene.p[2]), 4),
        plant=run.caps.kind,
        thrust=round(run.last_command.thrust, 2) if run.last_command and motors else 0.0,
        motors="on" if motors else "off",
        payloads=[p.name for p in run.payloads()],
        seed=cond.seed,
        battery=cond.battery,
        link=link_view(link) if link is not None else None,
        recording=str(s.recording_dir) if s.recording_dir else None,
        recording_error=run.recorder_error,
        killed=KillRecord.model_construct(**s.killed) if s.killed is not None else None,
        loop=s.loop_view(),
        alert=s.alert(),
        pacing_error_ms_median=round(1000 * statistics.median(pe), 3) if pe else None,
        pacing_error_ms_p95=round(1000 * float(np.percentile(pe, 95)), 3) if pe else None,
    )

"""The console's side of a MAVLink session as the UI sees it: the state, why streaming stopped,
why arming was refused, and :class:`LinkStatus`, the snapshot ``MavlinkPlant.status()`` returns
(``GET /api/link``, the Link tab). No I/O here.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import asdict, dataclass
from enum import StrEnum
from typing import Any

import numpy as np

MAV_LANDED_STATE = {0: "undefined", 1: "on_ground", 2: "in_air", 3: "takeoff", 4: "landing"}
UNSIGNED_NOTE = (
    "unsigned: any program that can send to this link can try to command the vehicle or feed it "
    "to the console; sign it (profile signing: {key: FILE}, the same key on the vehicle)"
)


MAV_LANDED_STATE = {0: "undefined", 1: "on_ground", 2: "in_air", 3: "takeoff", 4: "landing"}
UNSIGNED_NOTE = (
    "unsigned: any program that can send to this link can try to command the vehicle or feed it "
    "to the console; sign it (profile signing: {key: FILE}, the same key on the vehicle)"
)


class LinkState(StrEnum):
    """The console's side of the session."""

    CONNECTING = "connecting"  #: link open, no vehicle HEARTBEAT yet
    CONNECTED = "connected"  #: vehicle seen; nothing streams (dry run, or disarmed)
    ARMING = "arming"  #: streaming set points, asking for offboard, then arming
    ARMED = "armed"  #: armed in offboard, set points streaming
    FAILSAFE = "failsafe"  #: streaming stopped (link loss, geofence, vehicle left offboard); reconnect() to resume
    KILLED = "killed"  #: force-disarm sent; reconnect() to resume
    CLOSED = "closed"


class ArmingRefused(ValueError):
    """arm() was refused (no confirmation, dry run, no link, failsafe, ...): one-line reason."""


@dataclass(frozen=True)
class Failsafe:
    """Why streaming stopped: time (s, plant clock), kind (link_loss, stale_state, geofence,
    vehicle_mode, vehicle_disarmed, kill) and a one-line reason."""

    t: float
    kind: str
    reason: str


@dataclass(frozen=True)
class LinkStatus:
    """A snapshot for the UI. Rates in Hz (1-s window), times in s, latencies in ms."""

    state: LinkState
    dry_run: bool
    url: str
    link_ok: bool  #: state and heartbeats arriving within their timeouts
    vehicle_seen: bool
    vehicle_armed: bool
    vehicle_mode: str  #: PX4 mode name from HEARTBEAT (e.g. OFFBOARD, AUTO.LAND)
    base_mode: int
    custom_mode: int
    system_status: int
    landed_state: str
    arm_step: str  #: what an arming sequence waits for ("" when not arming)
    rates_in: dict[str, float]
    rates_out: dict[str, float]
    setpoint_rate: float  #: SET_ATTITUDE_TARGET sent per s (would-send per s in dry run)
    setpoints_sent: int
    would_send: int  #: set points computed but not sent (dry run or not armed)
    held: int  #: set points blocked by a safety check (stale state, non-finite, failsafe)
    clipped: int  #: set points changed by the thrust/tilt/yaw-rate limits
    rtt_ms: float | None  #: TIMESYNC round trip, median of the last 20
    latency_ms: dict[str, float]  #: state arrival -> set point out: median, p99, max, n
    dropped: int  #: MAVLink sequence gaps (lost frames) from the vehicle
    peer: str  #: the vehicle the link is locked to (address, system, component); "" before the lock
    strangers: int  #: frames dropped because they were not the peer's (anyone else on the link)
    last_stranger: str  #: the address of the latest of them ("" when none)
    clock_jumps: int  #: jumps of the vehicle's clock the state streams followed (reboot, glitch)
    rejected: dict[str, int]  #: frames/samples refused: signature, bad data, stale, out_of_order, ...
    state_age: float | None  #: s since the newest accepted state sample
    last_failsafe: Failsafe | None
    last_error: str
    signing: bool
    signing_note: str  #: "" on a signed link; else what that means and how to sign
    statustext: str  #: the vehicle's latest STATUSTEXT
    time: float

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["state"] = self.state.value
        return d


def landed_name(state: int) -> str:
    """EXTENDED_SYS_STATE.landed_state (MAV_LANDED_STATE) as its name; unknown values as the number."""
    return MAV_LANDED_STATE.get(state, str(state))


def latency_summary(samples_ms: Iterable[float]) -> dict[str, float]:
    """State arrival -> set point out, ms: median, p99, max and the number of samples ``n``
    (empty when there are none)."""
    lat = np.fromiter(samples_ms, float)
    if not lat.size:
        return {}
    return {"median": float(np.median(lat)), "p99": float(np.percentile(lat, 99)), "max": float(lat.max()), "n": int(lat.size)}

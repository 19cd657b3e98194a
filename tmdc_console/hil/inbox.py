"""What the console hears from the vehicle: the link's messages routed to whoever uses them.

:meth:`Inbox.handle` takes one accepted message (:class:`~.link.Received`, stamped with the
plant's monotonic clock, s): HIL_ACTUATOR_CONTROLS go to the HIL world, TIMESYNC to
:class:`~.timesync.TimeSync` (a vehicle's request is answered), the vehicle's state streams to
the :class:`~.state.StateDecoder` (which alone turns NED/FRD into ENU/FLU); HEARTBEAT,
COMMAND_ACK, EXTENDED_SYS_STATE, NAMED_VALUE_* and STATUSTEXT are kept here for the plant and
its status. Messages from another system (or component, when the profile names one) are counted
in ``rejected["other_system"]`` and dropped. Not thread-safe: the plant holds its lock.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from . import px4
from .link import Received
from .outbox import MAV_AUTOPILOT_INVALID, Outbox
from .profile import LinkProfile
from .state import STATE_KINDS, StateDecoder
from .timesync import TimeSync


@dataclass(frozen=True)
class Ack:
    """A COMMAND_ACK: its MAV_RESULT and arrival time (s)."""

    result: int
    t: float


@dataclass(frozen=True)
class NamedValue:
    """A NAMED_VALUE_INT / NAMED_VALUE_FLOAT's value and arrival time (s)."""

    value: float
    t: float


def _text(v: str | bytes) -> str:
    return v if isinstance(v, str) else v.decode(errors="replace")


class Inbox:
    """One session's view of the vehicle (a reconnect starts a new one; ``statustext`` is kept).

    ``event(name, **params)`` records what the recording should show (mode changes, STATUSTEXT);
    ``on_heartbeat(previous, heartbeat, t)`` is called for each of the vehicle's HEARTBEATs,
    after it is recorded here (``previous``: None for the first)."""

    def __init__(
        self,
        profile: LinkProfile,
        decoder: StateDecoder,
        timesync: TimeSync,
        outbox: Outbox,
        *,
        world: Any = None,
        event: Callable[..., None],
        on_heartbeat: Callable[[Any, Any, float], None],
        statustext: str = "",
    ) -> None:
        self.profile = profile
        self.dec = decoder
        self._timesync = timesync
        self._outbox = outbox
        self._world = world
        self._event = event
        self._on_heartbeat = on_heartbeat
        self.rejected: Counter[str] = Counter()
        self.hb: Any = None  #: the vehicle's latest HEARTBEAT (None: none yet)
        self.last_hb_t: float | None = None
        self.landed_state = 0  #: MAV_LANDED_STATE
        self.acks: dict[int, Ack] = {}  #: command -> its latest COMMAND_ACK
        self.named: dict[str, NamedValue] = {}
        self.statustext = statustext  #: the vehicle's latest STATUSTEXT

    # ---- what the vehicle said ---------------------------------------------------------------
    @property
    def mode(self) -> str:
        """The PX4 mode name of the latest HEARTBEAT ("" before one)."""
        hb = self.hb
        return px4.mode_name(hb.base_mode, hb.custom_mode) if hb is not None else ""

    @property
    def armed(self) -> bool:
        return bool(self.hb is not None and self.hb.base_mode & px4.FLAG_SAFETY_ARMED)

    def ack_after(self, command: int, since: float) -> int | None:
        """The MAV_RESULT of ``command``'s latest COMMAND_ACK if it came at or after ``since`` s."""
        a = self.acks.get(command)
        return a.result if a is not None and a.t >= since else None

    def named_since(self, since: float) -> dict[str, float]:
        """The named values that arrived at or after ``since`` s."""
        return {k: v.value for k, v in self.named.items() if v.t >= since}

    # ---- routing -----------------------------------------------------------------------------
    def from_vehicle(self, m: Any) -> bool:
        p = self.profile
        return m.get_srcSystem() == p.target_system and (p.target_component == 0 or m.get_srcComponent() == p.target_component)

    def handle(self, r: Received) -> None:
        m, kind = r.msg, r.msg.get_type()
        if kind == "HIL_ACTUATOR_CONTROLS":
            if self._world is not None:
                self._world.on_actuators(m, r.t)
            return
        if kind == "TIMESYNC":
            reply = self._timesync.receive(m.tc1, m.ts1, r.t)
            if reply is not None:  # a request: answer as the MAVLink timesync protocol says
                self._outbox.timesync_reply(reply)
            return
        if not self.from_vehicle(m):
            self.rejected["other_system"] += 1
            return
        if kind == "HEARTBEAT":
            self._heartbeat(m, r.t)
        elif kind in STATE_KINDS:
            self.dec.feed(kind, m, r.t)
        elif kind == "COMMAND_ACK":
            self.acks[m.command] = Ack(m.result, r.t)
        elif kind == "EXTENDED_SYS_STATE":
            self.landed_state = m.landed_state
        elif kind in ("NAMED_VALUE_INT", "NAMED_VALUE_FLOAT"):
            self.named[_text(m.name)] = NamedValue(m.value, r.t)
        elif kind == "STATUSTEXT":
            self.statustext = _text(m.text)
            self._event("statustext", severity=m.severity, text=self.statustext)

    def _heartbeat(self, m: Any, t: float) -> None:
        if m.autopilot == MAV_AUTOPILOT_INVALID and self.profile.target_component == 0:
            return  # another GCS or companion on the same system id
        prev = self.hb
        self.hb = m
        self.last_hb_t = t
        self._on_heartbeat(prev, m, t)

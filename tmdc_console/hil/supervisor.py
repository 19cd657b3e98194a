"""The console's state machine on a link: CONNECTING -> CONNECTED -> ARMING -> ARMED, the
failsafe and kill latches, and the checks before arming (the safety chain's order is in
:mod:`.plant`).

:class:`Supervisor` holds the state and what the user should be told (``last_failsafe``,
``last_error``, the recording's events); the plant calls it under its lock with what it has
heard (:class:`~.inbox.Inbox`, :class:`~.health.Heard`) and the set-point stream
(:class:`~.setpoints.SetpointStream`), and it asks :class:`~.outbox.Outbox` for what must be
sent. Times: ``now`` is the plant's monotonic clock (s); events and failsafes are stamped with
plant time (``time()``: s since the plant was created). Nothing here reads a clock.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from . import px4
from .arming import KILL_REPEAT, MAV_CMD_ARM_DISARM, MAV_CMD_DO_SET_MODE, ArmingSequence, KillRepeat, Seen
from .health import Heard, link_loss, state_age
from .inbox import Inbox
from .outbox import Outbox
from .profile import LinkProfile
from .setpoints import SetpointStream
from .status import ArmingRefused, Failsafe, LinkState

STOPPED = (LinkState.FAILSAFE, LinkState.KILLED, LinkState.CLOSED)  #: nothing streams in these
STREAMING = (LinkState.ARMING, LinkState.ARMED)  #: set points leave (dry run off) in these


class Supervisor:
    """The session's state (:class:`~.status.LinkState`), dry run, the arming sequence and the KILL repeats."""

    def __init__(
        self, profile: LinkProfile, outbox: Outbox, setpoints: SetpointStream, time: Callable[[], float], dry_run: bool
    ) -> None:
        self.profile = profile
        self._out = outbox
        self._sp = setpoints
        self._time = time
        self.dry_run = bool(dry_run)
        self.state = LinkState.CONNECTING
        self.arming: ArmingSequence | None = None
        self.last_failsafe: Failsafe | None = None
        self.last_error = ""
        self.events: list[tuple[float, str, dict[str, Any]]] = []  #: (plant time s, kind, params)
        self.kills = KillRepeat(KILL_REPEAT)
        self.connected_at: float | None = None  #: s, the vehicle's first HEARTBEAT this session

    def event(self, name: str, /, **params: Any) -> None:
        self.events.append((self._time(), name, params))

    def restart(self) -> None:
        """A new session (reconnect): CONNECTING, no arming, the KILL repeats stopped."""
        self.arming = None
        self.connected_at = None
        self.state = LinkState.CONNECTING
        self.kills.stop()

    # ---- what happens to the session ---------------------------------------------------------
    def failsafe(self, kind: str, reason: str) -> None:
        """Latch a failsafe (no-op when already stopped); armed, the vehicle is asked to land."""
        if self.state in STOPPED:
            return
        was_armed = self.state in STREAMING
        self.state = LinkState.FAILSAFE
        self.arming = None
        self.last_failsafe = Failsafe(self._time(), kind, reason)
        self.event("failsafe", kind=kind, reason=reason)
        if was_armed and not self.dry_run and kind != "vehicle_mode":
            # streaming has stopped; the vehicle's own offboard-loss failsafe follows within
            # COM_OF_LOSS_T. Asking for LAND now is quicker, and harmless if the link is dead.
            self._out.land_in_background()

    def on_heartbeat(self, prev: Any, m: Any, t: float) -> None:
        """The vehicle's HEARTBEAT at ``t`` s (``prev``: the one before): the first one connects."""
        mode = px4.mode_name(m.base_mode, m.custom_mode)
        if self.state == LinkState.CONNECTING:
            self.state = LinkState.CONNECTED
            self.connected_at = t
            self.event("connected", mode=mode)
        if prev is None or (prev.base_mode, prev.custom_mode) != (m.base_mode, m.custom_mode):
            self.event("vehicle_mode", mode=mode, armed=bool(m.base_mode & px4.FLAG_SAFETY_ARMED))

    def tick(self, now: float, inbox: Inbox, heard: Heard) -> None:
        """One pass of the I/O thread once connected: link health, then the arming sequence or
        the watch on an armed vehicle."""
        if self.state not in (LinkState.FAILSAFE, LinkState.KILLED):
            loss = link_loss(now, heard, self.profile.safety)
            if loss is not None:
                self.failsafe(loss.kind, loss.reason)
        if self.state == LinkState.ARMING:
            self._arming_step(now, inbox)
        elif self.state == LinkState.ARMED:
            self._watch_armed(inbox)

    def _arming_step(self, now: float, inbox: Inbox) -> None:
        seen = Seen(self._sp.streaming_since(now), inbox.mode, inbox.armed, inbox.ack_after)
        step = self.arming.update(now, seen)
        if step.failed:
            self.state = LinkState.CONNECTED
            self.arming = None
            text = step.failed + (f" (vehicle: {inbox.statustext})" if inbox.statustext else "")
            self.last_error = text
            self.event("arm_failed", reason=text)
        elif step.armed:
            self.state = LinkState.ARMED
            self.arming = None
            self.event("armed")
        elif step.request == MAV_CMD_DO_SET_MODE:
            self._out.set_mode("OFFBOARD")
        elif step.request == MAV_CMD_ARM_DISARM:
            self._out.arm()

    def _watch_armed(self, inbox: Inbox) -> None:
        if not inbox.armed:
            if inbox.dec.land.landed:
                self.state = LinkState.CONNECTED
                self.event("disarmed", reason="vehicle disarmed on the ground")
            else:
                self.failsafe("vehicle_disarmed", "the vehicle disarmed in flight")
        elif inbox.mode != "OFFBOARD":
            self.failsafe("vehicle_mode", f"the vehicle left offboard (now {inbox.mode})")

    # ---- what the user asks for --------------------------------------------------------------
    def set_dry_run(self, on: bool) -> None:
        if on and self.state == LinkState.ARMED:
            raise ArmingRefused("cannot switch to dry run while armed: land and disarm first, or kill")
        if on and self.state == LinkState.ARMING:
            self.state = LinkState.CONNECTED
            self.arming = None
            self.event("arm_aborted", reason="dry run switched on")
        self.dry_run = bool(on)
        self.event("dry_run", on=bool(on))

    def arm(self, now: float, confirm: bool, inbox: Inbox, heard: Heard) -> None:
        """Start the arming sequence at ``now``, or raise :class:`~.status.ArmingRefused` saying why
        not (see ``MavlinkPlant.arm``). Already arming or armed: nothing."""
        if not confirm:
            raise ArmingRefused("arming needs an explicit confirmation (arm(confirm=True))")
        if self.dry_run:
            raise ArmingRefused("dry run is on: nothing is armed in dry run (set_dry_run(False) first)")
        if self.state in (LinkState.FAILSAFE, LinkState.KILLED):
            raise ArmingRefused(f"console is in {self.state.value}: reconnect() first")
        if self.state == LinkState.CONNECTING or inbox.hb is None:
            raise ArmingRefused("no vehicle on the link yet")
        if self.state in STREAMING:
            return
        age = state_age(now, heard)
        if age is None or age > self.profile.safety.link_timeout:
            raise ArmingRefused("no fresh vehicle state: check the telemetry streams")
        if inbox.armed:
            raise ArmingRefused("the vehicle is already armed by someone else")
        dec = inbox.dec
        if self.profile.zero_origin:
            dec.zero_origin()  # world origin at the take-off point
        p = dec.position()
        p = np.zeros(3) if p is None else p
        if not self.profile.safety.geofence.contains(p):
            raise ArmingRefused("the vehicle is outside the geofence")
        self.arming = ArmingSequence(now, self.profile.offboard_warmup, self.profile.arm_timeout)
        self.state = LinkState.ARMING
        self.last_error = ""
        self.event("arming", origin=dec.origin.tolist())

    def disarm(self) -> None:
        """A disarm asked for: an arming sequence ends (the request itself is the caller's to send)."""
        if self.state == LinkState.ARMING:
            self.state = LinkState.CONNECTED
            self.arming = None
        self.event("disarm")

    def kill(self, now: float) -> None:
        """KILLED from any state; the force-disarm repeats start at ``now`` (the caller sends the first)."""
        self.kills.start(now)
        prev = self.state
        self.state = LinkState.KILLED
        self.arming = None
        self.last_failsafe = Failsafe(self._time(), "kill", "kill by the user")
        self.event("kill", previous=prev.value)

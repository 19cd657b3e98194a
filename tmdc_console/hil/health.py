"""Link health: is the vehicle still heard, and if not, which failsafe that is.

The plant's I/O thread checks on every pass (a few ms apart) with its monotonic time (s) and
:class:`Heard`, the arrival times (same clock) of the vehicle's latest HEARTBEAT and accepted
state sample; a check that returns a :class:`LinkLoss` latches the failsafe. Timeouts are the
profile's ``safety`` (:class:`~.profile.Safety`). Nothing here reads a clock.
"""

from __future__ import annotations

from dataclasses import dataclass

from .profile import Safety

NO_STATE_AFTER = 3.0  #: s at least, after the first HEARTBEAT, before "never any state" is a failsafe


@dataclass(frozen=True)
class Heard:
    """When the vehicle was last heard (s, the plant's monotonic clock; None: not yet this session):
    ``heartbeat`` its latest HEARTBEAT, ``state`` its latest accepted state sample, ``connected``
    its first HEARTBEAT."""

    heartbeat: float | None
    state: float | None
    connected: float | None = None


@dataclass(frozen=True)
class LinkLoss:
    """A failsafe of ``kind`` (``link_loss`` or ``stale_state``) with a one-line reason."""

    kind: str
    reason: str


def state_age(now: float, heard: Heard) -> float | None:
    """s since the latest accepted state sample (None before the first)."""
    return None if heard.state is None else now - heard.state


def link_ok(now: float, heard: Heard, safety: Safety) -> bool:
    """State and heartbeats both within their timeouts (``link_timeout``, ``heartbeat_timeout``)."""
    age = state_age(now, heard)
    hb_ok = heard.heartbeat is not None and now - heard.heartbeat <= safety.heartbeat_timeout
    return hb_ok and age is not None and age <= safety.link_timeout


def link_loss(now: float, heard: Heard, safety: Safety) -> LinkLoss | None:
    """The failsafe due at ``now``: no HEARTBEAT for ``heartbeat_timeout`` s, no accepted state for
    ``link_timeout`` s, or HEARTBEATs for max(3 s, 4 link timeouts) and never any state (not
    flyable: said instead of waiting forever). None while the link is healthy, and before the
    first HEARTBEAT (nothing to lose yet)."""
    if heard.heartbeat is not None and now - heard.heartbeat > safety.heartbeat_timeout:
        return LinkLoss("link_loss", f"no HEARTBEAT for {now - heard.heartbeat:.2f} s (limit {safety.heartbeat_timeout:g} s)")
    if heard.state is not None:
        age = now - heard.state
        if age > safety.link_timeout:
            return LinkLoss("link_loss", f"no vehicle state for {age:.2f} s (limit {safety.link_timeout:g} s)")
    elif heard.connected is not None and now - heard.connected > max(NO_STATE_AFTER, 4 * safety.link_timeout):
        return LinkLoss("stale_state", "the vehicle sends HEARTBEATs but no state (check the streams)")
    return None

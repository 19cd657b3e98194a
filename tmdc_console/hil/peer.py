"""Whom a MAVLink link talks to: one peer, by address and system/component id.

A link hears and answers its peer only. The peer's address is the configured one (a profile's
``peer``, the vehicle's ``--gcs``), the one a ``udpout`` link sends to, or else the sender of
the first HEARTBEAT the rule allows (a ``udpin`` link); a stream link (TCP, serial) has one
address, its connection. The ids are the rule's (None: any). Everything else is a stranger's:
dropped before any handler sees it, and counted. A datagram from another address is not even
parsed.

A peer whose address was learnt (not configured) may be replaced only when the owner allows it
(``relock_after`` s of silence, None: never): a console restarted on another port finds the
test vehicle again, and nobody takes over a vehicle while its peer is still talking.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

MAV_AUTOPILOT_INVALID = 8  #: a GCS's or companion's HEARTBEAT (not an autopilot's)


@dataclass(frozen=True)
class PeerRule:
    """Who may become the peer.

    addr: the peer's (IPv4, port) on a ``udpin`` link; None: the first allowed HEARTBEAT's
    sender. system / component: the peer's ids (None: any). heartbeat: which HEARTBEAT may lock
    the address: ``vehicle`` (an autopilot's), ``gcs`` (not an autopilot's) or ``any``."""

    addr: tuple[str, int] | None = None
    system: int | None = None
    component: int | None = None
    heartbeat: Literal["any", "vehicle", "gcs"] = "any"


@dataclass(frozen=True)
class Peer:
    """The peer a link is locked to (addr None on a stream link: its one connection)."""

    addr: tuple[str, int] | None
    system: int | None
    component: int | None

    def __str__(self) -> str:
        where = f"{self.addr[0]}:{self.addr[1]}" if self.addr is not None else "the connection"
        sys_ = "any" if self.system is None else str(self.system)
        comp = "any" if self.component is None else str(self.component)
        return f"{where} system {sys_} component {comp}"


class PeerLock:
    """Frame by frame: the peer's, or a stranger's (counted). The polling thread only.

    ``fixed_addr``: the address a ``udpout`` link sends to; ``datagram``: the link is UDP (a
    stream link has no addresses to tell apart)."""

    def __init__(self, rule: PeerRule, fixed_addr: tuple[str, int] | None, datagram: bool) -> None:
        self.rule = rule
        addr = rule.addr or fixed_addr
        self.configured = addr is not None or not datagram  #: the address cannot change
        self.peer: Peer | None = Peer(addr, rule.system, rule.component) if self.configured else None
        self.strangers = 0  #: frames dropped as not the peer's (a datagram from elsewhere counts once)
        self.last_stranger: tuple[str, int] | None = None
        self.relock_after: float | None = None  #: s of the peer's silence after which another may lock
        self.relocks = 0
        self._last_rx: float | None = None

    def _stranger(self, addr: Any) -> bool:
        self.strangers += 1
        if addr is not None:
            self.last_stranger = addr
        return False

    def _silent(self, now: float) -> bool:
        return (
            self.relock_after is not None
            and not self.configured
            and (self._last_rx is None or now - self._last_rx > self.relock_after)
        )

    def admit_datagram(self, addr: Any, now: float) -> bool:
        """Parse a datagram from ``addr`` (monotonic ``now``, s)? False: a stranger's, counted."""
        p = self.peer
        if p is None or p.addr is None or addr == p.addr:
            return True
        if self._silent(now):  # the peer went quiet: the next allowed heartbeat takes its place
            self.peer = None
            self.relocks += 1
            return True
        return self._stranger(addr)

    def admit(self, m: Any, addr: Any, now: float) -> bool:
        """Is the parsed message ``m`` (from ``addr``) the peer's? Locks on the first allowed HEARTBEAT."""
        r = self.rule
        ids_ok = (r.system is None or m.get_srcSystem() == r.system) and (
            r.component is None or m.get_srcComponent() == r.component
        )
        if not ids_ok:
            return self._stranger(addr)
        if self.peer is None:
            if m.get_type() != "HEARTBEAT" or not self._kind_ok(m):
                return self._stranger(addr)
            self.peer = Peer(addr, r.system, r.component)
        self._last_rx = now
        return True

    def _kind_ok(self, m: Any) -> bool:
        kind = self.rule.heartbeat
        if kind == "vehicle":
            return m.autopilot != MAV_AUTOPILOT_INVALID
        if kind == "gcs":
            return m.autopilot == MAV_AUTOPILOT_INVALID
        return True

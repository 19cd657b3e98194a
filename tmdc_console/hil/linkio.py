"""The plant's link and its I/O thread: open (and reopen) the link, read it, hand each message to
the session's :class:`~.inbox.Inbox`, wake whoever waits for state, run the trigger callback,
and on every pass (a few ms apart) send what is due (:class:`~.outbox.Outbox`: HEARTBEAT, KILL
repeats, TIMESYNC, stream requests), let the :class:`~.supervisor.Supervisor` check the link
and step the arming, and measure the rates (:class:`~.rates.RateMeter`).

One lock (``lock``, with ``cond`` on it) guards the session for the thread and every caller.
Times: ``clock``'s monotonic s (:mod:`.clock`); the decoder's IMU log in plant time (``mono``).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from .clock import Clock
from .health import Heard
from .inbox import Inbox
from .link import LinkError, MavLink, Received, TlogWriter
from .outbox import Outbox
from .peer import PeerRule
from .profile import LinkProfile
from .rates import RateMeter
from .setpoints import SetpointStream
from .state import StateDecoder
from .status import LinkState
from .supervisor import Supervisor
from .timesync import TimeSync

POLL_S = 0.004  #: s the thread waits for data before its periodic work
ERROR_PAUSE_S = 0.05  #: s after a link error before the next try
REOPEN_WAIT_S = 0.5  #: s a reconnect waits for the old UDP port to come free


class LinkIO:
    """The link to the vehicle of ``profile`` and the thread that serves it (:meth:`start`).

    ``outbox`` sends on :attr:`link` (whichever is current). ``world``: a HIL world (its actuator messages go to it). ``mono(t)``: arrival time -> plant time."""

    def __init__(
        self,
        profile: LinkProfile,
        supervisor: Supervisor,
        setpoints: SetpointStream,
        outbox: Outbox,
        *,
        clock: Clock,
        mono: Callable[[float], float],
        world: Any = None,
    ) -> None:
        self.profile = profile
        self.clock = clock
        self._mono = mono
        self._sup = supervisor
        self._sp = setpoints
        self._world = world
        self.lock = threading.RLock()
        self.cond = threading.Condition(self.lock)
        self.stop = threading.Event()
        self._key = profile.signing_key()
        self.tlog: TlogWriter | None = None
        self.link = self._open()  # first: a link that cannot open leaves no files behind
        self.out = outbox
        self.timesync = TimeSync(profile.rates.timesync)
        self.rates = RateMeter()
        self.on_trigger: Callable[[], None] | None = None
        self.inbox: Inbox | None = None
        self.restart()
        self.thread = threading.Thread(target=self._loop, name="mavlink-io", daemon=True)

    @property
    def signed(self) -> bool:
        return self._key is not None

    # ---- the link ----------------------------------------------------------------------------
    def _open(self, local_port: int = 0) -> MavLink:
        p = self.profile
        # the vehicle: the profile's ids (target_component 0: any), at the profile's ``peer`` or
        # at the first autopilot HEARTBEAT's address
        peer = PeerRule(p.peer_addr(), p.target_system, p.target_component or None, heartbeat="vehicle")
        return MavLink(
            p.url,
            baud=p.baud,
            source_system=p.source_system,
            source_component=p.source_component,
            dialect=p.dialect,
            signing_key=self._key,
            signing_link_id=p.signing.link_id if p.signing else 1,
            allow_unsigned=p.signing.allow_unsigned if p.signing else (),
            tlog=self.tlog,
            peer=peer,
            local_port=local_port,
            clock=self.clock,
        )

    def reopen(self) -> None:
        """Close the link and open a new one, from the same UDP port on ``udpout``: a vehicle
        locked to this console keeps answering it. The old socket's port is free once the
        thread's wait on it returns (a few ms); after 0.5 s without it, any port. Then a new session."""
        old = self.link
        port = old.local_port if old.url.kind == "udpout" else 0
        old.close()
        deadline = self.clock.monotonic() + REOPEN_WAIT_S
        new = None
        while port and new is None:
            try:
                new = self._open(port)
            except LinkError:
                if self.clock.monotonic() > deadline:
                    break
                self.clock.sleep(0.01)
        self.link = new if new is not None else self._open()
        self.restart()

    def restart(self) -> None:
        """Forget everything learnt from the vehicle (new link or reconnect)."""
        statustext = self.inbox.statustext if self.inbox is not None else ""
        sup = self._sup
        dec = StateDecoder(self.profile, self._mono)
        self.inbox = Inbox(
            self.profile,
            dec,
            self.timesync,
            self.out,
            world=self._world,
            event=sup.event,
            on_heartbeat=sup.on_heartbeat,
            statustext=statustext,
        )
        self.out.restart()
        self.timesync.restart()
        self._sp.restart()
        self._peer_seen: Any = None
        sup.restart()

    def heard(self) -> Heard:
        """When the vehicle was last heard this session (caller holds the lock)."""
        return Heard(self.inbox.last_hb_t, self.inbox.dec.last_state_t, self._sup.connected_at)

    def send_kill(self) -> None:
        self.out.force_disarm()
        self._sup.kills.sent_one()

    # ---- the thread --------------------------------------------------------------------------
    def start(self) -> None:
        self.thread.start()

    def close(self) -> None:
        """Stop the thread (waits up to 2 s), then the link."""
        self.stop.set()
        with self.cond:
            self.cond.notify_all()
        self.thread.join(timeout=2.0)
        with self.lock:
            self._sup.state = LinkState.CLOSED
        self.link.close()

    @property
    def alive(self) -> bool:
        return self.thread.is_alive()

    def _loop(self) -> None:
        while not self.stop.is_set():
            link = self.link
            try:
                rx = link.poll(POLL_S)
            except (LinkError, OSError) as exc:
                with self.lock:
                    if self._sup.state not in (LinkState.CONNECTING,):
                        self._sup.failsafe("link_loss", f"link error: {exc}")
                self.clock.sleep(ERROR_PAUSE_S)
                rx = []
            if rx:
                self._receive(rx)
            try:
                self._periodic(self.clock.monotonic())
            except (LinkError, OSError):
                pass

    def _receive(self, rx: list[Received]) -> None:
        """Hand a batch to the inbox, wake the waiters, then run the trigger callback (lock not held)."""
        with self.cond:
            inbox = self.inbox
            seq0 = inbox.dec.seq
            for r in rx:
                try:
                    inbox.handle(r)
                except Exception as exc:  # noqa: BLE001 - one odd message must not stop the link thread
                    inbox.rejected["handler_error"] += 1
                    self._sup.last_error = f"{r.msg.get_type()} not understood: {exc!r}"[:200]
            self.cond.notify_all()
            cb = self.on_trigger if inbox.dec.seq != seq0 else None
        if cb is not None:
            try:
                cb()
            except Exception as exc:  # noqa: BLE001 - a broken callback must not kill the link thread
                with self.lock:
                    self.on_trigger = None
                    self._sup.last_error = f"trigger callback failed: {exc!r}"

    def _periodic(self, now: float) -> None:
        self.out.heartbeat(now)
        with self.lock:
            sup = self._sup
            state = sup.state
            peer = self.link.peer
            if peer is not None and peer != self._peer_seen:
                self._peer_seen = peer
                sup.event("peer", peer=str(peer))
            if sup.kills.due(now):
                self.send_kill()
            if state not in (LinkState.CONNECTING, LinkState.CLOSED):
                ts1 = self.timesync.request(now)
                if ts1 is not None:
                    self.out.timesync_request(ts1)
                self.out.request_streams(now)
                sup.tick(now, self.inbox, self.heard())
            self.rates.update(now, self.link.rx_types, self.link.tx_types + self._sp.tx_counts())

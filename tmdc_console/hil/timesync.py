"""MAVLink TIMESYNC, the console's side: the link's round-trip time, and answers to the
vehicle's own requests.

The protocol: a request carries ``tc1 = 0`` and the sender's time ``ts1`` (ns); the answer
echoes ``ts1`` and puts the answerer's time in ``tc1``. The console asks at ``rate`` Hz with its
monotonic time as ``ts1`` and measures the round trip when its ``ts1`` comes back. It does not
estimate the vehicle's clock offset (state freshness, :class:`~.safety.Freshness`, learns its
own offset from the state streams). Times are the plant's monotonic clock in s; nothing here
reads a clock or sends anything.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

PENDING_FOR = 5.0  #: s a request waits for its answer: older ones are forgotten at the next request


@dataclass(frozen=True)
class TimesyncReply:
    """The TIMESYNC to send back to a vehicle's request: ``tc1`` our time (ns), ``ts1`` theirs, echoed."""

    tc1: int
    ts1: int


class TimeSync:
    """Requests at ``rate`` Hz (0: never) and the round trips of their answers (the last ``keep``)."""

    def __init__(self, rate: float, keep: int = 20) -> None:
        self.rate = rate
        self.rtt: deque[float] = deque(maxlen=keep)  #: round trips, ms
        self.restart()

    def restart(self) -> None:
        """A new session: forget the requests in flight (the round trips measured so far stay)."""
        self._pending: dict[int, float] = {}
        self._next = 0.0

    def request(self, now: float) -> int | None:
        """The ``ts1`` (ns) of a request to send now, or None when none is due."""
        if self.rate <= 0 or now < self._next:
            return None
        self._next = now + 1.0 / self.rate
        ts1 = int(now * 1e9)
        self._pending = {k: v for k, v in self._pending.items() if now - v < PENDING_FOR}
        self._pending[ts1] = now
        return ts1

    def receive(self, tc1: int, ts1: int, t: float) -> TimesyncReply | None:
        """A TIMESYNC arrived at ``t`` (s): a request gets a :class:`TimesyncReply` to send; the
        answer to one of ours adds its round trip; anything else is ignored."""
        if tc1 == 0:
            return TimesyncReply(int(t * 1e9), ts1)
        sent = self._pending.pop(ts1, None)
        if sent is not None:
            self.rtt.append((t - sent) * 1e3)
        return None

    @property
    def rtt_ms(self) -> float | None:
        """The median round trip (ms) of the last answers; None before the first."""
        return float(np.median(self.rtt)) if self.rtt else None

"""The set-point stream's bookkeeping: counters, whether it is streaming (PX4's proof of life)
and the state-to-set-point latency.

Times are the plant's monotonic clock (s); latencies ms. Nothing here reads a clock or sends.
"""

from __future__ import annotations

from collections import Counter, deque

from .arming import STREAM_GAP

LATENCY_SAMPLES = 10000  #: the last 100 s at 100 Hz


class SetpointStream:
    """What became of the controller's set points: ``sent`` (SET_ATTITUDE_TARGET out), ``would_send``
    (computed, not sent: dry run or not armed), ``held`` (blocked by a safety check), ``clipped``
    (changed by the limits); and since when they stream without a pause of ``STREAM_GAP`` s.

    The counters and latencies last the plant's life; :meth:`restart` (a new session) forgets
    the stream only."""

    def __init__(self) -> None:
        self.sent = self.would_send = self.held = self.clipped = 0
        self.latency: deque[float] = deque(maxlen=LATENCY_SAMPLES)  #: ms, state arrival -> set point out
        self.restart()

    def restart(self) -> None:
        self.since: float | None = None  #: s, the first set point of the current stream
        self.last_sent: float | None = None  #: s, the latest set point sent

    def went_out(self, now: float) -> None:
        """A set point was sent at ``now``: a pause longer than ``STREAM_GAP`` starts a new stream."""
        self.sent += 1
        if self.last_sent is None or now - self.last_sent > STREAM_GAP:
            self.since = now
        self.last_sent = now

    def kept(self) -> None:
        """A set point was computed but not sent (dry run, or not armed)."""
        self.would_send += 1

    def streaming_since(self, now: float) -> float | None:
        """Since when set points stream without a pause (None: the latest is ``STREAM_GAP`` s old, or none)."""
        if self.last_sent is not None and now - self.last_sent < STREAM_GAP and self.since is not None:
            return self.since
        return None

    def tx_counts(self) -> Counter[str]:
        """The would-send count as a message counter (the rates' ``would_send`` per s in dry run)."""
        return Counter(would_send=self.would_send)

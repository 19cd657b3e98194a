"""Message rates on a link: per message type, in and out, from the link's running counters.

The plant's I/O thread calls :meth:`RateMeter.update` on every pass with its monotonic time (s);
the rates (Hz) are recomputed once at least ``window`` s have passed since the last time, over
that whole interval, so a UI poll always sees the rate of a complete window. Nothing here reads
a clock.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping


class RateMeter:
    """Rates (Hz) per message type from cumulative counts (``link.rx_types`` / ``tx_types``).

    A type that sent nothing during the last window is not listed (a stream that stopped drops
    out of ``rates_in`` within one window, it does not linger at its old rate)."""

    def __init__(self, window: float = 1.0) -> None:
        self.window = window
        self.last_t = 0.0  #: s, the end of the last window (0: none yet)
        self._last_in: Counter[str] = Counter()
        self._last_out: Counter[str] = Counter()
        self.rates_in: dict[str, float] = {}  #: message type -> Hz received
        self.rates_out: dict[str, float] = {}  #: message type -> Hz sent

    def update(self, now: float, rx: Mapping[str, int], tx: Mapping[str, int]) -> bool:
        """Close the window at ``now`` (s) if it is ``window`` s long: the counts ``rx`` and
        ``tx`` so far become rates. True if the rates were recomputed."""
        dt = now - self.last_t
        if dt < self.window:
            return False
        rx_now, tx_now = Counter(rx), Counter(tx)
        self.rates_in = _rates(rx_now, self._last_in, dt)
        self.rates_out = _rates(tx_now, self._last_out, dt)
        self._last_in, self._last_out, self.last_t = rx_now, tx_now, now
        return True


def _rates(now: Counter[str], before: Counter[str], dt: float) -> dict[str, float]:
    return {k: (v - before.get(k, 0)) / dt for k, v in now.items() if v - before.get(k, 0) > 0}

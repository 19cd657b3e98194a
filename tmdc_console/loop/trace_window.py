"""A bounded trace for runs that never end (the console): the last minutes of per-call rows.

A run collects one tuple per controller call (see :meth:`Trace.from_rows`); as Python objects
that is about 1 kB a row, 4.4 MB per minute at 80 Hz, so a console left flying grew without
bound. The window packs every :data:`BLOCK` rows into numpy arrays (about 200 B a row) and drops
blocks older than its length, so memory is flat after the first ``seconds`` of flight.
"""

from __future__ import annotations

from collections import deque

from ..analysis.metrics import Trace

BLOCK = 800  #: rows per packed block (10 s at 80 Hz)


class TraceWindow:
    """The last ``seconds`` (plant time) of a run's rows; ``append`` like a list."""

    def __init__(self, seconds: float = 600.0) -> None:
        self.seconds = seconds
        self._blocks: deque[Trace] = deque()
        self._pending: list[tuple] = []

    def append(self, row: tuple) -> None:
        """One row in :meth:`Trace.from_rows` field order (its first item is the time, s)."""
        self._pending.append(row)
        if len(self._pending) >= BLOCK:
            self._blocks.append(Trace.from_rows(self._pending))
            self._pending = []
            newest = float(self._blocks[-1].t[-1])
            while len(self._blocks) > 1 and float(self._blocks[0].t[-1]) < newest - self.seconds:
                self._blocks.popleft()

    def __len__(self) -> int:
        return sum(b.t.size for b in self._blocks) + len(self._pending)

    def trace(self) -> Trace:
        """The window's rows as one trace (oldest first), at most ``seconds`` long."""
        parts = list(self._blocks)
        if self._pending or not parts:
            parts.append(Trace.from_rows(self._pending))
        tr = Trace.concat(parts)
        return tr.since(float(tr.t[-1]) - self.seconds) if tr.t.size else tr

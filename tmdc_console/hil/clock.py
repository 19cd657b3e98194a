"""The clock the link, the plant's I/O and the test vehicle run on: monotonic seconds and a sleep.

:data:`SYSTEM_CLOCK` (the default everywhere) is :func:`time.monotonic` and :func:`time.sleep`
themselves; a test hands in its own (a fake that moves only when told) to run the arming
sequence, timeouts and repeats without waiting for them.
"""

from __future__ import annotations

import time
from typing import Protocol


class Clock(Protocol):
    """Monotonic time (s) and a sleep (s)."""

    def monotonic(self) -> float: ...

    def sleep(self, seconds: float, /) -> None: ...


class SystemClock:
    """The real clock: ``time.monotonic`` and ``time.sleep``."""

    monotonic = staticmethod(time.monotonic)
    sleep = staticmethod(time.sleep)


SYSTEM_CLOCK: Clock = SystemClock()

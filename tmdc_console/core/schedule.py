"""Multi-rate execution on the caller's timestamps.

A :class:`LoopClock` decides whether its loop ticks in a call and with what dt. The caller may
call at any rate (1 kHz from a simulator, 50 Hz from a slow link, with jitter): each loop ticks
on a fixed grid of its own period, at most once per call, never catching up on missed ticks.
"""

from __future__ import annotations

import math


class LoopClock:
    """Tick decisions for one loop of period ``1/rate_hz`` seconds.

    - A call at time t ticks the loop when t >= due - period/2. The half-period tolerance lets
      a call that is early by up to half a period (jitter) still tick, so the tick count follows
      the declared rate whether the caller is fast, jittery or slower than the loop.
    - After a tick the next due time advances by one period on a fixed grid (no drift); when
      the call was more than a whole period late, the grid is re-anchored at t instead, so
      stale ticks are dropped rather than caught up.
    - dt is the time since the previous tick, clamped to [period/4, max_dt_factor * period]
      against jitter spikes and gaps; the first tick uses one nominal period.
    """

    def __init__(self, rate_hz: float, max_dt_factor: float = 3.0) -> None:
        self.set_rate(rate_hz, max_dt_factor)
        self.reset()

    def set_rate(self, rate_hz: float, max_dt_factor: float = 3.0) -> None:
        """Change the rate; the grid restarts at the next call."""
        if not (rate_hz > 0 and math.isfinite(rate_hz)):
            raise ValueError(f"loop rate must be a positive number of Hz, got {rate_hz!r}")
        new_period = 1.0 / rate_hz
        if getattr(self, "period", None) not in (None, new_period) and self.last_tick is not None:
            self.due = self.last_tick + new_period
        self.period = new_period
        self.max_dt_factor = max_dt_factor

    def reset(self) -> None:
        """Forget the grid: the next call ticks."""
        self.due: float | None = None
        self.last_tick: float | None = None

    def poll(self, t: float) -> float | None:
        """Return dt (s) if the loop ticks at time t, else None."""
        if self.due is not None and t < self.due - 0.5 * self.period:
            return None
        if self.last_tick is None:
            dt = self.period
        else:
            dt = min(max(t - self.last_tick, 0.25 * self.period), self.max_dt_factor * self.period)
        if self.due is None or t - self.due > self.period:
            self.due = t + self.period
        else:
            self.due += self.period
        self.last_tick = t
        return dt

"""The loop thread's body: commands, then one tick, paced to the wall clock -- or, for a run the
vehicle clocks (a link), woken by each state sample. A tick that raises is a fault, never the
end of the loop."""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

from ..loop.runs import Run

FALL_BEHIND_S = 0.25  # behind the wall clock by more (slow machine, debugger): catch up, do not spiral
SPIN_S = 0.0008  # the last part of a wait is spun, not slept: an exact tick
IDLE_WAIT_S = 0.05  # paused, blocked, or no state from the vehicle: how long a pass waits


@dataclass
class Pace:
    """How the user wants time to run: ``speed`` x real time, ``paused``, and while paused the
    plant seconds a single step still has to fly (``step_budget``)."""

    speed: float = 1.0
    paused: bool = False
    step_budget: float = 0.0
    #: s the ticks landed after their wall-clock time, newest last
    errors: deque[float] = field(default_factory=lambda: deque(maxlen=2000))


class Ticker(Protocol):
    """What the loop calls, on its own thread."""

    def drain(self) -> None:
        """Run the commands queued for the loop."""

    def apply_kill(self) -> None:
        """Act on a KILL since the last pass."""

    def blocked(self) -> bool:
        """Nothing to fly: the vehicle crashed or the scenario is over."""

    def tick(self) -> None:
        """One controller call and its telemetry."""

    def idle(self) -> None:
        """A pass without a tick (refresh what the page shows)."""

    def fault(self, exc: Exception, stage: str) -> None:
        """A pass raised in ``stage``."""


class LoopThread:
    """Passes of :meth:`run_until_stopped`: ``beat`` after each (the supervisor's heartbeat)."""

    def __init__(
        self,
        ticker: Ticker,
        run: Callable[[], Run],
        pace: Pace,
        stop: threading.Event,
        wake: threading.Event,
        beat: Callable[[], None],
    ) -> None:
        self._ticker, self._run, self.pace = ticker, run, pace
        self._stop, self._wake, self._beat = stop, wake, beat
        self.cycles = 0
        #: what the loop thread is doing outside a run's step ("" when nothing in particular)
        self.stage = ""

    def run_until_stopped(self) -> None:
        next_wall = time.perf_counter()
        while not self._stop.is_set():
            self._beat()
            self.cycles += 1
            try:
                next_wall = self._cycle(next_wall)
            except Exception as exc:  # noqa: BLE001 - any fault in a cycle is reported with its stage, the loop goes on
                run = self._run()
                stage = run.stage or self.stage or "loop"
                run.stage = self.stage = ""
                self._ticker.fault(exc, stage)
                self._wake.wait(0.01)  # a fault on every tick must not spin the CPU
                self._wake.clear()
                next_wall = time.perf_counter()

    def _cycle(self, next_wall: float) -> float:
        """One pass: commands, then a tick (or a wait); returns the next tick's wall time
        (perf_counter s)."""
        t = self._ticker
        t.drain()
        t.apply_kill()
        run = self._run()
        if not run.caps.paced:
            # a companion computer: woken by each new state sample from the vehicle (its IMU
            # stream), so a set point leaves within a fraction of a millisecond of the state
            # it was computed from; commands are applied between those ticks as in simulation
            if run.wait_tick(IDLE_WAIT_S):
                t.tick()
            else:
                t.idle()
            return next_wall
        pace = self.pace
        if (pace.paused and pace.step_budget <= 0) or t.blocked():
            t.idle()
            self._wake.wait(IDLE_WAIT_S)
            self._wake.clear()
            return time.perf_counter()
        t.tick()
        dt = run.last_step_dt
        if pace.paused:
            pace.step_budget -= dt
            return next_wall
        next_wall += dt / pace.speed
        now = time.perf_counter()
        if now - next_wall > FALL_BEHIND_S:
            return now
        # sleep most of the way (waking early for commands, so a slider applies on the very
        # next tick), then spin the last SPIN_S for an exact tick
        while True:
            left = next_wall - time.perf_counter()
            if left <= 0:
                break
            if left > 0.001:
                if self._wake.wait(left - SPIN_S):
                    self._wake.clear()
                    t.drain()
        pace.errors.append(time.perf_counter() - next_wall)
        return next_wall

"""KILL, faults and the safe state of the live session: nothing may take the loop down or leave
the motors without an off switch.

- a tick that raises is a *fault*: it is reported and the loop goes on; :data:`FAULT_TICKS`
  failed ticks in a row in a control stage put the flight in the safe state -- KILL in the
  simulator, the failsafe on a link (set points stop, the vehicle is asked to land);
- KILL is a path of its own: any thread, under :attr:`Safety.lock` only, never through the
  loop's queue -- it answers with the loop stuck or dead. The session swaps runs under the same
  lock, so a KILL always acts on the run in force.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Any

from ..loop.runs import Run
from .status import Fault, LoopView, SafeState

log = logging.getLogger(__name__)

FAULT_TICKS = 8  # failed control ticks in a row (0.1 s at 80 Hz) before the safe state
CONTROL_STAGES = ("plant", "scenario", "controller")


@dataclass(frozen=True)
class LoopHealth:
    """What the loop's supervisor knows: restarts, when it got stuck (None: it is not)."""

    restarts: int
    stuck_since: float | None


class Safety:
    """The KILL generation and record, the faults the loop survived, the safe state."""

    def __init__(self) -> None:
        #: held by KILL and by the session's swap of runs
        self.lock = threading.Lock()
        #: bumped by each KILL: commands sent before it are cancelled, the pilot disarmed once
        self.generation = 0
        self._seen = 0
        #: the last KILL (t s plant time, wall time, reason) while it holds, else None
        self.killed: dict[str, Any] | None = None
        #: faults the loop survived, newest last: t (s), wall, stage, error
        self.faults: deque[dict[str, Any]] = deque(maxlen=50)
        self.fault_count = 0
        self._streak = 0
        self._last_fault_key: tuple[str, str] | None = None
        #: why the motors were cut / the failsafe triggered (t, wall, reason), or None
        self.safe_state: dict[str, Any] | None = None
        #: what the supervisor last had to say (stuck, restarted)
        self.loop_note = ""

    # ---- KILL ---------------------------------------------------------------------------------
    def kill_locked(self, run: Run, reason: str) -> dict[str, Any]:
        """Lock held: motors off on ``run`` now, a new generation, the kill record (with the
        error if the plant could not be told: reported with the kill, never lost in a 500)."""
        error = None
        try:
            run.kill()
        except Exception as exc:  # see above
            error = f"the forced disarm could not be sent: {type(exc).__name__}: {exc}"
            log.exception("KILL on the link failed")
        self.generation += 1
        self.killed = {"t": round(run.time, 3), "wall": time.time(), "reason": reason}
        if error:
            self.killed["error"] = error
        return self.killed

    def take_new_kill(self) -> dict[str, Any] | None:
        """Lock held (loop thread): the KILL not seen yet, once, else None."""
        if self.generation == self._seen:
            return None
        self._seen = self.generation
        return self.killed

    def new_flight(self) -> None:
        """Lock held: a new flight starts disarmed, not killed, with no safe state."""
        self._seen = self.generation
        self.killed = None
        self.safe_state = None
        self._streak = 0

    # ---- faults -------------------------------------------------------------------------------
    def record_fault(self, stage: str, message: str, t: float) -> dict[str, Any]:
        entry = {"t": round(t, 3), "wall": time.time(), "stage": stage, "error": message}
        self.faults.append(entry)
        self.fault_count += 1
        return entry

    def tick_ok(self) -> None:
        self._streak = 0

    def fault(self, exc: Exception, stage: str, run: Run) -> str | None:
        """A tick (or its telemetry) raised: recorded; returns the reason to go to the safe
        state when a control stage has failed FAULT_TICKS times in a row, else None."""
        message = f"{type(exc).__name__}: {exc}"
        self.record_fault(stage, message, run.time)
        key = (stage, message)
        if key != self._last_fault_key:  # the first of a run of identical faults, with its traceback
            log.error("loop fault in the %s stage", stage, exc_info=exc)
            self._last_fault_key = key
        if stage in CONTROL_STAGES:
            self._streak += 1
            if self._streak >= FAULT_TICKS and not self.in_safe_state(run):
                return f"{self._streak} ticks in a row failed in the {stage} stage ({message})"
        return None

    def in_safe_state(self, run: Run) -> bool:
        return run.in_safe_state(self.killed is not None)

    def note_safe_state(self, run: Run, reason: str) -> None:
        self.safe_state = {"t": round(run.time, 3), "wall": time.time(), "reason": reason}
        log.error("safe state: %s", reason)

    # ---- what the page shows ------------------------------------------------------------------
    def loop_view(self, health: LoopHealth, cycles: int, state: str | None = None, **extra: Any) -> LoopView:
        """The loop's health for the status; ``extra``: a stuck loop's ``stuck_s`` and ``stage``."""
        if state is None:
            state = "stuck" if health.stuck_since is not None else ("restarted" if health.restarts else "running")
        return LoopView.model_construct(
            state=state,
            cycles=cycles,
            faults=self.fault_count,
            last_fault=Fault.model_construct(**self.faults[-1]) if self.faults else None,
            restarts=health.restarts,
            note=self.loop_note,
            safe_state=SafeState.model_construct(**self.safe_state) if self.safe_state is not None else None,
            **extra,
        )

    def alert(self, health: LoopHealth, recorder_error: str | None) -> str | None:
        """One line for the page when something needs the user's attention, else None."""
        parts = []
        if self.safe_state is not None:
            parts.append(f"SAFE STATE at t = {self.safe_state['t']:.1f} s: {self.safe_state['reason']}")
        elif self.killed is not None:
            parts.append(f"KILLED at t = {self.killed['t']:.1f} s ({self.killed['reason']}): motors off")
        if self.loop_note and (health.stuck_since is not None or health.restarts):
            parts.append(self.loop_note)
        f = self.faults[-1] if self.faults else None
        if f is not None and self.safe_state is None:
            parts.append(f"fault in {f['stage']} at t = {f['t']:.1f} s: {f['error']}")
        if recorder_error:
            parts.append(f"recording stopped: {recorder_error}")
        return " · ".join(parts) or None

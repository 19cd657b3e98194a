"""The console's arming sequence and the KILL repeats, apart from the link and its thread.

:class:`MavlinkPlant.arm() <tmdc_console.hil.plant.MavlinkPlant.arm>` starts an
:class:`ArmingSequence`; the plant's I/O thread calls :meth:`ArmingSequence.update` with the
time and what it has seen of the vehicle (:class:`Seen`), and does what the returned
:class:`Step` says: send the offboard or the arming request, report the vehicle armed, or give
up with a reason. The sequence (PX4's offboard rule: set points first, then the mode, then arm):

1. ``stream``: set points streaming for ``warmup`` s (PX4's proof of life); none within
   ``warmup + timeout`` s fails it;
2. ``offboard``: DO_SET_MODE OFFBOARD every 0.5 s until the HEARTBEAT says OFFBOARD; a refusal
   (COMMAND_ACK not ACCEPTED / IN_PROGRESS) or ``timeout`` s fail it;
3. ``arm``: ARM_DISARM 1 every 0.5 s until the HEARTBEAT says armed; leaving offboard, a refusal
   or ``timeout`` s fail it.

:class:`KillRepeat` is when a force-disarm is sent again after ``kill()`` (in case one is lost).
Times are the plant's monotonic clock (s); nothing here reads a clock or does I/O.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

MAV_RESULT_ACCEPTED, MAV_RESULT_IN_PROGRESS = 0, 5
MAV_CMD_DO_SET_MODE, MAV_CMD_ARM_DISARM = 176, 400
STREAM_GAP = 0.5  # s: a pause this long ends the set-point stream (PX4 wants > 2 Hz)
REQUEST_EVERY = 0.5  # s between two offboard (or two arming) requests
KILL_REPEAT = (0.0, 0.1, 0.25, 0.5, 1.0)  # s after kill(): force-disarm sent again, in case one is lost


@dataclass(frozen=True)
class Seen:
    """What the sequence looks at: since when set points stream without a gap (None: they do
    not), the vehicle's mode and armed flag (its latest HEARTBEAT), and ``ack(command, since)``:
    the MAV_RESULT of that command's latest COMMAND_ACK if it came at or after ``since`` (else None)."""

    streaming_since: float | None
    mode: str
    armed: bool
    ack: Callable[[int, float], int | None]


@dataclass(frozen=True)
class Step:
    """What to do now: send ``request`` (MAV_CMD_DO_SET_MODE = ask for OFFBOARD, MAV_CMD_ARM_DISARM
    = ask to arm), or the sequence has ended: ``armed``, or ``failed`` (the reason)."""

    request: int | None = None
    armed: bool = False
    failed: str = ""


WAIT = Step()


class ArmingSequence:
    """One arming attempt, started at ``now``; ``step`` is what it waits for (stream, offboard, arm)."""

    def __init__(self, now: float, warmup: float, timeout: float) -> None:
        self.warmup, self.timeout = warmup, timeout
        self.step = "stream"
        self.since = now
        self.last_request = -1.0
        self.requested_at = 0.0

    def _next(self, step: str, now: float) -> None:
        self.step, self.since, self.last_request = step, now, -1.0

    def _request(self, now: float, command: int) -> Step:
        if now - self.last_request >= REQUEST_EVERY:
            self.last_request = now
            self.requested_at = now
            return Step(request=command)
        return WAIT

    def update(self, now: float, seen: Seen) -> Step:
        if self.step == "stream":
            since = seen.streaming_since
            if since is not None and now - since >= self.warmup:
                self._next("offboard", now)
            elif now - self.since > self.warmup + self.timeout:
                return Step(failed="no set points streamed: the control loop is not running")
            return WAIT
        if self.step == "offboard":
            if seen.mode == "OFFBOARD":
                self._next("arm", now)
                return WAIT
            res = seen.ack(MAV_CMD_DO_SET_MODE, self.requested_at)
            if res is not None and res not in (MAV_RESULT_ACCEPTED, MAV_RESULT_IN_PROGRESS):
                return Step(failed=f"offboard refused (MAV_RESULT {res})")
            if now - self.since > self.timeout:
                return Step(failed="the vehicle did not switch to offboard")
            return self._request(now, MAV_CMD_DO_SET_MODE)
        if seen.mode != "OFFBOARD":
            return Step(failed=f"the vehicle left offboard while arming (now {seen.mode})")
        if seen.armed:
            return Step(armed=True)
        res = seen.ack(MAV_CMD_ARM_DISARM, self.requested_at)
        if res is not None and res not in (MAV_RESULT_ACCEPTED, MAV_RESULT_IN_PROGRESS):
            return Step(failed=f"arming refused (MAV_RESULT {res})")
        if now - self.since > self.timeout:
            return Step(failed="the vehicle did not arm")
        return self._request(now, MAV_CMD_ARM_DISARM)


class KillRepeat:
    """The force-disarm after ``kill()``: sent at once, then again ``schedule`` s after it."""

    def __init__(self, schedule: tuple[float, ...] = KILL_REPEAT) -> None:
        self.schedule = schedule
        self.at: float | None = None
        self.sent = 0

    def start(self, now: float) -> None:
        self.at, self.sent = now, 0

    def stop(self) -> None:
        self.at = None

    def due(self, now: float) -> bool:
        """Whether the next force-disarm is due at ``now`` (the caller sends it and calls :meth:`sent_one`)."""
        return self.at is not None and self.sent < len(self.schedule) and now - self.at >= self.schedule[self.sent]

    def sent_one(self) -> None:
        self.sent += 1

"""Checks between the controller and the link: command limits and state freshness.

Everything here is pure (no I/O) so it is tested on its own; :class:`~.plant.MavlinkPlant`
applies it in this order before a set point may leave: kill/failsafe latch -> dry run -> armed
(or arming) -> fresh state -> geofence -> thrust, tilt and yaw-rate limits.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from ..core.types import Command
from .profile import Safety


@dataclass(frozen=True)
class Limited:
    """A command after the limits: thrust % of max, roll/pitch rad (ZYX, FLU), yaw rate rad/s
    (FLU z). ``clipped`` names the fields the limits changed."""

    thrust: float
    roll: float
    pitch: float
    yaw_rate: float
    clipped: tuple[str, ...] = ()


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


def limit_command(cmd: Command, safety: Safety) -> Limited | None:
    """Clamp thrust to [thrust_min, thrust_max] %, roll* and pitch* each to +-max_tilt rad and
    the yaw rate to +-max_yaw_rate rad/s. None when any field is not finite (never sent)."""
    vals = (cmd.thrust, cmd.roll, cmd.pitch, cmd.yaw_rate)
    if not all(math.isfinite(float(v)) for v in vals):
        return None
    thrust = _clip(float(cmd.thrust), safety.thrust_min, safety.thrust_max)
    roll = _clip(float(cmd.roll), -safety.max_tilt, safety.max_tilt)
    pitch = _clip(float(cmd.pitch), -safety.max_tilt, safety.max_tilt)
    yaw_rate = _clip(float(cmd.yaw_rate), -safety.max_yaw_rate, safety.max_yaw_rate)
    clipped = tuple(
        name
        for name, a, b in zip(("thrust", "roll", "pitch", "yaw_rate"), vals, (thrust, roll, pitch, yaw_rate), strict=True)
        if a != b
    )
    return Limited(thrust, roll, pitch, yaw_rate, clipped)


class Freshness:
    """Per state stream: refuse samples whose vehicle time stamp is not newer than the last one
    (out of order, duplicated, or a vehicle clock that went back), and samples that arrive
    delayed by more than ``stale_after`` s. A clock that jumped (a reboot, one stamp far ahead)
    is followed after :attr:`JUMP_SAMPLES` samples, so it cannot lock the stream out for good.

    The delay of a sample is its (arrival - vehicle stamp) minus the smallest such offset seen
    over the last ``window`` s: the link's best case. Crystal drift (~50 ppm) moves that minimum
    by well under a millisecond over the window, far below any useful ``stale_after``.
    """

    #: consecutive samples, in order among themselves and each more than ``stale_after`` behind
    #: the last accepted stamp, that make a clock jump: the stream is followed from there on
    JUMP_SAMPLES = 5

    def __init__(self, stale_after: float, window: float = 10.0) -> None:
        self.stale_after = stale_after
        self.window = window
        self.last: float | None = None
        self.jumps = 0  #: clock jumps followed (a vehicle reboot, a glitched stamp far ahead)
        self._mins: deque[tuple[int, float]] = deque()  # (1-s bucket of arrival time, min offset)
        self._behind: list[float] = []  # stamps of the current run of samples far behind `last`

    def reset(self) -> None:
        self.last = None
        self._mins.clear()
        self._behind.clear()

    def _jumped(self, t_vehicle: float) -> bool:
        """One more sample behind ``last``: True once they make a clock jump (see JUMP_SAMPLES).

        Reordered or duplicated frames never do: they are within ``stale_after`` of ``last``
        (older ones would be stale anyway), or an accepted sample comes between them."""
        if self.last - t_vehicle <= self.stale_after or (self._behind and t_vehicle <= self._behind[-1]):
            self._behind.clear()
        if self.last - t_vehicle > self.stale_after:
            self._behind.append(t_vehicle)
        return len(self._behind) >= self.JUMP_SAMPLES

    def check(self, t_vehicle: float, t_rx: float) -> str | None:
        """None to accept, else the reason: ``out_of_order`` or ``stale``. Times in s."""
        if self.last is not None and t_vehicle <= self.last:
            if not self._jumped(t_vehicle):
                return "out_of_order"
            self.reset()  # the vehicle's clock jumped: its new time is followed from here
            self.jumps += 1
        self._behind.clear()
        self.last = t_vehicle
        off = t_rx - t_vehicle
        bucket = int(t_rx)
        mins = self._mins
        if mins and mins[-1][0] == bucket:
            if off < mins[-1][1]:
                mins[-1] = (bucket, off)
        else:
            mins.append((bucket, off))
            while mins and mins[0][0] < bucket - self.window:
                mins.popleft()
        best = min(m for _, m in mins)
        return "stale" if off - best > self.stale_after else None

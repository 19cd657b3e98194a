"""Land detector: does the vehicle rest on the ground? From the estimate and what the
controller asks for, with hysteresis.

The controller needs this to hold its integrators at flight start (see tmdc_console.core), and
it commands idle thrust while "landed": a false "landed" in the air drops the vehicle. Height
alone cannot tell: the estimate is relative to the take-off point, and a vehicle that took off
from a stand and hovers below it (to pick a payload off the floor), or whose barometer drifted,
is low and still in the air. So, like PX4's detector, "low and still for ``dwell`` s" counts
only with evidence that the ground carries the vehicle -- either of:

- **unloaded**: the controller asks for less than ``unloaded`` times the thrust it flew on. A
  vehicle holding itself up needs its flown thrust; one given much less that does not sink is
  carried by the ground (PX4's "low thrust"). The flown thrust is a first-order average of the
  command (``tau`` s) while flying, held while the vehicle is low and still, so the wind-down on
  the ground does not drag it along.
- **in descent**: the controller's own velocity set point asks to go down by more than
  ``descent`` m/s, and the vehicle does not (PX4's "hit ground"). A landing is this; a hover
  holding its height is not. It keeps a landing's touchdown as prompt as height alone made it,
  for controllers that wind their thrust down slowly on the ground.

It declares "flying" once the vehicle has clearly left the ground: above ``high``, or above
``2 * low`` for ``dwell`` s. The second way out matters near the ground: a hover at z* = 0.10 m
that dips to a few mm could latch "landed", and a controller holding its integrators then
settles at 5-7 cm, under ``high`` -- without it the vehicle would never be "flying" again.
Without any command fed (a tool that has only the estimate) the height rule alone decides.
"""

from __future__ import annotations

import math


class LandDetector:
    """landed <- z < low and |v_z| < still, unloaded or in descent, for ``dwell`` s; flying <-
    z > high, or z > 2 low for ``dwell`` s. Heights in m above the take-off point, speeds in m/s
    (world, up), times in s; thrust in any unit, the same in every :meth:`command` call."""

    def __init__(
        self,
        low: float = 0.02,
        high: float = 0.08,
        still: float = 0.12,
        dwell: float = 0.3,
        unloaded: float = 0.85,
        tau: float = 1.0,
        descent: float = 0.05,
    ) -> None:
        self.low, self.high, self.still, self.dwell = low, high, still, dwell
        self.unloaded, self.tau, self.descent = unloaded, tau, descent
        self.landed = True
        self._since: float | None = None
        self._thrust = math.nan  # the last commanded thrust
        self._vz_sp = math.nan  # the last command's vertical velocity set point (m/s, up)
        self._flown = math.nan  # the thrust flown on (average while flying)
        self._t_flown: float | None = None

    def reset(self) -> None:
        self.landed = True
        self._since = None
        self._flown = math.nan
        self._t_flown = None

    def command(self, thrust: float, vz_sp: float = math.nan) -> None:
        """The collective thrust the controller asked for in its last command, and the vertical
        velocity set point (m/s, world up) it flew that command on."""
        self._thrust = float(thrust)
        self._vz_sp = float(vz_sp)

    def _follow_flown(self, t: float) -> None:
        thrust = self._thrust
        if not math.isfinite(thrust):
            return
        if self._t_flown is None:  # the first command aloft (the average is only ever kept with its time)
            self._flown = thrust
        else:
            k = min(1.0, max(0.0, t - self._t_flown) / self.tau)
            self._flown += k * (thrust - self._flown)
        self._t_flown = t

    def _carried(self) -> bool:
        """Evidence that the ground carries the vehicle (module docstring)."""
        # before any command and flight there is nothing to weigh: the height rule alone decides
        if not math.isfinite(self._flown):
            return True
        if self._vz_sp < -self.descent:  # NaN (no set point given) compares False
            return True
        return self._thrust < self.unloaded * self._flown

    def update(self, t: float, z: float, vz: float) -> bool:
        """Feed the estimated height (m, relative to take-off) and vertical speed (m/s)."""
        if self.landed:
            if z > 2.0 * self.low:
                self._since = t if self._since is None else self._since
                if z > self.high or t - self._since >= self.dwell:
                    self.landed = False
                    self._since = None
                    self._t_flown = None  # the average restarts from the first command aloft
            else:
                self._since = None
            return self.landed
        low_still = z < self.low and abs(vz) < self.still
        if not low_still:
            self._follow_flown(t)
            self._since = None
        elif self._carried():
            self._since = t if self._since is None else self._since
            if t - self._since >= self.dwell:
                self.landed = True
                self._since = None
        else:
            self._since = None  # low and still but holding itself up: a low hover
            self._t_flown = t
        return self.landed

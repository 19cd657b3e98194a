"""Land detector: does the vehicle rest on the ground? From the estimate alone, with hysteresis.

The controller needs this to hold its integrators at flight start (see tmdc_console.core).
Like PX4's, it declares "landed" only after the vehicle has been low and still for a while,
and "flying" once it has clearly left the ground: above ``high``, or above ``2 * low`` for
``dwell`` s. The second way out matters near the ground: a hover at z* = 0.10 m that dips to
a few mm can latch "landed", and a controller holding its integrators then settles at 5-7 cm,
under ``high`` -- without it the vehicle would never be "flying" again.
"""

from __future__ import annotations


class LandDetector:
    """landed <- z < low and |v_z| < still for ``dwell`` s; flying <- z > high, or z > 2 low for
    ``dwell`` s. Heights in m above the take-off point, speeds in m/s, times in s."""

    def __init__(self, low: float = 0.02, high: float = 0.08, still: float = 0.12, dwell: float = 0.3) -> None:
        self.low, self.high, self.still, self.dwell = low, high, still, dwell
        self.landed = True
        self._since: float | None = None

    def reset(self) -> None:
        self.landed = True
        self._since = None

    def update(self, t: float, z: float, vz: float) -> bool:
        """Feed the estimated height (m, relative to take-off) and vertical speed (m/s)."""
        if self.landed:
            if z > 2.0 * self.low:
                self._since = t if self._since is None else self._since
                if z > self.high or t - self._since >= self.dwell:
                    self.landed = False
                    self._since = None
            else:
                self._since = None
        elif z < self.low and abs(vz) < self.still:
            self._since = t if self._since is None else self._since
            if t - self._since >= self.dwell:
                self.landed = True
        else:
            self._since = None
        return self.landed

"""TMAF: Thrust Microstepping via Acceleration Feedback (the paper's Sec. III).

    e_a        = a* - a                                  (m/s^2)
    dGamma     = alpha e_a + beta de_a/dt                (% of max thrust, once per tick)
    Gamma_t    = Gamma_{t-1} + dGamma,  Gamma_0 at flight start

No mass, no gravity, no dt in the accumulation. de_a/dt is an Euler backward difference with dt
from timestamps, through the cosine-weighted filter; by default it differentiates the measured
acceleration (-da/dt, the paper's "jerk on the accelerometer") so a* steps do not kick.
An optional first-order low-pass on a (``options.tmaf_accel_filter``, off by default: not the
paper's law) is there for airframes whose rotor vibration aliases into the IMU.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .filters import BackwardDerivative, LowPass
from .gains import Gains

#: Reference rate of the paper's table (Hz): with rate compensation on, a microstep is scaled
#: by dt * REFERENCE_RATE so the same alpha gives the same bandwidth at any loop rate.
REFERENCE_RATE_HZ = 80.0


class TmafLaw:
    """TMAF on z only (``axes=1``, TMDC) or on x, y, z (``axes=3``, the TMAF + GT variant).

    ``gamma`` is the accumulated thrust vector (% of max thrust, world frame; a list of three
    floats); under one axis its x and y stay zero.
    """

    name = "tmaf"

    def __init__(self, axes: int, gains: Gains) -> None:
        if axes not in (1, 3):
            raise ValueError(f"TMAF runs on 1 (z) or 3 axes, got {axes}")
        self.axes = axes
        self.jerk = BackwardDerivative(3, int(gains.filter.window), gains.filter.zeta_m_deg)
        self.lowpass = LowPass(3, gains.tmaf.accel_cutoff_hz)
        self.gamma = [0.0, 0.0, gains.tmaf.gamma0]
        self.last_e = [0.0, 0.0, 0.0]
        self.last_step = [0.0, 0.0, 0.0]

    def reset(self, gains: Gains) -> None:
        """Back to flight start: Gamma = Gamma_0 on z, zero on x and y."""
        self.gamma = [0.0, 0.0, gains.tmaf.gamma0]
        self.jerk.reset()
        self.lowpass.reset()
        self.last_step = [0.0, 0.0, 0.0]

    def seed(self, force: Sequence[float], q: Sequence[float], gains: Gains) -> list[float]:
        """Bumpless start: take over ``force`` (%, world) as the accumulated thrust."""
        self.gamma = [float(v) for v in force] if self.axes == 3 else [0.0, 0.0, float(force[2])]
        return [0.0, 0.0, 0.0]

    def tick(self, q: Sequence[float], a: Sequence[float], dt: float, gains: Gains, fz_max: float, spool: bool) -> list[float]:
        """One TMAF tick.

        q: desired acceleration a* (m/s^2, world). a: measured acceleration, gravity removed
        (m/s^2, world, IMU rate). dt: s since the last tick. fz_max: ceiling of the vertical
        accumulator (%), so it never winds past what the thrust range can deliver. spool: the
        vehicle is still on the ground, climbing from rest -- only z accumulates.
        Returns the thrust vector Gamma (%, world).
        """
        t, lim = gains.tmaf, gains.limits
        # the optional input filter runs every tick, so switching it on in flight starts from
        # the current acceleration, not from a stale value
        self.lowpass.cutoff_hz = t.accel_cutoff_hz
        a_filtered = self.lowpass(a, dt)
        a = a_filtered if gains.options.tmaf_accel_filter else [float(v) for v in a]
        e = [float(q[i]) - a[i] for i in range(3)]
        de = self.jerk([-v for v in a] if gains.options.d_on_measurement else e, dt)
        alpha, beta = gains.vectors.alpha, gains.vectors.beta
        step = [alpha[i] * e[i] + beta[i] * de[i] for i in range(3)]
        if gains.options.tmaf_rate_compensation:
            scale = dt * REFERENCE_RATE_HZ
            step = [s * scale for s in step]
        step = [min(max(s, -t.max_step), t.max_step) for s in step]
        if self.axes == 1 or spool:
            step[0] = step[1] = 0.0
        g = [self.gamma[i] + step[i] for i in range(3)]
        g[2] = min(max(g[2], lim.thrust_min), fz_max)
        if self.axes == 3:
            fxy = float(np.hypot(g[0], g[1]))  # libm's hypot, as numpy computes it
            if fxy > gains.gt.max_fxy:
                k = gains.gt.max_fxy / fxy
                g[0], g[1] = g[0] * k, g[1] * k
        self.gamma = g
        self.last_e, self.last_step = e, step
        return list(g)

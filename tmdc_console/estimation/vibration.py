"""Accelerometer vibration from rotor imbalance, as a sampling IMU reports it.

Each rotor's imbalance is a force rotating in the rotor plane at the rotor's speed. Its size
grows with speed^2, i.e. with the rotor's thrust, and the speed with sqrt(thrust); the airframe
carries it to the IMU as an acceleration (body FLU, m/s^2): in x/y in quadrature (the rotating
vector, turning with the rotor's spin) and a share along z (blade flapping).

The IMU reports the mean acceleration over its sample window (its delta-velocity, the same
anti-aliasing the simulated IMU applies to the body's motion), so a vibration near a multiple
of the sample rate survives as a slow wobble: a 65 Hz rotor sampled at 80 Hz reads as a 15 Hz
oscillation at about a fifth of its size. That in-band alias is what makes raw accelerometer
feedback hard on real vehicles, and what a noise-only IMU model leaves out.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.gains import GRAVITY
from ..vehicle import VehicleSpec


class RotorVibration:
    """Vibration of ``n`` rotors.

    amplitude: peak acceleration (m/s^2) one rotor's imbalance gives at ``hover_thrust`` N;
    hz_at_hover: its rotation rate (Hz) at that thrust; vertical: z amplitude / x-y amplitude;
    spin: each rotor's direction (+1 / -1, as in the vehicle file). Phases come from ``rng``.
    """

    def __init__(
        self,
        amplitude: float,
        hz_at_hover: float,
        hover_thrust: float,
        spin: tuple[float, ...],
        rng: np.random.Generator,
        vertical: float = 0.5,
    ) -> None:
        if hover_thrust <= 0:
            raise ValueError(f"hover thrust per rotor must be positive, got {hover_thrust}")
        self.amplitude = amplitude
        self.omega_hover = 2.0 * math.pi * hz_at_hover
        self.hover_thrust = hover_thrust
        self.spin = tuple(float(s) for s in spin)
        self.vertical = vertical
        n = len(self.spin)
        self.phase = [float(x) for x in rng.uniform(0.0, 2.0 * math.pi, n)]
        self.z_lag = [float(x) for x in rng.uniform(0.0, 2.0 * math.pi, n)]  # flapping vs imbalance

    @classmethod
    def for_vehicle(cls, spec: VehicleSpec, rng: np.random.Generator) -> RotorVibration:
        """The vibration a vehicle file declares (``sensors.vibration*``), about its hover thrust."""
        s = spec.sensors
        return cls(s.vibration, s.vibration_hz, spec.mass * GRAVITY / 4.0, tuple(spec.rotor_spin), rng, s.vibration_vertical)

    def rotor_hz(self, thrust: float) -> float:
        """Rotation rate (Hz) of a rotor producing ``thrust`` N."""
        return self.omega_hover * math.sqrt(max(thrust, 0.0) / self.hover_thrust) / (2.0 * math.pi)

    def window_mean(self, thrusts: list[float] | tuple[float, ...], span: float) -> np.ndarray:
        """Mean vibration acceleration (m/s^2, body FLU) over one IMU sample window of ``span`` s
        starting at the rotors' current phases, each rotor at the given thrust (N) throughout;
        moves the phases on to the window's end."""
        ax = ay = az = 0.0
        for i, f in enumerate(thrusts):
            ratio = max(f, 0.0) / self.hover_thrust
            w = self.omega_hover * math.sqrt(ratio)
            a = self.amplitude * ratio
            ph = self.phase[i]
            x = w * span
            if x > 1e-9:
                # means of cos(ph + w tau) and sin(ph + w tau) over tau in [0, span]
                mc = (math.sin(ph + x) - math.sin(ph)) / x
                ms = (math.cos(ph) - math.cos(ph + x)) / x
                mz = (math.cos(ph + self.z_lag[i]) - math.cos(ph + self.z_lag[i] + x)) / x
            else:
                mc, ms, mz = math.cos(ph), math.sin(ph), math.sin(ph + self.z_lag[i])
            ax += a * mc
            ay += a * self.spin[i] * ms
            az += a * self.vertical * mz
            self.phase[i] = (ph + x) % (2.0 * math.pi)
        return np.array([ax, ay, az])

"""An emulated flight controller below TMDC: attitude P, rate PID and a quad-X mixer.

It takes what a real attitude-setpoint interface takes -- thrust (% of max), roll* and pitch*
(rad, ZYX at the current heading), yaw rate* (rad/s) -- and produces per-rotor thrust
commands (N). Like a PX4 or DJI autopilot it knows the nominal inertia of the vehicle it was
tuned on (frame + gripper) and mixes about that vehicle's CoG -- tuning with the arm on trims
out the arm's torque -- but it is never told about payloads or the CoG shift they cause: its
rate integrator absorbs that torque, as on the real aircraft.

Plain floats instead of numpy in the per-step path: this runs at 500 Hz inside a simulator
that must stay well above real time.
"""

from __future__ import annotations

import math

import numpy as np

from ..vehicle import VehicleSpec


class FlightController:
    """Attitude + rate control and mixing at ``spec.flight_controller.rate_hz``."""

    def __init__(self, spec: VehicleSpec) -> None:
        fc = spec.flight_controller
        self.dt = 1.0 / fc.rate_hz
        self.j = [float(x) for x in spec.inertia]
        self.att_p = fc.attitude_p
        self.kp, self.ki, self.kd = fc.rate_p, fc.rate_i, fc.rate_d
        self.i_max = fc.rate_i_max
        self.max_rate = fc.max_rate
        self.f_max = spec.rotors.max_thrust
        self.total_max = spec.max_total_thrust
        pos = spec.rotor_positions - spec.cog
        spin = spec.rotor_spin
        k = spec.rotors.torque_coefficient
        # [T, tau_x, tau_y, tau_z] = A f ;  tau = r x (0, 0, f) = (y f, -x f, 0), yaw reaction -spin k f
        a = np.vstack([np.ones(4), pos[:, 1], -pos[:, 0], -spin * k])
        self.allocation = np.linalg.inv(a).tolist()
        self.reset()

    def reset(self) -> None:
        self.integral = [0.0, 0.0, 0.0]
        self.prev_rate = [0.0, 0.0, 0.0]
        self.setpoint = (0.0, 0.0, 0.0, 0.0)  # thrust %, roll, pitch, yaw rate
        self.rate_sp = [0.0, 0.0, 0.0]
        self.armed = True

    def set_command(self, thrust_pct: float, roll: float, pitch: float, yaw_rate: float) -> None:
        """Latch a new attitude set point (as a MAVLink SET_ATTITUDE_TARGET would)."""
        if not all(math.isfinite(x) for x in (thrust_pct, roll, pitch, yaw_rate)):
            return  # a real autopilot rejects non-finite set points; keep the last good one
        self.setpoint = (min(max(thrust_pct, 0.0), 100.0), roll, pitch, yaw_rate)

    def step(self, roll: float, pitch: float, omega: tuple[float, float, float], integrate: bool = True) -> list[float]:
        """One control tick from the measured attitude (rad) and body rates (rad/s, FLU).

        Returns per-rotor thrust commands (N) in the vehicle's rotor order.
        integrate=False freezes the rate integrator (on the ground, as PX4 does before take-off).
        """
        thrust_pct, roll_sp, pitch_sp, yaw_rate_sp = self.setpoint
        if not self.armed:
            return [0.0, 0.0, 0.0, 0.0]
        # Attitude P on Euler errors, mapped to body rates (ZYX kinematics, yaw commanded as rate).
        e_r = roll_sp - roll
        e_p = pitch_sp - pitch
        sr, cr = math.sin(roll), math.cos(roll)
        sp, cp = math.sin(pitch), math.cos(pitch)
        d_roll = self.att_p[0] * e_r
        d_pitch = self.att_p[1] * e_p
        rate_sp = [
            d_roll - sp * yaw_rate_sp,
            cr * d_pitch + sr * cp * yaw_rate_sp,
            -sr * d_pitch + cr * cp * yaw_rate_sp,
        ]
        torque = [0.0, 0.0, 0.0]
        dt = self.dt
        for i in range(3):
            m = self.max_rate[i]
            r_sp = min(max(rate_sp[i], -m), m)
            e = r_sp - omega[i]
            if integrate:
                self.integral[i] = min(max(self.integral[i] + self.ki[i] * e * dt, -self.i_max), self.i_max)
            d = -(omega[i] - self.prev_rate[i]) / dt
            self.prev_rate[i] = omega[i]
            torque[i] = self.j[i] * (self.kp[i] * e + self.integral[i] + self.kd[i] * d)
            rate_sp[i] = r_sp
        self.rate_sp = rate_sp
        total = thrust_pct * 0.01 * self.total_max
        return self.mix(total, torque)

    def mix(self, total: float, torque: list[float]) -> list[float]:
        """Per-rotor thrust (N) for a total thrust (N) and body torques (N m) about the nominal
        CoG, with roll/pitch priority: yaw gives way first, then collective thrust."""
        mx = self.allocation
        f_max = self.f_max
        base = [mx[i][0] * total + mx[i][1] * torque[0] + mx[i][2] * torque[1] for i in range(4)]
        yaw = [mx[i][3] * torque[2] for i in range(4)]
        lo, hi = min(base), max(base)
        if hi - lo > f_max:  # even roll/pitch alone do not fit: shrink them about the mean
            mean = sum(base) / 4.0
            k = f_max / (hi - lo)
            base = [mean + (b - mean) * k for b in base]
            lo, hi = min(base), max(base)
        # shift the collective so roll/pitch fit (thrust gives way to attitude)
        if lo < 0.0:
            base = [b - lo for b in base]
        elif hi > f_max:
            base = [b - (hi - f_max) for b in base]
        # as much yaw as fits
        k = 1.0
        for b, y in zip(base, yaw, strict=True):
            if y > 0 and b + y > f_max:
                k = min(k, (f_max - b) / y)
            elif y < 0 and b + y < 0.0:
                k = min(k, -b / y)
        k = max(k, 0.0)
        return [min(max(b + k * y, 0.0), f_max) for b, y in zip(base, yaw, strict=True)]

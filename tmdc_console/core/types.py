"""What goes into the controller and what comes out of it.

Conventions for the whole project (the paper's):
- world frame W: FLU/ENU, z up, fixed at take-off; body frame B: FLU at the CoG;
- SI units; angles in rad, Euler ZYX (yaw psi, then pitch theta, then roll phi);
- thrust: percent of the vehicle's maximum total thrust, linear in force (0-100 %);
- ``a`` is the measured linear acceleration in the world frame with gravity removed, at the
  IMU rate -- *not* an EKF-smoothed value (TMAF feeds on its fast changes).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

Vec3 = np.ndarray  # shape (3,), float


def vec3(x: object = (0.0, 0.0, 0.0)) -> Vec3:
    """A float array of shape (3,), copied, so callers can keep mutating their own."""
    if type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (3,):
        return x.copy()  # the common case, several times per controller call: no conversion
    a = np.array(x, dtype=float)
    return a if a.shape == (3,) else a.reshape(3)  # reshape only to refuse what is not 3 numbers


_ZERO3 = (0.0, 0.0, 0.0)


class AxisMode(StrEnum):
    """How one translational axis is commanded."""

    POSITION = "position"  #: p* is tracked; PID_p makes v*
    VELOCITY = "velocity"  #: v* is given (visual servoing, take-off, landing); PID_p idle


@dataclass(frozen=True)
class Estimate:
    """State estimate at time ``t`` (s, the caller's clock -- any monotonic time base).

    p: position (m, world). v: velocity (m/s, world). a: linear acceleration with gravity
    removed (m/s^2, world, IMU rate). roll/pitch/yaw (rad, ZYX). omega: body rates (rad/s, FLU
    body frame). on_ground: the caller's land detector says the vehicle rests on the ground.
    """

    t: float
    p: Vec3 = field(default_factory=vec3)
    v: Vec3 = field(default_factory=vec3)
    a: Vec3 = field(default_factory=vec3)
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    omega: Vec3 = field(default_factory=vec3)
    on_ground: bool = False

    def __init__(
        self,
        t: float,
        p: Vec3 = _ZERO3,
        v: Vec3 = _ZERO3,
        a: Vec3 = _ZERO3,
        roll: float = 0.0,
        pitch: float = 0.0,
        yaw: float = 0.0,
        omega: Vec3 = _ZERO3,
        on_ground: bool = False,
    ) -> None:
        # written out (dataclass keeps a class's own __init__): one Estimate per controller
        # call, and a frozen dataclass's generated __init__ sets each field through
        # object.__setattr__ -- this is 40 % cheaper
        self.__dict__.update(
            t=t, p=vec3(p), v=vec3(v), a=vec3(a), roll=roll, pitch=pitch, yaw=yaw, omega=vec3(omega), on_ground=on_ground
        )


@dataclass(frozen=True)
class Setpoint:
    """What the vehicle should do: a mode per axis (x, y, z) plus heading.

    p: position set point (m, world), used on axes in POSITION mode. v: velocity (m/s, world):
    the set point on VELOCITY axes, a feed-forward added to PID_p's output on POSITION axes.
    yaw: heading set point (rad, world).
    """

    p: Vec3 = field(default_factory=vec3)
    v: Vec3 = field(default_factory=vec3)
    yaw: float = 0.0
    modes: tuple[AxisMode, AxisMode, AxisMode] = (AxisMode.POSITION,) * 3

    def __post_init__(self) -> None:
        object.__setattr__(self, "p", vec3(self.p))
        object.__setattr__(self, "v", vec3(self.v))
        modes = self.modes if type(self.modes) is tuple and all(type(m) is AxisMode for m in self.modes) else None
        modes = modes or tuple(AxisMode(m) for m in self.modes)
        if len(modes) != 3:
            raise ValueError(f"Setpoint.modes needs one mode per axis (x, y, z), got {len(modes)}")
        object.__setattr__(self, "modes", modes)

    @classmethod
    def hover(cls, x: float = 0.0, y: float = 0.0, z: float = 0.5, yaw: float = 0.0) -> Setpoint:
        """Position mode on all axes (the paper's hover: x* = y* = 0, z* = 0.5 m)."""
        return cls(p=(x, y, z), yaw=yaw)

    @classmethod
    def vertical_velocity(cls, vz: float, x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> Setpoint:
        """Position mode in x, y and velocity mode in z (the paper's take-off and landing)."""
        return cls(
            p=(x, y, 0.0),
            v=(0.0, 0.0, vz),
            yaw=yaw,
            modes=(AxisMode.POSITION, AxisMode.POSITION, AxisMode.VELOCITY),
        )


@dataclass(frozen=True)
class Diagnostics:
    """Internals of one call, for plots and logs. Held values are those of the last tick.

    v_sp: v* (m/s, world). a_sp: a* = q (m/s^2, world; under DMC x/y are in the heading frame).
    e_a: acceleration error (m/s^2). d_gamma: last microstep or thrust change (%).
    gamma: accumulated thrust f_z (%). ticked: names of the loops that ticked in this call.
    """

    v_sp: Vec3
    a_sp: Vec3
    e_a: Vec3
    d_gamma: float
    gamma: float
    ticked: frozenset[str]

    def __init__(self, v_sp: Vec3, a_sp: Vec3, e_a: Vec3, d_gamma: float, gamma: float, ticked: frozenset[str]) -> None:
        # one per controller call: set in one go, as Estimate
        self.__dict__.update(v_sp=v_sp, a_sp=a_sp, e_a=e_a, d_gamma=d_gamma, gamma=gamma, ticked=ticked)


@dataclass(frozen=True)
class Command:
    """What an attitude-setpoint interface takes (e.g. MAVLink SET_ATTITUDE_TARGET).

    thrust: % of max total thrust (0-100, linear in force). roll, pitch: rad, ZYX Euler, FLU.
    yaw_rate: rad/s about body z (FLU, counter-clockwise seen from above is positive).
    """

    t: float
    thrust: float
    roll: float
    pitch: float
    yaw_rate: float
    diag: Diagnostics

    def __init__(self, t: float, thrust: float, roll: float, pitch: float, yaw_rate: float, diag: Diagnostics) -> None:
        self.__dict__.update(t=t, thrust=thrust, roll=roll, pitch=pitch, yaw_rate=yaw_rate, diag=diag)

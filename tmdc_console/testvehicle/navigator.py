"""The test vehicle's own position controller and the AUTO modes it flies on it.

:class:`PositionController` is PX4's multicopter cascade (``mc_pos_control``) on the vehicle's
own estimate: position P (MPC_XY_P, MPC_Z_P) -> velocity PI (MPC_*_VEL_P_ACC / _I_ACC) ->
acceleration -> collective thrust about MPC_THR_HOVER and a tilt (<= MPC_TILTMAX_AIR). Its
output is what the emulated flight controller takes from OFFBOARD: thrust %, roll, pitch (ENU/
FLU ZYX, rad) and a yaw rate (rad/s).

:class:`Navigator` turns the mode into set points, as PX4's navigator does:

- AUTO.LOITER (Hold): hold the position where the mode was entered;
- AUTO.TAKEOFF: climb at MPC_TKO_SPEED to the take-off altitude, then Hold;
- AUTO.LAND: descend at MPC_LAND_SPEED, at MPC_LAND_CRWL below MPC_LAND_ALT3, idle once landed;
- AUTO.RTL: climb to RTL_RETURN_ALT above home (if lower), fly home at MPC_XY_CRUISE, descend
  to RTL_DESCEND_ALT, wait RTL_LAND_DELAY (< 0: hold there), land.

All positions are ENU (m) in the vehicle's local frame (origin where it booted).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.frames import wrap_angle
from ..core.gains import GRAVITY
from .params import Params

ACCEPT_Z = 0.15  # m: altitude reached (take-off, RTL climb / descent)
ACCEPT_XY = 0.3  # m: position reached (RTL return)


@dataclass
class Target:
    """A position set point (ENU m) with optional velocity limits (m/s)."""

    p: np.ndarray
    yaw: float | None = None
    v_up: float | None = None
    v_dn: float | None = None
    v_xy: float | None = None
    vz_ff: float | None = None  #: fly this vertical speed instead of the z position (landing)
    v: np.ndarray | None = None  #: fly this velocity (ENU m/s) instead of the position (offboard velocity)


class PositionController:
    """PX4-style position/velocity cascade; the gains are read from the parameters on every call."""

    def __init__(self, params: Params) -> None:
        self.params = params
        self.i = np.zeros(3)

    def reset(self) -> None:
        self.i = np.zeros(3)

    def update(
        self, dt: float, p: np.ndarray, v: np.ndarray, rpy: tuple[float, float, float], t: Target
    ) -> tuple[float, float, float, float]:
        """(thrust %, roll, pitch, yaw rate) towards ``t`` from the estimate (ENU p m, v m/s)."""
        P = self.params
        v_xy_max = t.v_xy if t.v_xy is not None else P["MPC_XY_CRUISE"]
        v_up = t.v_up if t.v_up is not None else P["MPC_Z_VEL_MAX_UP"]
        v_dn = t.v_dn if t.v_dn is not None else P["MPC_Z_VEL_MAX_DN"]
        e = t.p - p
        v_sp = np.array([P["MPC_XY_P"] * e[0], P["MPC_XY_P"] * e[1], P["MPC_Z_P"] * e[2]]) if t.v is None else t.v.copy()
        n = math.hypot(v_sp[0], v_sp[1])
        if n > v_xy_max:
            v_sp[:2] *= v_xy_max / n
        if t.vz_ff is not None:
            v_sp[2] = t.vz_ff
        v_sp[2] = min(max(v_sp[2], -v_dn), v_up)
        ev = v_sp - v
        kp = np.array([P["MPC_XY_VEL_P_ACC"], P["MPC_XY_VEL_P_ACC"], P["MPC_Z_VEL_P_ACC"]])
        ki = np.array([P["MPC_XY_VEL_I_ACC"], P["MPC_XY_VEL_I_ACC"], P["MPC_Z_VEL_I_ACC"]])
        a = kp * ev + self.i
        self.i = np.clip(self.i + ki * ev * dt, -3.0, 3.0)  # m/s^2: anti-windup bound
        az = max(a[2] + GRAVITY, 0.2 * GRAVITY)  # never ask for less than 20 % of hover
        yaw = rpy[2]
        c, s = math.cos(yaw), math.sin(yaw)
        fwd, left = c * a[0] + s * a[1], -s * a[0] + c * a[1]
        tilt_max = math.radians(P["MPC_TILTMAX_AIR"])
        h = math.hypot(fwd, left)
        if h > az * math.tan(tilt_max):  # keep altitude first: scale the horizontal demand
            k = az * math.tan(tilt_max) / h
            fwd, left = fwd * k, left * k
        pitch = math.atan2(fwd, az)  # FLU: positive pitch = nose down = forward
        roll = math.atan2(-left, math.hypot(fwd, az))
        thrust = 100.0 * P["MPC_THR_HOVER"] * math.sqrt(fwd * fwd + left * left + az * az) / GRAVITY
        yaw_rate = 0.0
        if t.yaw is not None:
            lim = math.radians(P["MPC_YAWRAUTO_MAX"])
            yaw_rate = min(max(2.0 * wrap_angle(t.yaw - yaw), -lim), lim)
        return min(thrust, 100.0), roll, pitch, yaw_rate


class Navigator:
    """The AUTO modes' set points (module docstring)."""

    def __init__(self, params: Params) -> None:
        self.params = params
        self.ctl = PositionController(params)
        self.mode = ""
        self.phase = ""
        self.target: Target | None = None
        self.home = np.zeros(3)
        self.takeoff_alt: float | None = None  #: relative to home (m); None: MIS_TAKEOFF_ALT
        self.land_xy: np.ndarray | None = None
        self._delay_until: float | None = None
        self.done = ""  #: "takeoff" once a take-off has reached its altitude (the vehicle switches to Hold)

    def enter(self, mode: str, p: np.ndarray, yaw: float) -> None:
        """A new mode, from the estimate at that moment."""
        prev, prev_done = self.mode, self.done
        self.mode, self.done = mode, ""
        self.ctl.reset()
        P = self.params
        if mode == "AUTO.TAKEOFF":
            alt = self.takeoff_alt if self.takeoff_alt is not None else P["MIS_TAKEOFF_ALT"]
            self.phase = "climb"
            self.target = Target(np.array([p[0], p[1], self.home[2] + alt]), yaw, v_up=P["MPC_TKO_SPEED"])
        elif mode == "AUTO.LAND":
            xy = self.land_xy if self.land_xy is not None else p[:2]
            self.phase = "land"
            self.target = Target(np.array([xy[0], xy[1], p[2]]), yaw)
        elif mode == "AUTO.RTL":
            z = max(p[2], self.home[2] + P["RTL_RETURN_ALT"])
            self.phase = "climb"
            self.target = Target(np.array([p[0], p[1], z]), yaw)
        elif mode == "AUTO.LOITER" and prev == "AUTO.TAKEOFF" and prev_done == "takeoff" and self.target is not None:
            self.phase = "hold"  # PX4: a finished take-off loiters at the take-off point
            self.target = Target(self.target.p.copy(), self.target.yaw)
        else:  # AUTO.LOITER and the failsafe holds
            self.phase = "hold"
            self.target = Target(np.array(p, dtype=float), yaw)
        self.takeoff_alt = None
        self.land_xy = None

    def reposition(self, p: np.ndarray) -> None:
        """Hold somewhere else (MAV_CMD_DO_REPOSITION in Hold)."""
        if self.target is not None:
            self.target.p = np.array(p, dtype=float)

    def update(
        self, now: float, dt: float, p: np.ndarray, v: np.ndarray, rpy: tuple[float, float, float], landed: bool
    ) -> tuple[float, float, float, float]:
        P = self.params
        t = self.target
        if t is None:
            self.enter("AUTO.LOITER", p, rpy[2])
            t = self.target
        if self.mode == "AUTO.TAKEOFF" and abs(p[2] - t.p[2]) < ACCEPT_Z:
            self.done = "takeoff"
        elif self.mode == "AUTO.RTL":
            self._rtl(now, p)
        if self.phase == "land":
            if landed:
                self.ctl.reset()
                return 0.0, 0.0, 0.0, 0.0  # on the ground: idle until the auto-disarm
            h = p[2] - self.home[2]
            t.vz_ff = -(P["MPC_LAND_CRWL"] if h < P["MPC_LAND_ALT3"] else P["MPC_LAND_SPEED"])
            t.v_dn = None
        return self.ctl.update(dt, p, v, rpy, t)

    def _rtl(self, now: float, p: np.ndarray) -> None:
        P, t = self.params, self.target
        if self.phase == "climb" and p[2] >= t.p[2] - ACCEPT_Z:
            self.phase = "return"
            t.p = np.array([self.home[0], self.home[1], t.p[2]])
        elif self.phase == "return" and math.hypot(p[0] - t.p[0], p[1] - t.p[1]) < ACCEPT_XY:
            self.phase = "descend"
            t.p = np.array([t.p[0], t.p[1], min(t.p[2], self.home[2] + P["RTL_DESCEND_ALT"])])
        elif self.phase == "descend" and p[2] <= t.p[2] + ACCEPT_Z:
            delay = P["RTL_LAND_DELAY"]
            if delay < 0:
                return  # hold at the descend altitude for ever (PX4: RTL_LAND_DELAY -1)
            if self._delay_until is None:
                self._delay_until = now + delay
            if now >= self._delay_until:
                self._delay_until = None
                self.phase = "land"

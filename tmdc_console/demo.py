"""A headless closed-loop demo: each preset flies a vertical point mass it is never told about.

This is also the smallest example of driving the controller from your own simulator: the
plant below is ten lines of physics, and :func:`fly` is the whole integration.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .core import PRESETS, Controller, Estimate, Setpoint, make_controller
from .core.gains import GRAVITY


@dataclass
class VerticalPointMass:
    """A mass on a vertical line: first-order motor lag, a ground at z = 0, optional IMU noise.

    thrust command (%) -> force = thrust_max * u / 100 (N) after the lag ``motor_tau`` (s).
    The accelerometer reads the true acceleration with gravity removed (m/s^2; zero at rest).
    """

    mass: float = 3.4
    thrust_max: float = 64.0
    motor_tau: float = 0.04
    z: float = 0.0
    vz: float = 0.0
    az: float = 0.0
    force: float = 0.0
    external: float = 0.0
    accel_noise: float = 0.0
    accel_bias: float = 0.0
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))

    @property
    def on_ground(self) -> bool:
        return self.z <= 1e-6 and self.vz <= 1e-6

    def step(self, thrust_pct: float, dt: float) -> None:
        target = self.thrust_max * min(max(thrust_pct, 0.0), 100.0) / 100.0
        self.force += (target - self.force) * (dt / (self.motor_tau + dt))
        a = (self.force + self.external) / self.mass - GRAVITY
        if self.z <= 0.0 and a < 0.0 and self.vz <= 0.0:
            a = 0.0  # resting on the ground
        self.vz += a * dt
        self.z += self.vz * dt
        if self.z < 0.0:
            self.z, self.vz = 0.0, 0.0
        self.az = a

    def estimate(self, t: float) -> Estimate:
        noise = self.rng.normal(0.0, self.accel_noise) if self.accel_noise else 0.0
        return Estimate(
            t=t, p=(0, 0, self.z), v=(0, 0, self.vz), a=(0, 0, self.az + self.accel_bias + noise), on_ground=self.on_ground
        )


def fly(
    ctrl: Controller,
    plant: VerticalPointMass,
    setpoint: Setpoint | Callable[[float], Setpoint],
    duration: float,
    dt: float = 0.001,
    t0: float = 0.0,
    events: tuple[tuple[float, Callable[[VerticalPointMass], None]], ...] | list = (),
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Close the loop for ``duration`` s at 1/dt Hz. ``setpoint`` may be a function of t;
    ``events`` are (time, action(plant)). Returns arrays t, z, thrust %, Gamma %."""
    n = int(round(duration / dt))
    ts, zs, th, gm = (np.empty(n) for _ in range(4))
    pending = sorted(events, key=lambda e: e[0])
    for k in range(n):
        t = t0 + k * dt
        while pending and pending[0][0] <= t:
            pending.pop(0)[1](plant)
        sp = setpoint(t) if callable(setpoint) else setpoint
        cmd = ctrl.update(plant.estimate(t), sp)
        plant.step(cmd.thrust, dt)
        ts[k], zs[k], th[k], gm[k] = t, plant.z, cmd.thrust, cmd.diag.gamma
    return ts, zs, th, gm


def takeoff_hover_grasp(preset: str, mass: float = 3.4, payload: float = 0.7, seed: int = 0) -> dict[str, float]:
    """Take off at v_z* = 0.2 m/s, hover at 0.5 m, grasp ``payload`` kg; return metrics (m, s, %)."""
    ctrl = make_controller(preset)
    plant = VerticalPointMass(mass=mass, accel_noise=0.08, rng=np.random.default_rng(seed))
    state = {"hover_since": None}

    def sp(t: float) -> Setpoint:
        if state["hover_since"] is None and plant.z >= 0.5:
            state["hover_since"] = t
        return Setpoint.hover() if state["hover_since"] is not None else Setpoint.vertical_velocity(0.2)

    ts, zs, th, _ = fly(ctrl, plant, sp, 14.0)
    reach = state["hover_since"] or ts[-1]
    hover = ts > reach + 2.0
    rmse = float(np.sqrt(np.mean((zs[hover] - 0.5) ** 2))) if hover.any() else float("nan")
    t_grasp = ts[-1] + 0.001
    ts2, zs2, th2, _ = fly(
        ctrl, plant, Setpoint.hover(), 12.0, t0=t_grasp, events=[(t_grasp + 1.0, lambda p: setattr(p, "mass", p.mass + payload))]
    )
    after = ts2 > t_grasp + 1.0
    err = np.abs(zs2 - 0.5)
    outside = np.flatnonzero(after & (err > 0.02))
    return {
        "liftoff_s": float(ts[np.argmax(zs > 0.005)]),
        "hover_rmse_m": rmse,
        "hover_thrust_pct": float(th[hover].mean()) if hover.any() else float("nan"),
        "grasp_peak_m": float(err[after].max()),
        "grasp_recovery_s": float(ts2[outside[-1]] - t_grasp - 1.0) if outside.size else 0.0,
        "final_error_m": float(err[-1]),
    }


def main() -> int:
    """Print a table: every preset, the same point mass and the same 0.7 kg grasp."""
    print("Closed-loop demo: 3.4 kg point mass (never told to the controller), 40 ms motor lag,")
    print("0.08 m/s^2 accelerometer noise; take off at 0.2 m/s, hover at 0.5 m, grasp 0.7 kg.\n")
    cols = ("liftoff_s", "hover_rmse_m", "hover_thrust_pct", "grasp_peak_m", "grasp_recovery_s", "final_error_m")
    print(f"{'preset':<9}" + "".join(f"{c:>18}" for c in cols))
    for name in PRESETS:
        r = takeoff_hover_grasp(name)
        print(f"{name:<9}" + "".join(f"{r[c]:>18.3f}" for c in cols))
    return 0

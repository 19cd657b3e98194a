"""A known synthetic flight (ground truth) for the importer tests: what a real vehicle would log.

Take-off to 1 m, hover, a grasp (thrust +20 %), a downward push, a 1 m move in x, hover, land.
Kinematics are exact; disturbances enter as accelerations through a damped position loop, so
the position, velocity, accelerometer and thrust agree with each other. Frames ENU/FLU.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tmdc_console.core.frames import euler_to_matrix

G = 9.81
DT = 0.001  # s: the truth is built at 1 kHz
YAW = 0.4  # rad, constant heading


def _smoothstep(t: np.ndarray, t0: float, t1: float) -> np.ndarray:
    """0 -> 1 quintic (minimum-jerk) between t0 and t1."""
    s = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


@dataclass
class Flight:
    """Ground truth of the flight; times in s from the start of the log."""

    seed: int = 0
    z_hover: float = 1.0
    t_liftoff: float = 2.0
    t_hover: float = 6.0  # climb ends
    t_grasp: float = 9.0
    t_push: float = 13.0
    push_accel: float = -4.0  # m/s^2 (down), for 0.3 s
    t_move: tuple[float, float] = (16.0, 19.0)  # x: 0 -> 1 m
    t_land: tuple[float, float] = (23.0, 27.0)
    duration: float = 30.0
    hover_pct: float = 50.0  # thrust % before the grasp
    grasp_ratio: float = 1.2  # thrust ratio after / before
    t: np.ndarray = field(init=False)
    p: np.ndarray = field(init=False)
    v: np.ndarray = field(init=False)
    a: np.ndarray = field(init=False)
    rpy: np.ndarray = field(init=False)
    thrust: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        t = self.t = np.arange(0.0, self.duration, DT)
        z = self.z_hover * (_smoothstep(t, self.t_liftoff, self.t_hover) - _smoothstep(t, *self.t_land))
        x = _smoothstep(t, *self.t_move)
        base = np.stack([x, 0.3 * np.ones_like(t), z], axis=1)
        # disturbance accelerations (z): the grasp's dip and the push, through a damped loop
        d = np.zeros_like(t)
        after = t >= self.t_grasp
        d[after] += -G * (1 - 1 / self.grasp_ratio) * np.exp(-(t[after] - self.t_grasp) / 0.25)
        d[(t >= self.t_push) & (t < self.t_push + 0.3)] += self.push_accel
        w, zeta = 3.0, 0.8
        e = np.zeros_like(t)
        ev = np.zeros_like(t)
        ea = np.zeros_like(t)
        for k in range(1, len(t)):
            ea[k - 1] = d[k - 1] - 2 * zeta * w * ev[k - 1] - w * w * e[k - 1]
            ev[k] = ev[k - 1] + ea[k - 1] * DT
            e[k] = e[k - 1] + ev[k] * DT
        ea[-1] = ea[-2]
        self.p = base.copy()
        self.p[:, 2] += e
        self.v = np.gradient(self.p, DT, axis=0)
        self.a = np.gradient(self.v, DT, axis=0)
        self.v[:, 2] = np.gradient(base[:, 2], DT) + ev
        self.a[:, 2] = np.gradient(np.gradient(base[:, 2], DT), DT) + ea
        pitch = self.a[:, 0] * np.cos(YAW) / G + self.a[:, 1] * np.sin(YAW) / G
        roll = -(-self.a[:, 0] * np.sin(YAW) + self.a[:, 1] * np.cos(YAW)) / G
        self.rpy = np.stack([roll, pitch, np.full_like(t, YAW)], axis=1)
        ratio = np.where(after, self.grasp_ratio, 1.0)
        flying = (t > self.t_liftoff - 0.5) & (t < self.t_land[1] + 0.3)
        self.thrust = np.where(flying, self.hover_pct * ratio * (1 + (self.a[:, 2] - d) / G), 0.0)

    # ---- sampled views -------------------------------------------------------------------------
    def at(self, times: np.ndarray) -> dict[str, np.ndarray]:
        """Truth interpolated at ``times`` (s): p, v, a, rpy, thrust, quat (w,x,y,z), f_body."""
        idx = np.clip(np.round(np.asarray(times) / DT).astype(int), 0, len(self.t) - 1)
        out = {k: getattr(self, k)[idx] for k in ("p", "v", "a", "rpy", "thrust")}
        from tmdc_console.core.frames import euler_to_quat

        out["quat"] = np.array([euler_to_quat(*r) for r in out["rpy"]])
        out["f_body"] = np.array([euler_to_matrix(*r).T @ (a + (0, 0, G)) for r, a in zip(out["rpy"], out["a"], strict=True)])
        return out

    def setpoints(self) -> list[tuple[float, str, tuple[float, float, float], tuple[float, float, float]]]:
        """(t, mode, p*, v*) changes: 'vz' = z in velocity mode, 'pos' = position on every axis."""
        return [
            (0.5, "vz", (0.0, 0.3, 0.0), (0.0, 0.0, 0.25)),
            (self.t_hover - 0.5, "pos", (0.0, 0.3, self.z_hover), (0.0, 0.0, 0.0)),
            (self.t_move[0], "pos", (1.0, 0.3, self.z_hover), (0.0, 0.0, 0.0)),
            (self.t_land[0], "vz", (1.0, 0.3, 0.0), (0.0, 0.0, -0.25)),
        ]

    def setpoint_at(self, t: float) -> tuple[str, tuple, tuple]:
        cur = self.setpoints()[0]
        for sp in self.setpoints():
            if sp[0] <= t:
                cur = sp
        return cur[1], cur[2], cur[3]

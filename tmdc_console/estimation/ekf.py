"""The estimator fusing 30 Hz delayed position with 80 Hz IMU, as on the paper's vehicle.

State x = [p (3), v (3), b (3)]: position (m) and velocity (m/s) in the world frame and an
accelerometer bias expressed in the world frame (m/s^2). The IMU's specific force, rotated
with the flight controller's attitude and with gravity removed, drives the prediction; SLAM
positions correct it. With attitude given by the autopilot the model is linear, so this is
the linear special case of the EKF.

Delayed fixes (the SLAM latency) are fused where they belong in time: the filter keeps a short
history, rewinds to the capture time, updates, and replays the stored IMU inputs.
"""

from __future__ import annotations

from collections import deque

import numpy as np


class PositionEkf:
    """Kalman filter on [p, v, b]; ``predict`` per IMU sample, ``update`` per position fix."""

    def __init__(
        self, accel_noise: float = 0.08, position_noise: float = 0.01, attitude_noise: float = 0.003, history_s: float = 0.5
    ) -> None:
        # per-sample acceleration variance (m/s^2)^2: sensor noise, attitude error tilting
        # gravity into x/y, and a little slack for what the model leaves out
        self.q_acc = accel_noise**2 + (attitude_noise * 9.81) ** 2 + 0.05**2
        self.q_bias = 0.002**2  # bias random walk per second
        self.r_pos = max(position_noise, 1e-3) ** 2
        self.history_s = history_s
        self._fq_cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self.reset()

    def reset(self, p0: np.ndarray | None = None) -> None:
        self.x = np.zeros(9)
        if p0 is not None:
            self.x[:3] = p0
        self.P = np.diag([0.05**2] * 3 + [0.05**2] * 3 + [0.1**2] * 3)
        self.t: float | None = None
        self.u = np.zeros(3)
        # (t after predict, x, P, u, dt) for the replay of delayed fixes
        self._hist: deque[tuple[float, np.ndarray, np.ndarray, np.ndarray, float]] = deque()

    @staticmethod
    def _fq(dt: float, q_acc: float, q_bias: float) -> tuple[np.ndarray, np.ndarray]:
        f = np.eye(9)
        f[0:3, 3:6] = np.eye(3) * dt
        f[0:3, 6:9] = -np.eye(3) * 0.5 * dt * dt
        f[3:6, 6:9] = -np.eye(3) * dt
        q = np.zeros((9, 9))
        g = np.array([0.5 * dt * dt, dt])
        for i in range(3):
            q[np.ix_([i, 3 + i], [i, 3 + i])] = np.outer(g, g) * q_acc
            q[6 + i, 6 + i] = q_bias * dt
        return f, q

    def _predict(self, x: np.ndarray, p: np.ndarray, u: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        key = round(dt, 9)
        fq = self._fq_cache.get(key)
        if fq is None:
            if len(self._fq_cache) > 64:  # jittery dt: do not grow without bound
                self._fq_cache.clear()
            fq = self._fq_cache[key] = self._fq(dt, self.q_acc, self.q_bias)
        f, q = fq
        b = np.zeros(9)
        b[0:3] = 0.5 * dt * dt * u
        b[3:6] = dt * u
        return f @ x + b, f @ p @ f.T + q

    def predict(self, t: float, accel_world: np.ndarray) -> None:
        """Propagate to time t (s) with the IMU's acceleration (world, gravity removed, m/s^2)."""
        u = np.asarray(accel_world, dtype=float)
        dt = 0.0 if self.t is None else t - self.t
        if dt > 0:
            self.x, self.P = self._predict(self.x, self.P, self.u, min(dt, 0.1))
        self.t, self.u = t, u
        self._hist.append((t, self.x.copy(), self.P.copy(), u, dt))
        while self._hist and self._hist[0][0] < t - self.history_s:
            self._hist.popleft()

    def update(self, t_capture: float, z: np.ndarray) -> None:
        """Fuse a position fix captured at ``t_capture`` (s), possibly in the past."""
        z = np.asarray(z, dtype=float)
        hist = self._hist
        idx = None
        for i in range(len(hist) - 1, -1, -1):
            if hist[i][0] <= t_capture:
                idx = i
                break
        if idx is None:  # older than the history (or no IMU yet): fuse now
            self.x, self.P = self._correct(self.x, self.P, z)
            return
        _, x, p, u, _ = hist[idx]
        x, p = self._correct(x, p, z)
        hist[idx] = (hist[idx][0], x, p, u, hist[idx][4])
        for j in range(idx + 1, len(hist)):
            tj, _, _, uj, dtj = hist[j]
            x, p = self._predict(x, p, hist[j - 1][3], min(dtj, 0.1)) if dtj > 0 else (x, p)
            hist[j] = (tj, x.copy(), p.copy(), uj, dtj)
        self.x, self.P = x, p

    def _correct(self, x: np.ndarray, p: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = p[0:3, 0:3] + np.eye(3) * self.r_pos
        k = p[:, 0:3] @ np.linalg.inv(s)
        x = x + k @ (z - x[0:3])
        p = p - k @ p[0:3, :]
        return x, 0.5 * (p + p.T)

    @property
    def position(self) -> np.ndarray:
        return self.x[0:3].copy()

    @property
    def velocity(self) -> np.ndarray:
        return self.x[3:6].copy()

    @property
    def accel_bias(self) -> np.ndarray:
        return self.x[6:9].copy()

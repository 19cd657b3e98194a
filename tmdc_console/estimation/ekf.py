"""The estimator fusing 30 Hz delayed position with 80 Hz IMU, as on the paper's vehicle.

State x = [p (3), v (3), b (3)]: position (m) and velocity (m/s) in the world frame and an
accelerometer bias expressed in the world frame (m/s^2). The IMU's specific force, rotated
with the flight controller's attitude and with gravity removed, drives the prediction; SLAM
positions correct it. With attitude given by the autopilot the model is linear, so this is
the linear special case of the EKF.

The model does not couple the axes (F, Q, H and R are the same 3-state filter on each of x, y,
z, and the initial covariance is diagonal), so the 9-state filter is exactly three 3-state
filters on (p_i, v_i, b_i): that is how it is computed, with every cross-axis covariance zero.

Delayed fixes (the SLAM latency) are fused where they belong in time: the filter keeps a short
history, rewinds to the capture time, updates, and replays the stored IMU inputs.

Written in Cython's pure Python mode (see :mod:`tmdc_console.compiled`): compiled by
``pip install``, the same source runs as C.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

import cython


@cython.cfunc
@cython.inline
def _predict_axis(
    x: cython.double[9],
    p: cython.double[27],
    ax: cython.int,
    u: cython.double,
    dt: cython.double,
    q_acc: cython.double,
    q_bias: cython.double,
) -> cython.void:
    """One axis of x <- F x + B u, P <- F P F^T + Q over (p, v, b); F = [[1, dt, -dt^2/2],
    [0, 1, -dt], [0, 0, 1]], B = [dt^2/2, dt, 0], Q from a white acceleration and a bias walk."""
    r: cython.int
    c: cython.int
    f: cython.double[9] = [1.0, dt, -0.5 * dt * dt, 0.0, 1.0, -dt, 0.0, 0.0, 1.0]
    fp: cython.double[9] = [0.0] * 9
    pp: cython.double[9] = [0.0] * 9
    g0: cython.double = 0.5 * dt * dt
    g1: cython.double = dt
    o: cython.int = 9 * ax
    xp: cython.double = x[ax]
    xv: cython.double = x[3 + ax]
    xb: cython.double = x[6 + ax]
    x[ax] = (xp + f[1] * xv + f[2] * xb) + 0.5 * dt * dt * u
    x[3 + ax] = (xv + f[5] * xb) + dt * u
    for r in range(3):
        for c in range(3):
            fp[3 * r + c] = f[3 * r] * p[o + c] + f[3 * r + 1] * p[o + 3 + c] + f[3 * r + 2] * p[o + 6 + c]
    for r in range(3):
        for c in range(3):
            pp[3 * r + c] = fp[3 * r] * f[3 * c] + fp[3 * r + 1] * f[3 * c + 1] + fp[3 * r + 2] * f[3 * c + 2]
    p[o] = pp[0] + g0 * g0 * q_acc
    p[o + 1] = pp[1] + g0 * g1 * q_acc
    p[o + 2] = pp[2]
    p[o + 3] = pp[3] + g1 * g0 * q_acc
    p[o + 4] = pp[4] + g1 * g1 * q_acc
    p[o + 5] = pp[5]
    p[o + 6] = pp[6]
    p[o + 7] = pp[7]
    p[o + 8] = pp[8] + q_bias * dt


@cython.cfunc
@cython.inline
def _correct_axis(
    x: cython.double[9], p: cython.double[27], ax: cython.int, z: cython.double, r_pos: cython.double
) -> cython.void:
    """One axis of the position update: K = P H^T / (H P H^T + r), x += K (z - p), P -= K H P,
    then P is made symmetric."""
    r: cython.int
    c: cython.int
    o: cython.int = 9 * ax
    k: cython.double[3] = [0.0, 0.0, 0.0]
    row: cython.double[3] = [p[o], p[o + 1], p[o + 2]]
    pn: cython.double[9] = [0.0] * 9
    s: cython.double = p[o] + r_pos
    for r in range(3):
        k[r] = p[o + 3 * r] / s
    y: cython.double = z - x[ax]
    x[ax] = x[ax] + k[0] * y
    x[3 + ax] = x[3 + ax] + k[1] * y
    x[6 + ax] = x[6 + ax] + k[2] * y
    for r in range(3):
        for c in range(3):
            pn[3 * r + c] = p[o + 3 * r + c] - k[r] * row[c]
    for r in range(3):
        for c in range(3):
            p[o + 3 * r + c] = 0.5 * (pn[3 * r + c] + pn[3 * c + r])


@cython.cclass
class PositionEkf:
    """Kalman filter on [p, v, b]; ``predict`` per IMU sample, ``update`` per position fix."""

    q_acc = cython.declare(cython.double, visibility="public")
    q_bias = cython.declare(cython.double, visibility="public")
    r_pos = cython.declare(cython.double, visibility="public")
    history_s = cython.declare(cython.double, visibility="public")
    _x: cython.double[9]
    _p: cython.double[27]  # per axis i, the 3x3 covariance of (p_i, v_i, b_i), row-major, at 9 i
    _u: cython.double[3]
    _t: cython.double
    _has_t: cython.bint
    _hist: object  # deque of (t after predict, x, P, u, dt) for the replay of delayed fixes

    def __init__(
        self, accel_noise: float = 0.08, position_noise: float = 0.01, attitude_noise: float = 0.003, history_s: float = 0.5
    ) -> None:
        # per-sample acceleration variance (m/s^2)^2: sensor noise, attitude error tilting
        # gravity into x/y, and a little slack for what the model leaves out
        self.q_acc = accel_noise**2 + (attitude_noise * 9.81) ** 2 + 0.05**2
        self.q_bias = 0.002**2  # bias random walk per second
        self.r_pos = max(position_noise, 1e-3) ** 2
        self.history_s = history_s
        self.reset()

    def reset(self, p0: Sequence[float] | None = None) -> None:
        """Zero state (position ``p0`` if given, m), the initial covariance, no history."""
        i: cython.int
        self._x = [0.0] * 9
        if p0 is not None:
            for i in range(3):
                self._x[i] = float(p0[i])
        self._p = [0.0] * 27
        for i in range(3):
            self._p[9 * i] = 0.05**2
            self._p[9 * i + 4] = 0.05**2
            self._p[9 * i + 8] = 0.1**2
        self._has_t = False
        self._t = 0.0
        self._u = [0.0, 0.0, 0.0]
        self._hist = deque()

    @property
    def t(self) -> float | None:
        """Time (s) of the last prediction, None before the first."""
        return self._t if self._has_t else None

    @property
    def x(self):  # noqa: ANN201 - np.ndarray, imported lazily
        """State [p (m), v (m/s), b (m/s^2)], world frame (a copy)."""
        import numpy as np  # noqa: PLC0415 - numpy loads only when this runs

        return np.array([self._x[i] for i in range(9)])

    @property
    def P(self):  # noqa: ANN201, N802 - the covariance is P everywhere in the docs
        """9x9 covariance of [p, v, b] (a copy; cross-axis terms are zero)."""
        import numpy as np  # noqa: PLC0415 - numpy loads only when this runs

        out = np.zeros((9, 9))
        for ax in range(3):
            for r in range(3):
                for c in range(3):
                    out[3 * r + ax, 3 * c + ax] = self._p[9 * ax + 3 * r + c]
        return out

    def state(self) -> tuple:
        """The state as 9 floats: p (m), v (m/s), b (m/s^2), world."""
        x = self._x
        return (x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8])

    @cython.cfunc
    def _cov(self, p: cython.double[27]) -> tuple:
        return (
            p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8],
            p[9], p[10], p[11], p[12], p[13], p[14], p[15], p[16], p[17],
            p[18], p[19], p[20], p[21], p[22], p[23], p[24], p[25], p[26],
        )  # fmt: skip

    @cython.cfunc
    def _advance(self, x: cython.double[9], p: cython.double[27], u: cython.double[3], dt: cython.double) -> cython.void:
        ax: cython.int
        for ax in range(3):
            _predict_axis(x, p, ax, u[ax], dt, self.q_acc, self.q_bias)

    def predict(self, t: float, accel_world: Sequence[float]) -> None:
        """Propagate to time t (s) with the IMU's acceleration (world, gravity removed, m/s^2)."""
        u: cython.double[3] = [float(accel_world[0]), float(accel_world[1]), float(accel_world[2])]
        dt: cython.double = t - self._t if self._has_t else 0.0
        if dt > 0:
            self._advance(self._x, self._p, self._u, dt if dt < 0.1 else 0.1)
        self._t = t
        self._has_t = True
        self._u = u
        hist = self._hist
        hist.append((t, self.state(), self._cov(self._p), (u[0], u[1], u[2]), dt))
        while hist and hist[0][0] < t - self.history_s:
            hist.popleft()

    def update(self, t_capture: float, z: Sequence[float]) -> None:
        """Fuse a position fix (m, world) captured at ``t_capture`` (s), possibly in the past."""
        i: cython.int
        j: cython.int
        ax: cython.int
        x: cython.double[9]
        p: cython.double[27]
        u: cython.double[3]
        zz: cython.double[3] = [float(z[0]), float(z[1]), float(z[2])]
        hist = self._hist
        idx: cython.int = -1
        for i in range(len(hist) - 1, -1, -1):
            if hist[i][0] <= t_capture:
                idx = i
                break
        if idx < 0:  # older than the history (or no IMU yet): fuse now
            for ax in range(3):
                _correct_axis(self._x, self._p, ax, zz[ax], self.r_pos)
            return
        entry = hist[idx]
        x = list(entry[1])
        p = list(entry[2])
        for ax in range(3):
            _correct_axis(x, p, ax, zz[ax], self.r_pos)
        hist[idx] = (entry[0], tuple(x[i] for i in range(9)), self._cov(p), entry[3], entry[4])
        for j in range(idx + 1, len(hist)):
            entry = hist[j]
            dtj: cython.double = entry[4]
            if dtj > 0:
                u = hist[j - 1][3]
                self._advance(x, p, u, dtj if dtj < 0.1 else 0.1)
            hist[j] = (entry[0], tuple(x[i] for i in range(9)), self._cov(p), entry[3], dtj)
        self._x = x
        self._p = p

    @property
    def position(self):  # noqa: ANN201
        return self.x[0:3]

    @property
    def velocity(self):  # noqa: ANN201
        return self.x[3:6]

    @property
    def accel_bias(self):  # noqa: ANN201
        return self.x[6:9]

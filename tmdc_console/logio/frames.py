"""Frame conversions of logged data into the project's frames: world ENU (z up), body FLU.

The only place (with the MAVLink adapter) where NED/FRD appear. Every named frame is a proper
rotation from the source axes to the project's axes, so conversions are rotations:

- world vectors (position, velocity, acceleration): ``v_enu = W v_src``;
- body vectors (gyro, specific force): ``v_flu = B v_src``;
- attitudes (body-to-world): ``R_enu/flu = W R_src B^T``.

Quaternions are (w, x, y, z), Hamilton, body to world, as in :mod:`tmdc_console.core.frames`.
Vectorised numpy (no scipy: reading a log does not pay for its import).
"""

from __future__ import annotations

import numpy as np

#: m/s^2, the controller's (``tmdc_console.core.gains.GRAVITY``; a test checks they agree), here so
#: that reading a log does not import the controller and its gain models
GRAVITY = 9.81

#: source world axes -> ENU. ``ned``: x north, y east, z down (PX4, ArduPilot, MAVLink).
#: ``yup``: a motion-capture frame with y up and x, z horizontal (Motive's default).
WORLD_FRAMES: dict[str, np.ndarray] = {
    "enu": np.eye(3),
    "ned": np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]),
    "yup": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
}
#: source body axes -> FLU. ``frd``: x forward, y right, z down (PX4, aerospace).
BODY_FRAMES: dict[str, np.ndarray] = {
    "flu": np.eye(3),
    "frd": np.diag([1.0, -1.0, -1.0]),
    "yup": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
}


def _check(name: str, table: dict[str, np.ndarray], what: str) -> np.ndarray:
    try:
        return table[name]
    except KeyError:
        raise ValueError(f"unknown {what} frame {name!r}; known: {', '.join(table)}") from None


def world_vectors(v: np.ndarray, world: str) -> np.ndarray:
    """World-frame vectors (N,3) in ``world`` axes -> ENU (a new array; same units)."""
    w = _check(world, WORLD_FRAMES, "world")
    v = np.asarray(v, dtype=float)
    return v.copy() if world == "enu" else v @ w.T


def body_vectors(v: np.ndarray, body: str) -> np.ndarray:
    """Body-frame vectors (N,3) in ``body`` axes -> FLU (a new array)."""
    b = _check(body, BODY_FRAMES, "body")
    v = np.asarray(v, dtype=float)
    return v.copy() if body == "flu" else v @ b.T


def enu_to_world(v: np.ndarray, world: str) -> np.ndarray:
    """The inverse of :func:`world_vectors`: ENU vectors (N,3) -> ``world`` axes."""
    return np.asarray(v, dtype=float) @ _check(world, WORLD_FRAMES, "world")


def flu_to_body(v: np.ndarray, body: str) -> np.ndarray:
    """The inverse of :func:`body_vectors`: FLU vectors (N,3) -> ``body`` axes."""
    return np.asarray(v, dtype=float) @ _check(body, BODY_FRAMES, "body")


def _matrix_quat(m: np.ndarray) -> np.ndarray:
    """The quaternion (w, x, y, z) of one proper rotation matrix (Shepperd's method)."""
    tr = float(np.trace(m))
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array([0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s])
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = np.zeros(4)
        q[0] = (m[k, j] - m[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + k] = (m[k, i] + m[i, k]) / s
    return q / np.linalg.norm(q)


def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products of quaternions (..., 4 w,x,y,z), broadcast."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def _conj(q: np.ndarray) -> np.ndarray:
    return np.asarray(q, dtype=float) * (1.0, -1.0, -1.0, -1.0)


def _unit(q: np.ndarray) -> np.ndarray:
    """Unit quaternions, one hemisphere (w >= 0: the same rotation, easier to compare and plot)."""
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def attitudes(q: np.ndarray, world: str, body: str) -> np.ndarray:
    """Body-to-world quaternions (N,4 w,x,y,z) between ``body`` and ``world`` axes -> FLU to ENU.

    Rows that are all zero (an unset orientation) come back as NaN.
    """
    q = np.asarray(q, dtype=float).reshape(-1, 4)
    bad = ~np.isfinite(q).all(axis=1) | (np.linalg.norm(q, axis=1) < 1e-6)
    out = np.full(q.shape, np.nan)
    if (~bad).any():
        w = _matrix_quat(_check(world, WORLD_FRAMES, "world"))
        b = _matrix_quat(_check(body, BODY_FRAMES, "body"))
        out[~bad] = _unit(qmul(qmul(w, _unit(q[~bad])), _conj(b)))
    return out


def attitudes_to(q_enu: np.ndarray, world: str, body: str) -> np.ndarray:
    """The inverse of :func:`attitudes`: FLU-to-ENU quaternions -> ``body``-to-``world``."""
    w = _matrix_quat(_check(world, WORLD_FRAMES, "world"))
    b = _matrix_quat(_check(body, BODY_FRAMES, "body"))
    q = np.asarray(q_enu, dtype=float).reshape(-1, 4)
    return _unit(qmul(qmul(_conj(w), _unit(q)), b))


def quat_to_rpy(q: np.ndarray) -> np.ndarray:
    """ZYX Euler angles (N,3: roll, pitch, yaw; rad) of quaternions (N,4 w,x,y,z); NaN stays NaN."""
    q = np.asarray(q, dtype=float).reshape(-1, 4)
    n = np.linalg.norm(q, axis=1, keepdims=True)
    q = q / np.where(n > 0, n, np.nan)
    w, x, y, z = q.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=1)


def rotate_body_to_world(q: np.ndarray, v_body: np.ndarray) -> np.ndarray:
    """Rotate body vectors (N,3) into the world with body-to-world quaternions (N,4 w,x,y,z);
    rows with a NaN come back NaN."""
    q = np.asarray(q, dtype=float).reshape(-1, 4)
    v = np.broadcast_to(np.asarray(v_body, dtype=float), (len(q), 3))
    out = np.full((len(q), 3), np.nan)
    ok = np.isfinite(q).all(axis=1) & np.isfinite(v).all(axis=1)
    if ok.any():
        u = q[ok] / np.linalg.norm(q[ok], axis=1, keepdims=True)
        w, r, x = u[:, :1], u[:, 1:], v[ok]
        t = 2.0 * np.cross(r, x)
        out[ok] = x + w * t + np.cross(r, t)
    return out


def rotate_world_to_body(q: np.ndarray, v_world: np.ndarray) -> np.ndarray:
    """The inverse of :func:`rotate_body_to_world`: world vectors (N,3) into the body."""
    return rotate_body_to_world(_conj(np.asarray(q, dtype=float).reshape(-1, 4)), v_world)


def yaw_quat(yaw: np.ndarray) -> np.ndarray:
    """Quaternions (N,4 w,x,y,z) of pure headings (rad)."""
    yaw = np.asarray(yaw, dtype=float)
    return np.stack([np.cos(yaw / 2), np.zeros_like(yaw), np.zeros_like(yaw), np.sin(yaw / 2)], axis=1)


def yaw_to_enu(yaw: np.ndarray, world: str) -> np.ndarray:
    """Headings (rad) about the source world's vertical -> ENU headings (rad, CCW from east, in [-pi, pi)).

    NED yaw is clockwise from north: yaw_enu = pi/2 - yaw_ned. Other z-up frames keep their yaw.
    """
    yaw = np.asarray(yaw, dtype=float)
    if world == "ned":
        yaw = np.pi / 2 - yaw
    elif world != "enu":
        raise ValueError(f"headings in a {world!r} world frame are not supported; use enu or ned")
    return (yaw + np.pi) % (2 * np.pi) - np.pi

"""Frame conversions of logged data into the project's frames: world ENU (z up), body FLU.

The only place (with the MAVLink adapter) where NED/FRD appear. Every named frame is a proper
rotation from the source axes to the project's axes, so conversions are rotations:

- world vectors (position, velocity, acceleration): ``v_enu = W v_src``;
- body vectors (gyro, specific force): ``v_flu = B v_src``;
- attitudes (body-to-world): ``R_enu/flu = W R_src B^T``.

Quaternions are (w, x, y, z), Hamilton, body to world, as in :mod:`tmdc_console.core.frames`.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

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


def _rot_wxyz(q: np.ndarray) -> Rotation:
    q = np.asarray(q, dtype=float).reshape(-1, 4)
    return Rotation.from_quat(q[:, [1, 2, 3, 0]])  # scipy is scalar-last


def _wxyz(r: Rotation) -> np.ndarray:
    q = r.as_quat().reshape(-1, 4)[:, [3, 0, 1, 2]]
    q[q[:, 0] < 0] *= -1.0  # one hemisphere: w >= 0 (same rotation, easier to compare and plot)
    return q


def attitudes(q: np.ndarray, world: str, body: str) -> np.ndarray:
    """Body-to-world quaternions (N,4 w,x,y,z) between ``body`` and ``world`` axes -> FLU to ENU.

    Rows that are all zero (an unset orientation) come back as NaN.
    """
    q = np.asarray(q, dtype=float).reshape(-1, 4)
    bad = ~np.isfinite(q).all(axis=1) | (np.linalg.norm(q, axis=1) < 1e-6)
    out = np.full(q.shape, np.nan)
    if (~bad).any():
        w = Rotation.from_matrix(_check(world, WORLD_FRAMES, "world"))
        b = Rotation.from_matrix(_check(body, BODY_FRAMES, "body"))
        out[~bad] = _wxyz(w * _rot_wxyz(q[~bad]) * b.inv())
    return out


def attitudes_to(q_enu: np.ndarray, world: str, body: str) -> np.ndarray:
    """The inverse of :func:`attitudes`: FLU-to-ENU quaternions -> ``body``-to-``world``."""
    w = Rotation.from_matrix(_check(world, WORLD_FRAMES, "world"))
    b = Rotation.from_matrix(_check(body, BODY_FRAMES, "body"))
    return _wxyz(w.inv() * _rot_wxyz(q_enu) * b)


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
    """Rotate body vectors (N,3) into the world with body-to-world quaternions (N,4 w,x,y,z)."""
    q = np.asarray(q, dtype=float).reshape(-1, 4)
    out = np.full((len(q), 3), np.nan)
    ok = np.isfinite(q).all(axis=1) & np.isfinite(v_body).all(axis=1)
    if ok.any():
        out[ok] = _rot_wxyz(q[ok]).apply(np.asarray(v_body, dtype=float)[ok])
    return out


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

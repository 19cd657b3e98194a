"""The only place where NED/FRD meets the project's ENU/FLU.

MAVLink (and PX4) use a local NED world frame (x north, y east, z down) and an FRD body frame
(x forward, y right, z down); the project uses ENU (x east, y north, z up) and FLU (x forward,
y left, z up). Everything that crosses the link goes through these functions, and
``tests/hil/test_frames.py`` checks every pair by round trip and against the rotation matrices.

- world vectors: ENU <-> NED swaps x and y and negates z (the map is its own inverse);
- body vectors: FLU <-> FRD negates y and z (its own inverse);
- attitude: R_ned_frd = T R_enu_flu F with T the ENU<->NED and F the FLU<->FRD matrix. In Euler
  ZYX terms roll stays, pitch changes sign, yaw_ned = pi/2 - yaw_enu (north is ENU +y);
- quaternions are (w, x, y, z), body -> world (Hamilton), like ``core.frames`` and MAVLink's q.

Accelerometers measure specific force: a level vehicle at rest reads (0, 0, -g) in FRD (MAVLink
HIGHRES_IMU / HIL_SENSOR) and (0, 0, +g) in FLU (``Recorder.imu``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..core.frames import quat_to_matrix, wrap_angle
from ..core.gains import GRAVITY

#: ENU <-> NED (symmetric and its own inverse)
T_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
#: FLU <-> FRD (diagonal and its own inverse)
T_FLU_FRD = np.diag([1.0, -1.0, -1.0])
# The same two maps as rotations, (w, x, y, z): pi about (1, 1, 0)/sqrt(2) and pi about x.
_S = math.sqrt(0.5)
Q_ENU_NED = np.array([0.0, _S, _S, 0.0])
Q_FLU_FRD = np.array([0.0, 1.0, 0.0, 0.0])

#: Earth radius used by the local tangent-plane <-> geodetic conversion (m, WGS-84 equatorial)
EARTH_RADIUS = 6378137.0


# ---- vectors -----------------------------------------------------------------------------------
def enu_to_ned(v: Sequence[float]) -> np.ndarray:
    """World vector ENU -> NED (positions m, velocities m/s, accelerations m/s^2)."""
    return np.array([float(v[1]), float(v[0]), -float(v[2])])


def ned_to_enu(v: Sequence[float]) -> np.ndarray:
    """World vector NED -> ENU."""
    return np.array([float(v[1]), float(v[0]), -float(v[2])])


def flu_to_frd(v: Sequence[float]) -> np.ndarray:
    """Body vector FLU -> FRD (rates rad/s, specific force m/s^2, magnetic field gauss)."""
    return np.array([float(v[0]), -float(v[1]), -float(v[2])])


def frd_to_flu(v: Sequence[float]) -> np.ndarray:
    """Body vector FRD -> FLU."""
    return np.array([float(v[0]), -float(v[1]), -float(v[2])])


# ---- attitude ----------------------------------------------------------------------------------
def quat_mul(a: Sequence[float], b: Sequence[float]) -> np.ndarray:
    """Hamilton product a * b of quaternions (w, x, y, z)."""
    aw, ax, ay, az = (float(x) for x in a)
    bw, bx, by, bz = (float(x) for x in b)
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def _canonical(q: np.ndarray) -> np.ndarray:
    """Unit quaternion with w >= 0 (q and -q are the same rotation)."""
    q = q / np.linalg.norm(q)
    return -q if q[0] < 0 else q


def quat_enu_flu_to_ned_frd(q: Sequence[float]) -> np.ndarray:
    """Attitude (w, x, y, z) body FLU -> world ENU  to  body FRD -> world NED."""
    return _canonical(quat_mul(quat_mul(Q_ENU_NED, q), Q_FLU_FRD))


def quat_ned_frd_to_enu_flu(q: Sequence[float]) -> np.ndarray:
    """Attitude (w, x, y, z) body FRD -> world NED  to  body FLU -> world ENU."""
    return _canonical(quat_mul(quat_mul(Q_ENU_NED, q), Q_FLU_FRD))


def euler_enu_to_ned(roll: float, pitch: float, yaw: float) -> tuple[float, float, float]:
    """ZYX Euler angles (rad) of an ENU/FLU attitude -> those of the same attitude in NED/FRD."""
    return roll, -pitch, wrap_angle(0.5 * math.pi - yaw)


def euler_ned_to_enu(roll: float, pitch: float, yaw: float) -> tuple[float, float, float]:
    """ZYX Euler angles (rad) of a NED/FRD attitude (MAVLink ATTITUDE) -> ENU/FLU."""
    return roll, -pitch, wrap_angle(0.5 * math.pi - yaw)


def matrix_to_quat(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (Shepperd's method)."""
    m = np.asarray(r, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    return _canonical(np.array(q))


def rotation_enu_flu_to_ned_frd(r: np.ndarray) -> np.ndarray:
    """Body-to-world rotation matrix ENU/FLU -> NED/FRD (and back: the map is an involution)."""
    return T_ENU_NED @ np.asarray(r, dtype=float) @ T_FLU_FRD


# ---- accelerometer -----------------------------------------------------------------------------
def specific_force_frd(a_world_enu: Sequence[float], q_enu_flu: Sequence[float]) -> np.ndarray:
    """What an accelerometer reads in body FRD (m/s^2) for the linear acceleration ``a_world_enu``
    (gravity removed, m/s^2, ENU) at attitude ``q_enu_flu``: R^T (a + g z_up), flipped to FRD.
    A level vehicle at rest reads (0, 0, -9.81)."""
    f_flu = quat_to_matrix(q_enu_flu).T @ (np.asarray(a_world_enu, dtype=float) + (0.0, 0.0, GRAVITY))
    return flu_to_frd(f_flu)


def linear_accel_enu(f_frd: Sequence[float], r_enu_flu: np.ndarray) -> np.ndarray:
    """World linear acceleration without gravity (m/s^2, ENU) from an FRD accelerometer reading
    (m/s^2) and the body-to-world rotation (ENU/FLU): R f_flu - g z_up."""
    return np.asarray(r_enu_flu, dtype=float) @ frd_to_flu(f_frd) - np.array([0.0, 0.0, GRAVITY])


# ---- geodetic (HIL_GPS, HIL_STATE_QUATERNION) --------------------------------------------------
def ned_to_geodetic(p_ned: Sequence[float], home: tuple[float, float, float]) -> tuple[float, float, float]:
    """Local NED position (m) about ``home`` = (lat deg, lon deg, alt m AMSL) -> (lat deg, lon
    deg, alt m). Equirectangular tangent plane: exact to millimetres over the few hundred
    metres a HIL session covers."""
    lat0, lon0, alt0 = home
    lat = lat0 + math.degrees(float(p_ned[0]) / EARTH_RADIUS)
    lon = lon0 + math.degrees(float(p_ned[1]) / (EARTH_RADIUS * math.cos(math.radians(lat0))))
    return lat, lon, alt0 - float(p_ned[2])


def geodetic_to_ned(lat: float, lon: float, alt: float, home: tuple[float, float, float]) -> np.ndarray:
    """Inverse of :func:`ned_to_geodetic`: (lat deg, lon deg, alt m) -> local NED (m) about home."""
    lat0, lon0, alt0 = home
    n = math.radians(lat - lat0) * EARTH_RADIUS
    e = math.radians(lon - lon0) * EARTH_RADIUS * math.cos(math.radians(lat0))
    return np.array([n, e, alt0 - alt])


def pressure_hpa(alt_amsl: float) -> float:
    """ISA static pressure (hPa) at an altitude (m AMSL), troposphere formula; the altitude is
    held to -1 km .. 11 km (the formula's range: far above it its base turns negative)."""
    alt = min(max(float(alt_amsl), -1000.0), 11000.0) if math.isfinite(alt_amsl) else 0.0
    return 1013.25 * (1.0 - 2.25577e-5 * alt) ** 5.25588


#: Earth's magnetic field at the default HIL home (Zurich, WMM 2020), gauss, NED
MAG_NED = np.array([0.216, 0.002, 0.429])


def mag_frd(r_enu_flu: np.ndarray, field_ned: np.ndarray = MAG_NED) -> np.ndarray:
    """The magnetometer reading (gauss, body FRD) at a body-to-world rotation (ENU/FLU)."""
    r_ned_frd = rotation_enu_flu_to_ned_frd(r_enu_flu)
    return r_ned_frd.T @ field_ned

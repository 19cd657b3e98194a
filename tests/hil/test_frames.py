"""NED/FRD <-> ENU/FLU: every conversion by round trip, against the rotation matrices, against
pymavlink's own Euler -> quaternion, and on cases whose answer is known by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.quaternion import QuaternionBase

from tmdc_console.core.frames import euler_to_matrix, euler_to_quat, matrix_to_euler, quat_to_euler, quat_to_matrix
from tmdc_console.hil import frames as F

RNG = np.random.default_rng(7)
ATTITUDES = [tuple(x) for x in RNG.uniform([-1.2, -1.2, -math.pi], [1.2, 1.2, math.pi], (200, 3))]


def _same_angles(a, b, tol=1e-9):
    return all(abs(F.wrap_angle(x - y)) < tol for x, y in zip(a, b, strict=True))


def test_vector_maps_round_trip_and_are_involutions():
    for v in RNG.normal(size=(100, 3)):
        assert np.allclose(F.ned_to_enu(F.enu_to_ned(v)), v)
        assert np.allclose(F.frd_to_flu(F.flu_to_frd(v)), v)
        assert np.allclose(F.enu_to_ned(v), F.T_ENU_NED @ v)
        assert np.allclose(F.flu_to_frd(v), F.T_FLU_FRD @ v)


def test_known_vectors():
    # 1 m east, 2 m north, 3 m up is NED (2, 1, -3); FLU (forward, left, up) = FRD (1, -1, -1)
    assert np.allclose(F.enu_to_ned((1, 2, 3)), (2, 1, -3))
    assert np.allclose(F.flu_to_frd((1, 1, 1)), (1, -1, -1))


@pytest.mark.parametrize("rpy", ATTITUDES[:50])
def test_euler_maps_match_the_rotation_matrices(rpy):
    r_enu = euler_to_matrix(*rpy)
    r_ned = F.rotation_enu_flu_to_ned_frd(r_enu)
    assert np.allclose(r_ned @ r_ned.T, np.eye(3)) and np.isclose(np.linalg.det(r_ned), 1.0)
    assert _same_angles(F.euler_enu_to_ned(*rpy), matrix_to_euler(r_ned), 1e-7)
    assert _same_angles(F.euler_ned_to_enu(*F.euler_enu_to_ned(*rpy)), rpy)
    assert np.allclose(F.rotation_enu_flu_to_ned_frd(r_ned), r_enu)  # an involution


@pytest.mark.parametrize("rpy", ATTITUDES)
def test_quaternion_maps_round_trip_and_match_pymavlink(rpy):
    q_enu = euler_to_quat(*rpy)
    q_ned = F.quat_enu_flu_to_ned_frd(q_enu)
    assert np.allclose(quat_to_matrix(q_ned), F.rotation_enu_flu_to_ned_frd(quat_to_matrix(q_enu)))
    back = F.quat_ned_frd_to_enu_flu(q_ned)
    assert np.allclose(back, q_enu) or np.allclose(back, -q_enu)
    # independent: pymavlink's QuaternionBase from the NED Euler angles (aeronautical ZYX)
    q_pm = np.array(QuaternionBase(list(F.euler_enu_to_ned(*rpy))).q, dtype=float)
    assert np.allclose(q_ned, q_pm, atol=1e-9) or np.allclose(q_ned, -q_pm, atol=1e-9)
    assert np.allclose(F.matrix_to_quat(quat_to_matrix(q_ned)), F._canonical(q_ned))  # noqa: SLF001 - the canonical form the conversion is checked against


def test_known_attitudes():
    # level, nose to the north: ENU yaw +90 deg, NED yaw 0
    assert _same_angles(F.euler_enu_to_ned(0.0, 0.0, math.pi / 2), (0.0, 0.0, 0.0))
    # level, nose to the east: ENU yaw 0, NED yaw +90 deg
    assert _same_angles(F.euler_enu_to_ned(0.0, 0.0, 0.0), (0.0, 0.0, math.pi / 2))
    # nose up is a negative FLU pitch and a positive FRD pitch; right side down is +roll in both
    nose_up = euler_to_matrix(0.0, -0.3, 0.0)
    assert (nose_up @ [1, 0, 0])[2] > 0
    assert math.isclose(F.euler_enu_to_ned(0.0, -0.3, 0.0)[1], 0.3)
    right_down = euler_to_matrix(0.2, 0.0, 0.0)
    assert (right_down @ [0, -1, 0])[2] < 0  # the right side (-y in FLU) points down
    assert math.isclose(F.euler_enu_to_ned(0.2, 0.0, 0.0)[0], 0.2)
    # yaw rate: counter-clockwise seen from above is +z in FLU, -z in FRD
    assert np.allclose(F.flu_to_frd((0, 0, 0.5)), (0, 0, -0.5))


def test_specific_force_at_rest_and_round_trip():
    level = euler_to_quat(0.0, 0.0, 0.3)
    assert np.allclose(F.specific_force_frd(np.zeros(3), level), (0, 0, -F.GRAVITY), atol=1e-9)
    for rpy, a in zip(ATTITUDES[:50], RNG.normal(size=(50, 3)), strict=True):
        q = euler_to_quat(*rpy)
        f = F.specific_force_frd(a, q)
        assert np.allclose(F.linear_accel_enu(f, quat_to_matrix(q)), a)
    # free fall reads zero
    assert np.allclose(F.specific_force_frd((0, 0, -F.GRAVITY), euler_to_quat(0.4, -0.2, 1.0)), 0, atol=1e-6)


def test_geodetic_round_trip_and_scale():
    home = (47.397742, 8.545594, 488.0)
    for p in RNG.uniform(-300, 300, (50, 3)):
        lat, lon, alt = F.ned_to_geodetic(p, home)
        assert np.allclose(F.geodetic_to_ned(lat, lon, alt, home), p, atol=1e-6)
    lat, lon, alt = F.ned_to_geodetic((111.32, 0, -10), home)  # ~1e-3 deg of latitude, 10 m up
    assert abs(lat - home[0] - 1e-3) < 2e-6 and lon == home[1] and alt == home[2] + 10
    assert F.pressure_hpa(0.0) == pytest.approx(1013.25) and F.pressure_hpa(488.0) == pytest.approx(955.5, abs=1.0)


def test_quat_to_euler_consistent_with_core():
    for rpy in ATTITUDES[:20]:
        assert _same_angles(quat_to_euler(euler_to_quat(*rpy)), rpy, 1e-9)

"""DMC and GT signs, checked by physics on a planar plant rather than by reading the code."""

import math

import numpy as np
import pytest

from tmdc_console.core import Setpoint, make_controller
from tmdc_console.core.frames import euler_to_matrix, euler_to_quat, matrix_to_euler, quat_to_euler, wrap_angle

from .pointmass import PlanarTiltMass


def fly_planar(preset, yaw, target, duration=6.0):
    ctrl = make_controller(preset)
    pl = PlanarTiltMass(yaw=yaw)
    dt = 0.001
    xs = []
    for k in range(int(duration / dt)):
        t = k * dt
        cmd = ctrl.update(pl.estimate(t), Setpoint(p=(target[0], target[1], 0.5), yaw=yaw))
        pl.step(cmd.roll, cmd.pitch, dt)
        xs.append(pl.p[:2].copy())
    return np.array(xs)


@pytest.mark.parametrize("preset", ["tmdc", "da", "mi"])
@pytest.mark.parametrize("yaw_deg", [0.0, 90.0, -135.0])
@pytest.mark.parametrize("target", [(1.0, 0.0), (0.0, -1.0)])
def test_a_world_position_error_moves_the_vehicle_toward_it(preset, yaw_deg, target):
    xs = fly_planar(preset, math.radians(yaw_deg), target)
    target = np.array(target)
    early = xs[300]  # 0.3 s in: the first motion already points at the target
    assert early @ target > 0, f"first motion {early} does not point to {target}"
    assert np.linalg.norm(xs[-1] - target) < 0.1  # and it gets there


def test_frames_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(200):
        r, p, y = rng.uniform(-1.2, 1.2), rng.uniform(-1.4, 1.4), rng.uniform(-3.1, 3.1)
        assert matrix_to_euler(euler_to_matrix(r, p, y)) == pytest.approx((r, p, y), abs=1e-9)
        assert quat_to_euler(euler_to_quat(r, p, y)) == pytest.approx((r, p, y), abs=1e-9)
    # FLU: positive pitch tilts body z toward +x, positive roll toward -y
    assert euler_to_matrix(0, 0.1, 0)[0, 2] > 0 and euler_to_matrix(0.1, 0, 0)[1, 2] < 0
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)


def test_yaw_pid_turns_the_short_way_across_pi():
    ctrl = make_controller("tmdc")
    from tmdc_console.core import Estimate

    cmd = ctrl.update(Estimate(t=0.0, p=(0, 0, 0.5), yaw=math.radians(170)), Setpoint.hover(yaw=math.radians(-170)))
    assert cmd.yaw_rate > 0  # +20 deg through pi, not -340 deg

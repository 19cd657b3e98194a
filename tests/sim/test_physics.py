"""The simulated vehicle's physics: payload CoG, pushes, ground effect, walls."""

import math

import numpy as np
import pytest

from tmdc_console.core.gains import GRAVITY
from tmdc_console.plants.pybullet_plant import PyBulletPlant, Workspace
from tmdc_console.vehicle import load_vehicle


@pytest.fixture(scope="module")
def spec():
    return load_vehicle("paper_quad")


def hover_split(plant, extra_mass=0.0):
    """Rotor thrusts (N) that balance the vehicle without payload: torque-free about its CoG."""
    return plant.fc.mix((plant.spec.mass + extra_mass) * GRAVITY, [0.0, 0.0, 0.0])


def test_an_off_centre_grasp_pitches_the_vehicle_in_open_loop_and_release_stops_it(spec):
    plant = PyBulletPlant(spec, seed=0)
    plant.reset(start=(0.0, 0.0, 1.0))
    plant.open_loop_motors = hover_split(plant)
    plant.advance(0.5)
    assert abs(plant.rpy[1]) < math.radians(0.5)  # balanced: no pitch without a payload
    plant.grasp("w", 0.3, spec.gripper.jaw)
    plant.open_loop_motors = hover_split(plant, 0.3)  # more thrust, same split: the CoG moved
    plant.advance(0.9)
    pitch_rate_held = plant.omega_b[1]
    assert plant.rpy[1] > math.radians(3)  # the jaw side (front, +x) drops: +pitch in FLU
    # release: the vehicle's own torque balance returns, the pitch rate stops growing
    plant.release("w")
    plant.open_loop_motors = hover_split(plant)
    w0 = plant.omega_b[1]
    plant.advance(1.0)
    assert abs(plant.omega_b[1] - w0) < 0.25 * abs(pitch_rate_held) + 0.02
    plant.close()


def test_a_15N_push_displaces_an_uncontrolled_body_as_F_over_m_predicts(spec):
    plant = PyBulletPlant(spec, seed=0)
    plant.reset(start=(0.0, 0.0, 1.5))
    plant.open_loop_motors = hover_split(plant)
    plant.advance(0.3)  # settle the motor lag
    z0, v0 = plant.p[2], plant.v[2]
    t0 = plant.time
    plant.push((0.0, 0.0, -15.0), 0.3)
    plant.advance(t0 + 0.3)
    expected_dv = -15.0 / spec.mass * 0.3
    expected_dz = 0.5 * -15.0 / spec.mass * 0.3**2
    assert plant.v[2] - v0 == pytest.approx(expected_dv, rel=0.03)  # drag takes a little
    assert plant.p[2] - z0 - v0 * 0.3 == pytest.approx(expected_dz, rel=0.03)
    plant.close()


def test_ground_effect_raises_thrust_below_one_rotor_diameter(spec):
    plant = PyBulletPlant(spec, seed=0)
    ratios = {}
    for z in (0.0, 0.16, 1.5):  # rotor plane 0.30, 0.46 (one diameter) and 1.8 m above ground
        plant.reset(start=(0.0, 0.0, z))
        plant.open_loop_motors = [6.0] * 4
        plant.advance(0.2)
        plant.advance(plant.time + 0.002)
        ratios[z] = sum(plant.rotor_thrust) / sum(plant.motor)
    assert ratios[0.0] > 1.03  # Cheeseman-Bennett at h = 1.3 R: +3.8 %
    assert ratios[0.0] > ratios[0.16] > ratios[1.5]
    assert ratios[1.5] == pytest.approx(1.0, abs=0.002)
    plant.close()


def test_walls_register_contact_in_the_constrained_workspace(spec):
    plant = PyBulletPlant(load_vehicle("paper_quad_bare"), Workspace(kind="constrained"), seed=0)
    plant.reset(start=(0.0, 0.0, 0.5))
    plant.open_loop_motors = hover_split(plant)
    # drift sideways at 0.3 m/s: the wall is 10 cm away
    body = plant.body
    from tmdc_console.plants.quiet_pybullet import pb

    pb.resetBaseVelocity(body, [0, 0.3, 0], [0, 0, 0], physicsClientId=plant.client)
    plant.advance(1.0)
    assert plant.crash is not None and "left wall" in plant.crash.reason
    assert plant.crash.t < 0.6  # 0.10 m at 0.3 m/s
    plant.close()


def test_battery_states_scale_the_delivered_thrust(spec):
    plant = PyBulletPlant(spec, seed=0)
    out = {}
    for level in ("full", "half", "aged"):
        plant.reset(start=(0.0, 0.0, 1.5))
        plant.set_battery(level)
        plant.open_loop_motors = [6.0] * 4
        plant.advance(0.5)
        out[level] = sum(plant.rotor_thrust)
    assert out["half"] / out["full"] == pytest.approx(0.8, abs=0.01)
    assert out["aged"] / out["full"] == pytest.approx(0.75, abs=0.01)
    np.testing.assert_array_less([out["aged"]], [out["half"]])
    plant.close()


def _static_contact(plant) -> bool:
    """PyBullet holds a contact point between the vehicle and the ground or an obstacle."""
    from tmdc_console.plants.quiet_pybullet import pb

    static = {plant.ground, *plant.obstacles}
    return any(c[2] in static for c in pb.getContactPoints(bodyA=plant.body, physicsClientId=plant.client))


@pytest.mark.parametrize("kind", ["open", "constrained"])
def test_the_contact_check_skips_pybullet_only_where_it_has_no_contact_to_give(spec, kind):
    """The check asks PyBullet for contact points only near the ground or an obstacle: at every
    physics step of a lift-off, a climb into the ceiling and (constrained) a drift into a wall,
    whenever it would not ask, PyBullet has no point to give -- and it still sees each touch."""
    plant = PyBulletPlant(load_vehicle("paper_quad_bare") if kind == "constrained" else spec, Workspace(kind=kind), seed=0)
    if kind == "open":
        plant.reset()  # on the skids
    else:  # in the air, drifting into the wall 10 cm away (friction would stop it on the skids)
        from tmdc_console.plants.quiet_pybullet import pb

        plant.reset(start=(0.0, 0.0, 0.5))
        pb.resetBaseVelocity(plant.body, [0, 0.15, 0], [0, 0, 0], physicsClientId=plant.client)
    plant.open_loop_motors = [1.3 * f for f in hover_split(plant)]  # lifts off, climbs at 0.3 g
    skipped = touched = 0
    while plant.crash is None and plant.time < 3.0:
        plant.advance(plant.time + plant.dt)
        contact = _static_contact(plant)
        touched += contact
        if not plant.dyn.touch_possible():
            skipped += 1
            assert not contact, f"a contact point at t = {plant.time:.3f} s, p = {plant.p}, where the check skips"
    assert touched > 0  # on the skids at the start, on the wall at the end
    if kind == "open":  # the walls stand 10 cm from the vehicle: there, every check asks
        assert skipped > 0.3 * plant.time / plant.dt  # most of the climb asks nothing
    assert plant.crash is not None and ("ceiling" in plant.crash.reason if kind == "open" else "wall" in plant.crash.reason)
    plant.close()

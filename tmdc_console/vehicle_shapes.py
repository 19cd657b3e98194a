"""The vehicle drawn as simple solids, from its vehicle file: what the console's 3D view shows and
what a recording's model (``/tmdc/model``, for Foxglove's 3D panel) carries -- one drawing.

Everything is in body coordinates (``base_link``: FLU, origin at the airframe's geometric centre
in the rotor plane; m). The hub, its four arms and rotor discs, the landing gear down to
``gear_height`` and, when the vehicle has one, the gripper arm from its root to the jaw with
its palm and three fingers. Sizes that a vehicle file does not give (the hub, the arms' and
the gear's cross-sections) are the drawing's own constants.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .vehicle import Gripper, VehicleSpec

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]  # w, x, y, z

FRAME_GREY = (60, 64, 72)
ROTOR_BLUE = (90, 150, 230)
ARM_ORANGE = (230, 140, 40)
FINGER_BROWN = (150, 90, 30)
ROTOR_OPACITY = 0.25
DISC_LIFT = 0.03  # m: the rotor disc above its hub (the propeller sits on the motor)
FINGER_SPREAD_OPEN = math.radians(35)  # rad: a finger's tilt out of the jaw's axis, open
FINGER_SPREAD_CLOSED = math.radians(8)  # rad: closed around a payload


class Shape(NamedTuple):
    """One solid of the drawing."""

    name: str  # path below the vehicle ("arm0", "rotor0/disc", "gripper/palm", ...)
    kind: str  # "box", or "cylinder" along the shape's own z
    size: Vec3  # box: extents x, y, z; cylinder: diameter, diameter, height (m)
    position: Vec3  # centre (m, body FLU)
    wxyz: Quat  # orientation of the shape in the body frame
    rgb: tuple[int, int, int]
    opacity: float = 1.0


def quat_about(axis: str, angle: float) -> Quat:
    """Rotation (w, x, y, z) by ``angle`` (rad) about the frame's ``axis`` ("x", "y" or "z")."""
    c, s = math.cos(angle / 2), math.sin(angle / 2)
    return {"x": (c, s, 0.0, 0.0), "y": (c, 0.0, s, 0.0), "z": (c, 0.0, 0.0, s)}[axis]


def quat_between(a: np.ndarray, b: np.ndarray) -> Quat:
    """Rotation (w, x, y, z) taking the direction of ``a`` to that of ``b``."""
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    v = np.cross(a, b)
    w = 1.0 + float(a @ b)
    if w < 1e-9:  # opposite: any perpendicular axis
        return (0.0, 1.0, 0.0, 0.0)
    q = np.array([w, *v])
    return tuple(float(x) for x in q / np.linalg.norm(q))  # type: ignore[return-value]


def quat_mul(a: Quat, b: Quat) -> Quat:
    """The rotation ``a`` after ``b`` (Hamilton product, w first)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def _rotate(q: Quat, v: Vec3) -> np.ndarray:
    w, x, y, z = q
    u = np.array([x, y, z])
    return np.asarray(v) + 2.0 * np.cross(u, np.cross(u, v) + w * np.asarray(v))


def _vec(v: np.ndarray | Vec3) -> Vec3:
    return (float(v[0]), float(v[1]), float(v[2]))


def frame_shapes(spec: VehicleSpec) -> list[Shape]:
    """The frame: hub, landing gear, arms and rotor discs (the spinning blades are the 3D view's)."""
    gear = spec.airframe.gear_height
    out = [Shape("body", "box", (0.30, 0.30, 0.10), (0.0, 0.0, 0.02), (1.0, 0.0, 0.0, 0.0), FRAME_GREY)]
    for s, side in ((1, "l"), (-1, "r")):
        out.append(
            Shape(f"skid_{side}", "box", (0.50, 0.025, 0.025), (0.0, s * 0.2, -gear + 0.0125), (1.0, 0.0, 0.0, 0.0), FRAME_GREY)
        )
        out.append(Shape(f"leg_{side}", "box", (0.025, 0.025, gear), (0.0, s * 0.2, -gear / 2), (1.0, 0.0, 0.0, 0.0), FRAME_GREY))
    d = 2 * spec.rotors.radius
    for i, hub in enumerate(spec.rotor_positions):
        length = float(np.linalg.norm(hub[:2]))
        yaw = quat_about("z", math.atan2(hub[1], hub[0]))
        out.append(Shape(f"arm{i}", "box", (length, 0.03, 0.03), _vec(hub / 2), yaw, FRAME_GREY))
        disc = (float(hub[0]), float(hub[1]), float(hub[2]) + DISC_LIFT)
        out.append(Shape(f"rotor{i}/disc", "cylinder", (d, d, 0.004), disc, (1.0, 0.0, 0.0, 0.0), ROTOR_BLUE, ROTOR_OPACITY))
    return out


def gripper_shapes(g: Gripper) -> list[Shape]:
    """The gripper's arm (root to jaw) and its palm; the fingers are :func:`finger_shapes`."""
    root, jaw = np.array(g.root), np.array(g.jaw)
    axis = jaw - root
    length = float(np.linalg.norm(axis))
    return [
        Shape(
            "gripper/arm",
            "cylinder",
            (2 * g.arm_radius, 2 * g.arm_radius, length),
            _vec((root + jaw) / 2),
            quat_between(np.array([0.0, 0.0, 1.0]), axis),
            ARM_ORANGE,
        ),
        Shape(
            "gripper/palm", "box", (0.05, 0.08, 0.08), _vec(jaw - np.array([0.04, 0.0, 0.0])), (1.0, 0.0, 0.0, 0.0), ARM_ORANGE
        ),
    ]


def finger_frame(k: int, spread: float) -> Quat:
    """Orientation of finger ``k`` (0-2) about the jaw: rolled 120 deg apart, tilted ``spread``
    (rad) out of the jaw's axis."""
    return quat_mul(quat_about("x", 2 * math.pi * k / 3), quat_about("y", -spread))


def finger_tip(g: Gripper) -> tuple[Vec3, Vec3]:
    """A finger's solid in its own frame (:func:`finger_frame`, origin at the jaw): size, centre (m)."""
    return (g.finger_length, 0.015, 0.015), (g.finger_length / 2, 0.0, 0.035)


def finger_shapes(g: Gripper, spread: float = FINGER_SPREAD_OPEN) -> list[Shape]:
    """The three fingers at ``spread`` (rad), in body coordinates."""
    size, centre = finger_tip(g)
    out = []
    for k in range(3):
        q = finger_frame(k, spread)
        out.append(Shape(f"gripper/finger{k}/tip", "box", size, _vec(np.array(g.jaw) + _rotate(q, centre)), q, FINGER_BROWN))
    return out


def vehicle_shapes(spec: VehicleSpec) -> list[Shape]:
    """The whole vehicle at rest: frame, and the gripper with its fingers open."""
    g = spec.gripper
    return frame_shapes(spec) + (gripper_shapes(g) + finger_shapes(g) if g is not None else [])

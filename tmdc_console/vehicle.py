"""Vehicle description files (YAML in ``sim/vehicles/``): one file per airframe.

The file holds what the simulator, the 3D view and the flight-controller emulation need:
mass, inertia, rotor layout, motor lag, drag, the gripper arm, the onboard sensors and the
attitude/rate controller's gains. A file may start from another with ``extends: NAME`` and
override only what differs (a mapping merges, anything else replaces).

Frames: body FLU with its origin at the airframe's geometric centre in the rotor plane. The
world origin is that point at rest on the ground, so the ground lies at z = -gear_height.
"""

from __future__ import annotations

import math
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .core.gains import GRAVITY
from .datafiles import describe_validation, read_yaml, resolve_data_file

VEHICLE_DIR = Path(__file__).resolve().parent.parent / "sim" / "vehicles"
DEFAULT_VEHICLE = "paper_quad"

Vec3 = tuple[float, float, float]


class VehicleError(ValueError):
    """A vehicle file was refused; the message names the file, the key and what is wrong."""


class _M(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Airframe(_M):
    """The bare frame (no gripper): mass (kg), box size (m) and inertia about its CoG (kg m^2)."""

    mass: float = Field(gt=0, description="kg")
    size: Vec3 = Field(description="frame bounding box x, y, z (m), rotors excluded")
    inertia: Vec3 = Field(description="principal inertia about the frame's CoG (kg m^2)")
    cog: Vec3 = Field((0.0, 0.0, 0.0), description="frame CoG in body coordinates (m)")
    gear_height: float = Field(gt=0, description="body origin above the ground contact when landed (m)")

    @model_validator(mode="after")
    def _positive(self) -> Airframe:
        if min(self.size) <= 0 or min(self.inertia) <= 0:
            raise ValueError("size and inertia must be positive")
        return self


class Rotors(_M):
    """Four rotors in X layout. Thrust is per rotor at full battery."""

    radius: float = Field(gt=0, description="rotor radius (m)")
    arm_length: float = Field(gt=0, description="hub distance from the body origin (m)")
    max_thrust: float = Field(gt=0, description="per-rotor thrust at 100 % command, full battery (N)")
    motor_tau: float = Field(gt=0, le=1.0, description="first-order motor/thrust time constant (s)")
    torque_coefficient: float = Field(ge=0, description="yaw reaction torque per newton of thrust (N m / N)")
    hub_height: float = Field(0.0, description="rotor plane above the body origin (m)")


class Drag(_M):
    """Aerodynamic drag. linear: N per m/s along body x, y, z. rotor: induced drag, N per N of
    total thrust per m/s of horizontal body-frame speed."""

    linear: Vec3 = (0.3, 0.3, 0.4)
    rotor: float = Field(0.01, ge=0)


class Gripper(_M):
    """The off-centre arm with a three-finger jaw. Positions in body coordinates (m)."""

    mass: float = Field(gt=0, description="arm + gripper mass (kg)")
    cog: Vec3 = Field(description="CoG of the arm assembly (m)")
    inertia: Vec3 = Field(description="arm's own principal inertia about its CoG (kg m^2)")
    root: Vec3 = Field(description="where the arm leaves the frame (m)")
    jaw: Vec3 = Field(description="jaw centre, where a grasped payload sits (m)")
    finger_length: float = Field(0.09, gt=0)
    arm_radius: float = Field(0.015, gt=0)


class Battery(_M):
    """Thrust delivered for the same command, as a fraction of a fresh battery's."""

    sag_per_minute: float = Field(0.005, ge=0, le=0.2, description="thrust fraction lost per minute of flight")
    half_charge_factor: float = Field(0.8, gt=0, le=1, description="thrust factor at 50 % charge")
    aged_factor: float = Field(0.75, gt=0, le=1, description="thrust factor of an aged battery, fully charged")
    aged_sag_per_minute: float = Field(0.012, ge=0, le=0.2)


class Sensors(_M):
    """Onboard sensing as in the paper: slow SLAM position, an 80 Hz IMU, an EKF."""

    position_hz: float = Field(30.0, gt=0)
    position_noise: float = Field(0.01, ge=0, description="m, 1 sigma per axis")
    position_latency: float = Field(0.030, ge=0, le=1.0, description="s from capture to the EKF")
    imu_hz: float = Field(80.0, gt=0)
    accel_noise: float = Field(0.08, ge=0, description="m/s^2, 1 sigma")
    accel_bias: float = Field(0.05, ge=0, description="m/s^2, 1 sigma of the per-flight constant bias")
    gyro_noise: float = Field(0.005, ge=0, description="rad/s, 1 sigma")
    gyro_bias: float = Field(0.002, ge=0, description="rad/s, 1 sigma")
    attitude_noise: float = Field(0.003, ge=0, description="rad, 1 sigma of the flight controller's attitude estimate")
    vibration: float = Field(
        0.0,
        ge=0,
        le=50.0,
        description="m/s^2 peak that one rotor's imbalance puts on the accelerometer at hover thrust, before the IMU "
        "averages it over its sample window (0 = balanced rotors; a well-balanced large quad is ~1-3)",
    )
    vibration_hz: float = Field(65.0, gt=0, le=1000.0, description="rotor rotation rate at hover thrust (Hz)")
    vibration_vertical: float = Field(0.5, ge=0, le=2.0, description="z amplitude of the vibration / its x-y amplitude")


class FlightController(_M):
    """Emulated attitude and rate controller, tuned for the airframe with its gripper.

    It is told the nominal inertia (frame + gripper) but never a payload.
    """

    rate_hz: float = Field(500.0, ge=400.0, description="attitude/rate loop rate (Hz)")
    attitude_p: tuple[float, float] = Field((6.0, 6.0), description="roll, pitch: rad/s per rad")
    rate_p: Vec3 = Field((18.0, 18.0, 8.0), description="rad/s^2 per rad/s (scaled by inertia to torque)")
    rate_i: Vec3 = Field((12.0, 12.0, 4.0), description="rad/s^2 per rad")
    rate_d: Vec3 = Field((0.6, 0.6, 0.0), description="rad/s^2 per rad/s^2")
    rate_i_max: float = Field(20.0, ge=0, description="clamp on the integral share (rad/s^2)")
    max_rate: Vec3 = Field((3.0, 3.0, 1.5), description="rad/s")


class VehicleSpec(_M):
    """A whole vehicle file."""

    name: str
    description: str = ""
    airframe: Airframe
    rotors: Rotors
    drag: Drag = Drag()
    gripper: Gripper | None = None
    battery: Battery = Battery()
    sensors: Sensors = Sensors()
    flight_controller: FlightController = FlightController()
    physics_hz: float = Field(1000.0, ge=500.0, description="physics step rate (Hz)")
    source: str = Field("", exclude=True)

    @model_validator(mode="after")
    def _rates(self) -> VehicleSpec:
        ratio = self.physics_hz / self.flight_controller.rate_hz
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(
                f"physics_hz ({self.physics_hz:g}) must be an integer multiple of flight_controller.rate_hz ({self.flight_controller.rate_hz:g})"
            )
        gap = 2 * self.rotors.arm_length * math.sin(math.pi / 4) - 2 * self.rotors.radius
        if gap < 0:
            raise ValueError(
                f"rotors overlap: adjacent hubs are {2 * self.rotors.arm_length * math.sin(math.pi / 4):.3f} m apart, "
                f"rotor diameter {2 * self.rotors.radius:.3f} m"
            )
        return self

    # ---- derived quantities ---------------------------------------------------------------
    @property
    def with_gripper(self) -> bool:
        return self.gripper is not None

    @cached_property
    def mass(self) -> float:
        """Total mass without payload (kg)."""
        return self.airframe.mass + (self.gripper.mass if self.gripper else 0.0)

    @cached_property
    def cog(self) -> np.ndarray:
        """Combined CoG of frame + gripper in body coordinates (m)."""
        c = np.array(self.airframe.cog) * self.airframe.mass
        if self.gripper:
            c = c + np.array(self.gripper.cog) * self.gripper.mass
        return c / self.mass

    @cached_property
    def inertia(self) -> np.ndarray:
        """Principal inertia about the combined CoG (kg m^2), parallel-axis theorem.

        Products of inertia from the off-centre arm are dropped (PyBullet takes a diagonal);
        for the default arm they are under 4 % of the diagonal terms.
        """
        parts = [(self.airframe.mass, np.array(self.airframe.cog), np.array(self.airframe.inertia))]
        if self.gripper:
            parts.append((self.gripper.mass, np.array(self.gripper.cog), np.array(self.gripper.inertia)))
        total = np.zeros(3)
        for m, c, i in parts:
            d = c - self.cog
            total += i + m * np.array([d[1] ** 2 + d[2] ** 2, d[0] ** 2 + d[2] ** 2, d[0] ** 2 + d[1] ** 2])
        return total

    @cached_property
    def rotor_positions(self) -> np.ndarray:
        """Hub positions (4, 3) in body coordinates: front-right, rear-left, front-left, rear-right
        (PX4's quad-X order), in the rotor plane."""
        a = self.rotors.arm_length / math.sqrt(2)
        h = self.rotors.hub_height
        return np.array([[a, -a, h], [-a, a, h], [a, a, h], [-a, -a, h]])

    @property
    def rotor_spin(self) -> np.ndarray:
        """+1 = the rotor turns counter-clockwise seen from above (reaction torque -z)."""
        return np.array([1.0, 1.0, -1.0, -1.0])

    @property
    def max_total_thrust(self) -> float:
        """Total thrust at 100 % with a fresh battery (N): what 100 % means."""
        return 4 * self.rotors.max_thrust

    @property
    def hover_thrust_pct(self) -> float:
        """Hover thrust (%) of the vehicle without payload, fresh battery, out of ground effect."""
        return 100.0 * self.mass * GRAVITY / self.max_total_thrust

    @property
    def half_width(self) -> float:
        """Largest |y| of the vehicle (rotor tips or frame), for wall clearance (m)."""
        a = self.rotors.arm_length / math.sqrt(2)
        return max(a + self.rotors.radius, self.airframe.size[1] / 2)


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def resolve_vehicle_path(name_or_path: str | Path) -> Path:
    """A path as given, or a name looked up in ``sim/vehicles/`` (with or without .yaml)."""
    return resolve_data_file(name_or_path, VEHICLE_DIR, "vehicle", VehicleError)


def _read(path: Path, seen: tuple[Path, ...] = ()) -> dict[str, Any]:
    if path in seen:
        raise VehicleError(f"{path}: 'extends' loops back to itself")
    data = read_yaml(path, VehicleError)
    if not isinstance(data, dict):
        raise VehicleError(f"{path}: a vehicle file must be a mapping, got {type(data).__name__}")
    parent = data.pop("extends", None)
    if parent:
        data = _merge(_read(resolve_vehicle_path(parent), (*seen, path)), data)
    return data


def vehicle_from_mapping(data: dict[str, Any], source: str = "<vehicle>") -> VehicleSpec:
    """Validate a parsed vehicle description, naming ``source`` and the key in any error."""
    try:
        return VehicleSpec(**data, source=source)
    except ValidationError as exc:
        raise VehicleError(f"{source}: {describe_validation(exc)}") from None
    except TypeError as exc:
        raise VehicleError(f"{source}: {exc}") from None


def load_vehicle(name_or_path: str | Path = DEFAULT_VEHICLE) -> VehicleSpec:
    """Read and validate a vehicle file (a path, or a name in ``sim/vehicles/``)."""
    path = resolve_vehicle_path(name_or_path)
    return vehicle_from_mapping(_read(path), str(path))

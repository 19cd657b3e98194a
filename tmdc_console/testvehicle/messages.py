"""The status messages a PX4 autopilot sends, made from the test vehicle's simulated state:
SYS_STATUS (sensor and pre-arm health bits, battery), BATTERY_STATUS, GLOBAL_POSITION_INT,
GPS_RAW_INT, HOME_POSITION, AUTOPILOT_VERSION. Field units as in MAVLink's common.xml; the
vehicle's state comes in ENU (m, m/s) about its boot origin ``origin`` (lat deg, lon deg, alt m).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..hil.frames import enu_to_ned, ned_to_geodetic

# MAV_SYS_STATUS_SENSOR bits the vehicle has (present = enabled = healthy)
SENSOR_BITS = (
    1  # 3D gyro
    | 2  # 3D accel
    | 4  # 3D mag
    | 8  # absolute pressure
    | 32  # GPS
    | 1024  # angular rate control
    | 2048  # attitude stabilisation
    | 4096  # yaw position
    | 8192  # z/altitude control
    | 16384  # x/y position control
    | 32768  # motor outputs
    | 2097152  # AHRS
    | 33554432  # battery
)
PREARM_CHECK = 268435456  # MAV_SYS_STATUS_PREARM_CHECK: healthy = arming would be accepted
CAPABILITIES = (
    2  # PARAM_FLOAT
    | 8  # COMMAND_INT
    | 16  # PARAM_ENCODE_BYTEWISE (how PX4 sends int32 parameters)
    | 64  # SET_ATTITUDE_TARGET
    | 128  # SET_POSITION_TARGET_LOCAL_NED
    | 2048  # FLIGHT_TERMINATION
    | 8192  # MAVLINK2
)
#: the PX4 release whose behaviour the vehicle follows (AUTOPILOT_VERSION, type DEV = 0: not a PX4 build)
PX4_VERSION = (1, 15, 0)
CELLS, CAPACITY_MAH = 4, 5000.0
UINT16_MAX, INT16_MAX = 65535, 32767


class Battery:
    """A 4S LiPo drained by the rotors' ideal (momentum-theory) power over a 60 % efficiency:
    enough for telemetry that moves plausibly, not a battery model to plan flights on."""

    def __init__(self, rotor_radius: float) -> None:
        self.disk = math.pi * rotor_radius**2
        self.consumed_mah = 0.0
        self.energy_j = 0.0
        self.current = 0.0

    def update(self, dt: float, rotor_thrust: list[float] | np.ndarray) -> None:
        power = sum(max(float(t), 0.0) ** 1.5 for t in rotor_thrust) / math.sqrt(2.0 * 1.225 * self.disk) / 0.6
        v = self.voltage
        self.current = power / v + 0.3  # + the electronics
        self.consumed_mah += self.current * dt / 3.6
        self.energy_j += self.current * v * dt

    @property
    def remaining(self) -> float:
        """0..1"""
        return min(max(1.0 - self.consumed_mah / CAPACITY_MAH, 0.0), 1.0)

    @property
    def cell_voltage(self) -> float:
        return 3.5 + 0.7 * self.remaining - 0.002 * self.current  # V: 4.2 full, 3.5 empty, a little sag

    @property
    def voltage(self) -> float:
        return CELLS * self.cell_voltage


def sys_status(mod: Any, bat: Battery, armable: bool) -> Any:
    health = SENSOR_BITS | (PREARM_CHECK if armable else 0)
    present = SENSOR_BITS | PREARM_CHECK
    return mod.MAVLink_sys_status_message(
        present,
        present,
        health,
        150,  # load 15 %
        int(bat.voltage * 1000),
        int(bat.current * 100),
        int(round(bat.remaining * 100)),
        0,
        0,
        0,
        0,
        0,
        0,
    )


def battery_status(mod: Any, bat: Battery) -> Any:
    cell_mv = int(bat.cell_voltage * 1000)
    voltages = [cell_mv] * CELLS + [UINT16_MAX] * (10 - CELLS)
    return mod.MAVLink_battery_status_message(
        0,
        1,  # MAV_BATTERY_FUNCTION_ALL
        3,  # MAV_BATTERY_TYPE_LIPO
        INT16_MAX,  # temperature unknown
        voltages,
        int(bat.current * 100),
        int(bat.consumed_mah),
        int(bat.energy_j / 100.0),
        int(round(bat.remaining * 100)),
        0,
        1,  # MAV_BATTERY_CHARGE_STATE_OK
        [0, 0, 0, 0],
        0,
        0,
    )


def global_position_int(
    mod: Any, t_ms: int, p: np.ndarray, v: np.ndarray, yaw_enu: float, home: np.ndarray, origin: tuple
) -> Any:
    lat, lon, alt = ned_to_geodetic(enu_to_ned(p), origin)
    vn = enu_to_ned(v) * 100.0
    hdg = int(round(math.degrees(math.pi / 2 - yaw_enu))) % 360 * 100 if math.isfinite(yaw_enu) else 65535
    return mod.MAVLink_global_position_int_message(
        t_ms,
        _i32(lat * 1e7),
        _i32(lon * 1e7),
        _i32(alt * 1000),
        _i32((p[2] - home[2]) * 1000),
        *(_i16(x) for x in vn),
        hdg,
    )


def gps_raw_int(mod: Any, t_us: int, p: np.ndarray, v: np.ndarray, origin: tuple) -> Any:
    lat, lon, alt = ned_to_geodetic(enu_to_ned(p), origin)
    vn = enu_to_ned(v)
    gs = math.hypot(vn[0], vn[1])
    cog = int(round(math.degrees(math.atan2(vn[1], vn[0])))) % 360 * 100 if math.isfinite(gs) and gs > 0.1 else UINT16_MAX
    return mod.MAVLink_gps_raw_int_message(
        t_us,
        3,  # 3D fix
        _i32(lat * 1e7),
        _i32(lon * 1e7),
        _i32(alt * 1000),
        80,  # HDOP 0.8
        120,  # VDOP 1.2
        min(int(gs * 100), UINT16_MAX - 1) if math.isfinite(gs) else UINT16_MAX,
        cog,
        12,
        _i32(alt * 1000),
        500,  # h_acc mm
        800,  # v_acc mm
        300,  # vel_acc mm/s
        0,
        0,  # yaw: not available
    )


def home_position(mod: Any, t_us: int, home: np.ndarray, origin: tuple) -> Any:
    lat, lon, alt = ned_to_geodetic(enu_to_ned(home), origin)
    x, y, z = (float(c) for c in enu_to_ned(home))
    return mod.MAVLink_home_position_message(
        _i32(lat * 1e7), _i32(lon * 1e7), _i32(alt * 1000), x, y, z, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, t_us
    )


def autopilot_version(mod: Any, sysid: int) -> Any:
    major, minor, patch = PX4_VERSION
    sw = (major << 24) | (minor << 16) | (patch << 8)  # type byte 0: FIRMWARE_VERSION_TYPE_DEV
    custom = list(b"tmdcveh\x00")
    return mod.MAVLink_autopilot_version_message(CAPABILITIES, sw, sw, 0, 0, custom, custom, [0] * 8, 0, 0, sysid, [0] * 18)


def _i16(x: float) -> int:
    return int(max(-32768, min(32767, round(float(x)))))


def _i32(x: float) -> int:
    """An int32 field: a state far out of range (a vehicle sent 1000 km away) saturates, never fails."""
    return int(max(-(2**31), min(2**31 - 1, round(float(x))))) if math.isfinite(x) else 0

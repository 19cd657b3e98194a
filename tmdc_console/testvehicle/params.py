"""The PX4 parameters the test vehicle models, and the MAVLink parameter protocol over them.

Names, defaults and ranges follow PX4's parameter reference (``commander_params.yaml``,
``mc_pos_control_params.c``, ``navigator/*_params.c``); defaults the test vehicle changes are
marked ``ours`` (``docs/test-vehicle.md`` lists them). Integers travel the way PX4 sends them, "bytewise" in
PARAM_VALUE's float (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE, announced in
AUTOPILOT_VERSION), which is what MAVSDK and QGroundControl decode for a PX4 autopilot.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32 = 6, 9


@dataclass
class Param:
    """One parameter: PX4 name, int or float, value, the allowed range (refused outside it), unit."""

    name: str
    value: float | int
    lo: float
    hi: float
    unit: str = ""
    is_int: bool = False

    @property
    def mav_type(self) -> int:
        return MAV_PARAM_TYPE_INT32 if self.is_int else MAV_PARAM_TYPE_REAL32


def _defaults(hover_thrust: float, hil: bool, loss_action: int) -> list[Param]:
    f, i = Param, lambda n, v, lo, hi, u="": Param(n, int(v), lo, hi, u, True)
    return [
        f("MIS_TAKEOFF_ALT", 2.5, 0.0, 80.0, "m"),
        f("COM_OF_LOSS_T", 1.0, 0.0, 60.0, "s"),
        i("COM_OBL_RC_ACT", loss_action, 0, 7),
        f("COM_DISARM_LAND", 2.0, -1.0, 20.0, "s"),
        f("COM_DISARM_PRFLT", 10.0, -1.0, 20.0, "s"),
        f("MPC_THR_HOVER", round(hover_thrust, 4), 0.1, 0.8),
        f("MPC_TKO_SPEED", 1.5, 1.0, 5.0, "m/s"),
        f("MPC_LAND_SPEED", 0.7, 0.6, 10.0, "m/s"),
        f("MPC_LAND_CRWL", 0.3, 0.1, 10.0, "m/s"),
        f("MPC_LAND_ALT3", 1.0, 0.0, 10.0, "m"),
        f("MPC_XY_CRUISE", 5.0, 3.0, 20.0, "m/s"),
        f("MPC_Z_VEL_MAX_UP", 3.0, 0.5, 8.0, "m/s"),
        f("MPC_Z_VEL_MAX_DN", 1.5, 0.5, 4.0, "m/s"),
        f("MPC_TILTMAX_AIR", 45.0, 20.0, 89.0, "deg"),
        f("MPC_XY_P", 0.95, 0.0, 2.0),
        f("MPC_Z_P", 1.0, 0.0, 1.5),
        f("MPC_XY_VEL_P_ACC", 1.8, 1.2, 5.0),
        f("MPC_XY_VEL_I_ACC", 0.4, 0.0, 60.0),
        f("MPC_Z_VEL_P_ACC", 4.0, 2.0, 15.0),
        f("MPC_Z_VEL_I_ACC", 2.0, 0.2, 3.0),
        f("MPC_YAWRAUTO_MAX", 45.0, 5.0, 360.0, "deg/s"),
        f("RTL_RETURN_ALT", 30.0, 0.0, 150.0, "m"),
        f("RTL_DESCEND_ALT", 10.0, 2.0, 100.0, "m"),
        f("RTL_LAND_DELAY", 0.0, -1.0, 300.0, "s"),
        i("NAV_DLL_ACT", 0, 0, 6),
        i("SYS_HITL", 1 if hil else 0, -1, 2),
    ]


class Params:
    """The parameter table. ``get(name)`` for the vehicle's own use; ``set`` validates."""

    def __init__(self, hover_thrust: float, hil: bool = False, loss_action: int = 4) -> None:
        self._list = _defaults(hover_thrust, hil, loss_action)
        self._by_name = {p.name: p for p in self._list}

    def __len__(self) -> int:
        return len(self._list)

    def __getitem__(self, name: str) -> float:
        return self._by_name[name].value

    def index(self, name: str) -> int | None:
        p = self._by_name.get(name)
        return None if p is None else self._list.index(p)

    def by_index(self, i: int) -> Param | None:
        return self._list[i] if 0 <= i < len(self._list) else None

    def find(self, name: str) -> Param | None:
        return self._by_name.get(name)

    def all(self) -> list[Param]:
        return list(self._list)

    def set(self, name: str, wire_value: float, mav_type: int) -> tuple[Param | None, str]:
        """Set from a PARAM_SET (value as on the wire); returns (param or None, error text or "")."""
        p = self._by_name.get(name)
        if p is None:
            return None, f"unknown param: {name}"
        value = decode(wire_value, mav_type if mav_type in (MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32) else p.mav_type)
        if p.is_int and mav_type == MAV_PARAM_TYPE_REAL32 and math.isfinite(value):
            value = round(value)  # a float for an int param: take its value (PX4 converts as well)
        if not math.isfinite(value):
            return p, f"{name}: refused non-finite value"
        if not p.lo <= value <= p.hi:
            return p, f"{name}: {value:g} outside [{p.lo:g}, {p.hi:g}]"
        p.value = int(value) if p.is_int else float(value)
        return p, ""


def encode(p: Param) -> float:
    """PARAM_VALUE.param_value of ``p``: the float, or the int32's bytes read as a float (bytewise)."""
    if p.is_int:
        return struct.unpack("<f", struct.pack("<i", int(p.value)))[0]
    return float(p.value)


def decode(wire: float, mav_type: int) -> float:
    """The value a PARAM_SET carries: an int32 type reads the float's bytes back (bytewise)."""
    if mav_type == MAV_PARAM_TYPE_INT32:
        try:
            return float(struct.unpack("<i", struct.pack("<f", wire))[0])
        except (struct.error, OverflowError):
            return math.nan
    return float(wire)


def param_name(raw: str | bytes) -> str:
    """A param_id field (16 chars, NUL-padded when shorter) as a clean name."""
    text = raw.decode("ascii", errors="replace") if isinstance(raw, bytes) else str(raw)
    return text.split("\x00", 1)[0].strip()

"""PX4's flight modes as MAVLink carries them, and the PX4 behaviour the test vehicle follows.

HEARTBEAT.custom_mode packs PX4's ``px4_custom_mode`` union (``src/modules/commander/
px4_custom_mode.h``): ``uint16 reserved; uint8 main_mode; uint8 sub_mode`` -> custom_mode =
(main << 16) | (sub << 24). MAV_CMD_DO_SET_MODE takes them *unpacked*: param1 =
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED (1), param2 = main, param3 = sub (Commander.cpp).
"""

from __future__ import annotations

#: name -> (main mode, sub mode), from px4_custom_mode.h
MODES: dict[str, tuple[int, int]] = {
    "MANUAL": (1, 0),
    "ALTCTL": (2, 0),
    "POSCTL": (3, 0),
    "AUTO.READY": (4, 1),
    "AUTO.TAKEOFF": (4, 2),
    "AUTO.LOITER": (4, 3),
    "AUTO.MISSION": (4, 4),
    "AUTO.RTL": (4, 5),
    "AUTO.LAND": (4, 6),
    "ACRO": (5, 0),
    "OFFBOARD": (6, 0),
    "STABILIZED": (7, 0),
}
_BY_CODE = {v: k for k, v in MODES.items()}

# MAV_MODE_FLAG bits (MAVLink common.xml)
FLAG_CUSTOM_MODE_ENABLED = 1
FLAG_TEST_ENABLED = 2
FLAG_AUTO_ENABLED = 4
FLAG_GUIDED_ENABLED = 8
FLAG_STABILIZE_ENABLED = 16
FLAG_HIL_ENABLED = 32
FLAG_MANUAL_INPUT_ENABLED = 64
FLAG_SAFETY_ARMED = 128

#: MAV_CMD_COMPONENT_ARM_DISARM param2 that forces a disarm in flight (PX4 Commander)
FORCE_DISARM_MAGIC = 21196

#: Test-vehicle hooks (MAV_CMD_USER_1..2 from common.xml; a real PX4 answers UNSUPPORTED).
#: USER_1: apply an external force, param1..3 = force (N, world NED), param4 = duration (s).
CMD_TEST_PUSH = 31010
#: USER_2: report counters as NAMED_VALUE_INT messages (rx counts, rejects, arming state).
CMD_TEST_STATS = 31011

#: s without offboard set points before the offboard-loss failsafe (PX4's COM_OF_LOSS_T default);
#: the test vehicle's other parameters are in :mod:`.params`
COM_OF_LOSS_T = 1.0


def custom_mode(name: str) -> int:
    """HEARTBEAT.custom_mode of a PX4 mode name (e.g. ``OFFBOARD`` -> 393216)."""
    main, sub = MODES[name]
    return (main << 16) | (sub << 24)


def decode_custom_mode(cm: int) -> tuple[int, int]:
    """(main, sub) of a HEARTBEAT.custom_mode."""
    return (cm >> 16) & 0xFF, (cm >> 24) & 0xFF


def mode_name(base_mode: int, cm: int) -> str:
    """PX4 mode name of a HEARTBEAT, or ``CUSTOM(main,sub)``/``NONE`` when unknown."""
    if not base_mode & FLAG_CUSTOM_MODE_ENABLED:
        return "NONE"
    main, sub = decode_custom_mode(cm)
    name = _BY_CODE.get((main, sub)) or _BY_CODE.get((main, 0))
    return name or f"CUSTOM({main},{sub})"


def mode_from_command(param1: float, param2: float, param3: float) -> str | None:
    """The mode a DO_SET_MODE asks for (None when param1 lacks CUSTOM_MODE_ENABLED or unknown)."""
    if not int(param1) & FLAG_CUSTOM_MODE_ENABLED:
        return None
    main, sub = int(param2) & 0xFF, int(param3) & 0xFF
    return _BY_CODE.get((main, sub)) or (_BY_CODE.get((main, 0)) if main != 4 else None)


def base_mode_flags(name: str, armed: bool, hil: bool = False) -> int:
    """HEARTBEAT.base_mode PX4 reports for a mode (flags as in pymavlink's px4_map)."""
    flags = FLAG_CUSTOM_MODE_ENABLED
    if name in ("OFFBOARD",) or name.startswith("AUTO."):
        flags |= FLAG_AUTO_ENABLED | FLAG_GUIDED_ENABLED | FLAG_STABILIZE_ENABLED
    elif name in ("POSCTL", "ALTCTL", "STABILIZED"):
        flags |= FLAG_MANUAL_INPUT_ENABLED | FLAG_STABILIZE_ENABLED | (FLAG_GUIDED_ENABLED if name == "POSCTL" else 0)
    elif name in ("MANUAL", "ACRO"):
        flags |= FLAG_MANUAL_INPUT_ENABLED
    if armed:
        flags |= FLAG_SAFETY_ARMED
    if hil:
        flags |= FLAG_HIL_ENABLED
    return flags

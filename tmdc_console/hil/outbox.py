"""What the console sends the vehicle, as MAVLink messages: its HEARTBEAT, the stream requests,
commands (mode, arm, disarm, the KILL's force-disarm, the LAND after a failsafe), TIMESYNC and
the offboard set point. A MAVLink adapter: set points and pushes come in ENU/FLU and leave in
NED/FRD (:mod:`.frames`).

Times are the plant's monotonic clock (s); nothing here reads a clock. Sends go to the plant's
current link (``link()``: a reconnect replaces it).
"""

from __future__ import annotations

import threading
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..core.frames import euler_to_quat, quat_to_euler
from . import px4
from .arming import MAV_CMD_ARM_DISARM, MAV_CMD_DO_SET_MODE
from .frames import ned_to_enu, quat_enu_flu_to_ned_frd, quat_ned_frd_to_enu_flu
from .link import MavLink, TlogWriter
from .profile import LinkProfile
from .safety import Limited
from .timesync import TimesyncReply

MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, MAV_STATE_ACTIVE = 18, 8, 4
ATTITUDE_TARGET_IGNORE_ROLL_PITCH_RATE = 1 | 2  # roll and pitch rate ignored: attitude + yaw rate + thrust
STREAM_REQUEST_EVERY = 0.5  #: s between two rounds of stream requests
STREAM_TRIES = 3  #: requests per stream and session (a vehicle that ignores them is not flooded)


class Outbox:
    """The console's messages to the vehicle of ``profile`` (its target system and component)."""

    def __init__(self, profile: LinkProfile, link: Callable[[], MavLink]) -> None:
        self.profile = profile
        self._link = link
        self.restart()

    def restart(self) -> None:
        """A new session: heartbeat due at once, every stream requested afresh."""
        self._next_hb = 0.0
        self._next_stream_req = 0.0
        self._stream_tries: Counter[int] = Counter()

    def send(self, msg: Any) -> None:
        self._link().send(msg)

    @property
    def mod(self) -> Any:
        """The link's pymavlink dialect module (message classes)."""
        return self._link().mod

    # ---- periodic ----------------------------------------------------------------------------
    def heartbeat(self, now: float) -> None:
        """The console's HEARTBEAT (an onboard controller) when due, at ``rates.heartbeat`` Hz."""
        if now < self._next_hb:
            return
        self._next_hb = now + 1.0 / self.profile.rates.heartbeat
        mod = self.mod
        self.send(mod.MAVLink_heartbeat_message(MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, 0, 0, MAV_STATE_ACTIVE, 3))

    def request_streams(self, now: float) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL for each of ``rates.streams`` (Hz; <= 0 disables one),
        every 0.5 s, at most :data:`STREAM_TRIES` times each (names the dialect lacks: never)."""
        if now < self._next_stream_req:
            return
        self._next_stream_req = now + STREAM_REQUEST_EVERY
        mod = self.mod
        for name, hz in self.profile.rates.streams.items():
            msg_id = getattr(mod, f"MAVLINK_MSG_ID_{name}", None)
            if msg_id is None or self._stream_tries[msg_id] >= STREAM_TRIES:
                continue
            self._stream_tries[msg_id] += 1
            interval = -1.0 if hz <= 0 else 1e6 / hz  # us; -1 disables the stream
            self.command_long(MAV_CMD_SET_MESSAGE_INTERVAL, float(msg_id), interval)

    def timesync_request(self, ts1: int) -> None:
        self.send(self.mod.MAVLink_timesync_message(0, ts1))

    def timesync_reply(self, reply: TimesyncReply) -> None:
        self.send(self.mod.MAVLink_timesync_message(reply.tc1, reply.ts1))

    # ---- commands ----------------------------------------------------------------------------
    def command_long(self, command: int, *params: float) -> None:
        """COMMAND_LONG to the vehicle, params 1..7 (missing ones 0)."""
        p = list(params) + [0.0] * (7 - len(params))
        pr = self.profile
        self.send(self.mod.MAVLink_command_long_message(pr.target_system, pr.target_component, command, 0, *p))

    def set_mode(self, name: str) -> None:
        """DO_SET_MODE to a PX4 mode by name (:data:`~.px4.MODES`)."""
        main, sub = px4.MODES[name]
        self.command_long(MAV_CMD_DO_SET_MODE, float(px4.FLAG_CUSTOM_MODE_ENABLED), float(main), float(sub))

    def land_in_background(self) -> None:
        """AUTO.LAND from a thread of its own: a failsafe never waits for a dead link's send."""
        threading.Thread(target=self.set_mode, args=("AUTO.LAND",), daemon=True).start()

    def arm(self) -> None:
        self.command_long(MAV_CMD_ARM_DISARM, 1.0, 0.0)

    def disarm(self) -> None:
        """A disarm PX4 may refuse (in flight)."""
        self.command_long(MAV_CMD_ARM_DISARM, 0.0, 0.0)

    def force_disarm(self) -> None:
        """The KILL: ARM_DISARM 0 with param2 = 21196, obeyed in flight (the motors stop)."""
        self.command_long(MAV_CMD_ARM_DISARM, 0.0, float(px4.FORCE_DISARM_MAGIC))

    def push(self, force_enu: tuple[float, float, float], duration: float) -> None:
        """The test vehicle's push hook (MAV_CMD_USER_1): ``force_enu`` N in the world ENU frame,
        sent as NED, for ``duration`` s."""
        f = ned_to_enu(force_enu)  # the map is its own inverse: ENU -> NED
        self.command_long(px4.CMD_TEST_PUSH, float(f[0]), float(f[1]), float(f[2]), float(duration))

    # ---- the set point -----------------------------------------------------------------------
    def attitude_target(self, lim: Limited, yaw: float, t_ms: int) -> Any:
        """SET_ATTITUDE_TARGET (built, not sent): attitude q (NED/FRD) of roll*, pitch* (rad, ENU/FLU
        ZYX) at the current heading ``yaw`` (rad, ENU), body yaw rate (FRD z is down: the FLU rate
        changes sign), thrust % -> 0..1; ``t_ms`` the plant's time in ms (wraps at 2^32)."""
        q = quat_enu_flu_to_ned_frd(euler_to_quat(lim.roll, lim.pitch, yaw))
        p = self.profile
        return self.mod.MAVLink_set_attitude_target_message(
            t_ms & 0xFFFFFFFF,
            p.target_system,
            p.target_component,
            ATTITUDE_TARGET_IGNORE_ROLL_PITCH_RATE,
            [float(x) for x in q],
            0.0,
            0.0,
            -lim.yaw_rate,
            lim.thrust / 100.0,
        )


class WouldSend:
    """The dry run's log: set points packed as they would have left (their own sequence numbers)
    into ``would_send.tlog`` at ``path`` (None: counted only, not kept)."""

    def __init__(self, mod: Any, profile: LinkProfile, path: str | Path | None) -> None:
        self.tlog = TlogWriter(path) if path else None
        self._mav = mod.MAVLink(_Sink(), srcSystem=profile.source_system, srcComponent=profile.source_component)

    def write(self, msg: Any) -> None:
        if self.tlog is None:
            return
        self.tlog.write(msg.pack(self._mav))
        self._mav.seq = (self._mav.seq + 1) % 256


class _Sink:
    """A file-like nothing: the dry-run codec packs frames that never go out."""

    def write(self, buf: bytes) -> None:  # file protocol
        pass


def yaw_of(msg_q: Any) -> float:
    """Heading (rad, ENU) of a MAVLink NED/FRD quaternion (helper for tests and tools)."""
    return quat_to_euler(quat_ned_frd_to_enu_flu(msg_q))[2]

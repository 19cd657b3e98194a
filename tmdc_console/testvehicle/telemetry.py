"""The test vehicle's streams: one sender per message, found in :attr:`Telemetry.STREAMS` (the
ones made from the vehicle's status) or :attr:`Telemetry.STATE_STREAMS` (the ones made from its
state estimate, sent once there is one), at the rates of :data:`DEFAULT_STREAMS` or as asked
(MAV_CMD_SET_MESSAGE_INTERVAL, MAV_CMD_REQUEST_MESSAGE)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

from ..core.frames import euler_to_matrix, euler_to_quat
from ..hil import px4
from ..hil.frames import enu_to_ned, euler_enu_to_ned, flu_to_frd, mag_frd, pressure_hpa, quat_enu_flu_to_ned_frd
from . import messages as msgs

MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4 = 2, 12
MAV_STATE_STANDBY, MAV_STATE_ACTIVE, MAV_STATE_CRITICAL = 3, 4, 5
LANDED_ON_GROUND, LANDED_IN_AIR, LANDED_TAKEOFF, LANDED_LANDING = 1, 2, 3, 4
HOME = (47.397742, 8.545594, 488.0)  # the local origin, PX4 SITL's default home (Zurich)

#: default stream rates (Hz), like PX4's "onboard" MAVLink mode; 0 = off until requested
DEFAULT_STREAMS = {
    "HEARTBEAT": 1.0,
    "ATTITUDE": 50.0,
    "LOCAL_POSITION_NED": 30.0,
    "GLOBAL_POSITION_INT": 10.0,
    "GPS_RAW_INT": 5.0,
    "HIGHRES_IMU": 50.0,
    "EXTENDED_SYS_STATE": 5.0,
    "SYS_STATUS": 1.0,
    "BATTERY_STATUS": 1.0,
    "HOME_POSITION": 0.5,
    "ATTITUDE_QUATERNION": 0.0,
    "ODOMETRY": 0.0,
    "SCALED_IMU": 0.0,
}
#: messages sent only when asked for (MAV_CMD_REQUEST_MESSAGE)
ONE_SHOT = ("AUTOPILOT_VERSION",)


class Telemetry:
    """The stream half of :class:`~.vehicle.TestVehicle` (a mixin: it reads the vehicle's
    commander, navigator, backend and battery)."""

    cmdr: Any
    nav: Any
    backend: Any
    battery: Any
    args: Any
    mod: Any
    streams: dict[str, float]
    next_t: dict[str, float]

    def telemetry(self, now: float) -> None:
        for name, hz in self.streams.items():
            if hz <= 0 or now < self.next_t[name]:
                continue
            nt = self.next_t[name] + 1.0 / hz
            self.next_t[name] = nt if nt > now - 1.0 / hz else now  # keep the grid; after a stall, restart it
            self.send_stream(name, now)

    def landed_state(self) -> int:
        c = self.cmdr
        if c.landed:
            return LANDED_ON_GROUND
        if c.mode == "AUTO.TAKEOFF":
            return LANDED_TAKEOFF
        if c.mode == "AUTO.LAND" or (c.mode == "AUTO.RTL" and self.nav.phase == "land"):
            return LANDED_LANDING
        return LANDED_IN_AIR

    def send_stream(self, name: str, now: float) -> None:
        sender = self.STREAMS.get(name)
        if sender is not None:
            sender(self, now)
            return
        st = self.backend.state()
        if st is None:
            return
        sender = self.STATE_STREAMS.get(name)
        if sender is not None:
            sender(self, now, st)

    # ---- status ----------------------------------------------------------------------------------
    def _heartbeat(self, now: float) -> None:
        # PX4: STANDBY disarmed, ACTIVE armed, CRITICAL while a failsafe is active
        c = self.cmdr
        status = MAV_STATE_STANDBY if not c.armed else MAV_STATE_CRITICAL if c.failsafe else MAV_STATE_ACTIVE
        base = px4.base_mode_flags(c.mode, c.armed, self.backend.hil)
        self.send(
            self.mod.MAVLink_heartbeat_message(MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, base, px4.custom_mode(c.mode), status, 3)
        )

    def _extended_sys_state(self, now: float) -> None:
        self.send(self.mod.MAVLink_extended_sys_state_message(0, self.landed_state()))

    def _sys_status(self, now: float) -> None:
        self.send(msgs.sys_status(self.mod, self.battery, not self.cmdr.arming_blocker(now)))

    def _battery_status(self, now: float) -> None:
        self.send(msgs.battery_status(self.mod, self.battery))

    def _autopilot_version(self, now: float) -> None:
        self.send(msgs.autopilot_version(self.mod, self.args.sysid))

    def _home_position(self, now: float) -> None:
        self.send(msgs.home_position(self.mod, self.boot_us(now), self.nav.home, HOME))

    # ---- state -----------------------------------------------------------------------------------
    def _global_position_int(self, now: float, st: Any) -> None:
        self.send(msgs.global_position_int(self.mod, self.boot_ms(now), st.p, st.v, st.rpy[2], self.nav.home, HOME))

    def _gps_raw_int(self, now: float, st: Any) -> None:
        self.send(msgs.gps_raw_int(self.mod, self.boot_us(now), st.p, st.v, HOME))

    def _attitude(self, now: float, st: Any) -> None:
        r, p, y = euler_enu_to_ned(*st.rpy)
        w = flu_to_frd(st.omega)
        self.send(self.mod.MAVLink_attitude_message(self.boot_ms(now), r, p, y, *map(float, w)))

    def _attitude_quaternion(self, now: float, st: Any) -> None:
        q = quat_enu_flu_to_ned_frd(euler_to_quat(*st.rpy))
        w = flu_to_frd(st.omega)
        self.send(self.mod.MAVLink_attitude_quaternion_message(self.boot_ms(now), *map(float, q), *map(float, w), [0.0] * 4))

    def _local_position_ned(self, now: float, st: Any) -> None:
        p, v = enu_to_ned(st.p), enu_to_ned(st.v)
        self.send(self.mod.MAVLink_local_position_ned_message(self.boot_ms(now), *map(float, p), *map(float, v)))

    def _odometry(self, now: float, st: Any) -> None:
        p, v = enu_to_ned(st.p), enu_to_ned(st.v)
        q = quat_enu_flu_to_ned_frd(euler_to_quat(*st.rpy))
        w = flu_to_frd(st.omega)
        nan = [float("nan")] + [0.0] * 20
        self.send(
            self.mod.MAVLink_odometry_message(
                self.boot_us(now),
                1,
                1,
                *map(float, p),
                [float(x) for x in q],
                *map(float, v),
                *map(float, w),
                nan,
                nan,
                0,
                0,
                100,
            )
        )

    def _imu(self, now: float) -> tuple[Any, Any, Any, float, Any]:
        """A new IMU sample: (state, specific force, gyro, altitude AMSL, mag), body FRD."""
        self.backend.sample_imu()
        st = self.backend.state()
        alt = HOME[2] + float(st.p[2])
        return st, st.f_frd, st.gyro_frd, alt, mag_frd(euler_to_matrix(*st.rpy))

    def _highres_imu(self, now: float, st: Any) -> None:
        _, f, g, alt, mag = self._imu(now)
        self.send(
            self.mod.MAVLink_highres_imu_message(
                self.boot_us(now),
                *map(float, f),
                *map(float, g),
                *map(float, mag),
                pressure_hpa(alt),
                0.0,
                alt,
                25.0,
                0x1FFF,
                0,
            )
        )

    def _scaled_imu(self, now: float, st: Any) -> None:
        _, f, g, _, mag = self._imu(now)
        mg = [int(round(x / 9.80665e-3)) for x in f]
        mr = [int(round(x * 1e3)) for x in g]
        mgauss = [int(round(x * 1e3)) for x in mag]
        self.send(self.mod.MAVLink_scaled_imu_message(self.boot_ms(now), *mg, *mr, *mgauss, 2500))

    #: stream name -> sender(self, now): made from the vehicle's status
    STREAMS: ClassVar[dict[str, Callable[[Any, float], None]]] = {
        "HEARTBEAT": _heartbeat,
        "EXTENDED_SYS_STATE": _extended_sys_state,
        "SYS_STATUS": _sys_status,
        "BATTERY_STATUS": _battery_status,
        "AUTOPILOT_VERSION": _autopilot_version,
        "HOME_POSITION": _home_position,
    }
    #: stream name -> sender(self, now, state): made from the state estimate (none before there is one)
    STATE_STREAMS: ClassVar[dict[str, Callable[[Any, float, Any], None]]] = {
        "GLOBAL_POSITION_INT": _global_position_int,
        "GPS_RAW_INT": _gps_raw_int,
        "ATTITUDE": _attitude,
        "ATTITUDE_QUATERNION": _attitude_quaternion,
        "LOCAL_POSITION_NED": _local_position_ned,
        "ODOMETRY": _odometry,
        "HIGHRES_IMU": _highres_imu,
        "SCALED_IMU": _scaled_imu,
    }

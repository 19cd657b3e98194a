"""The test vehicle's COMMAND_LONG / COMMAND_INT handlers: one method per MAV_CMD, found in
:attr:`Commands.COMMANDS` (command id -> handler). Each answers with a :class:`~.commander.Result`
that :meth:`Commands.on_command` sends back as the COMMAND_ACK."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

from ..hil import px4
from ..hil.frames import geodetic_to_ned, ned_to_enu
from .commander import RES_ACCEPTED, RES_DENIED, RES_TEMP_REJECTED, RES_UNSUPPORTED, Result
from .telemetry import DEFAULT_STREAMS, HOME, ONE_SHOT

CMD_RTL, CMD_LAND, CMD_TAKEOFF, CMD_SET_MODE, CMD_SET_HOME = 20, 21, 22, 176, 179
CMD_TERMINATE, CMD_REPOSITION, CMD_ARM = 185, 192, 400
CMD_SET_INTERVAL, CMD_REQUEST_MESSAGE, CMD_REQUEST_CAPABILITIES = 511, 512, 520
INT32_MAX = 2**31 - 1


def _geo_ok(lat: float | None, lon: float | None, alt: float | None = 0.0) -> bool:
    """A position a command may fly to: a real latitude / longitude, an altitude within +-100 km."""
    return lat is not None and lon is not None and abs(lat) <= 90.0 and abs(lon) <= 180.0 and alt is not None and abs(alt) < 1e5


def _num(x: float) -> float | None:
    """A command parameter, or None when it is unset (NaN) or not a number (inf)."""
    return float(x) if isinstance(x, int | float) and math.isfinite(x) else None


@dataclass(frozen=True)
class Cmd:
    """One command's parameters: param1..4 raw, the position (lat/lon deg, alt m) of either
    encoding (None when unset), and the vehicle's state when it arrived (None before any)."""

    p1: float
    p2: float
    p3: float
    p4: float
    lat: float | None
    lon: float | None
    alt: float | None
    st: Any

    @classmethod
    def of(cls, m: Any, st: Any) -> Cmd:
        if m.get_type() == "COMMAND_INT":  # lat/lon as 1e-7 deg integers (INT32_MAX: unset), z float
            lat, lon, alt = (None if m.x == INT32_MAX else m.x * 1e-7), (None if m.y == INT32_MAX else m.y * 1e-7), _num(m.z)
        else:
            lat, lon, alt = _num(m.param5), _num(m.param6), _num(m.param7)
        return cls(m.param1, m.param2, m.param3, m.param4, lat, lon, alt, st)


class Commands:
    """The command half of :class:`~.vehicle.TestVehicle` (a mixin: it uses the vehicle's
    commander, navigator, backend, streams and link)."""

    cmdr: Any
    nav: Any
    backend: Any
    params: Any
    streams: dict[str, float]
    next_t: dict[str, float]
    mod: Any

    def ack(self, m: Any, command: int, res: Result) -> None:
        """COMMAND_ACK to the sender; a refusal's reason (and a note on an accepted one) as a STATUSTEXT."""
        self.send(self.mod.MAVLink_command_ack_message(command, res.code, 0, 0, m.get_srcSystem(), m.get_srcComponent()))
        if res.reason:
            self.text(6 if res.code == RES_ACCEPTED else 4, res.reason, quiet=30.0 if res.quiet else 2.0)

    def on_command(self, m: Any, now: float) -> None:
        cmd = m.command
        self.ack(m, cmd, self.command(m, now))

    def command(self, m: Any, now: float) -> Result:
        """Run one COMMAND_LONG / COMMAND_INT. Parameters a PX4 command may leave unset are NaN
        (MAVLink: "reserved / unused"): read only through :func:`_num`, never rounded raw."""
        a = Cmd.of(m, self.backend.state())
        handler = self.COMMANDS.get(m.command)
        if handler is None:
            return Result(RES_UNSUPPORTED, f"command {m.command} not supported by the test vehicle", quiet=True)
        return handler(self, now, a)

    # ---- arming, modes, flight -----------------------------------------------------------------
    def _cmd_arm(self, now: float, a: Cmd) -> Result:
        arm = _num(a.p1)
        if arm not in (0.0, 1.0):
            return Result(RES_DENIED, f"Unsupported ARM_DISARM param: {a.p1:.3f}")
        forced = _num(a.p2) == px4.FORCE_DISARM_MAGIC
        return self.cmdr.arm(now, arm == 1.0, forced)

    def _cmd_set_mode(self, now: float, a: Cmd) -> Result:
        if _num(a.p1) is None or _num(a.p2) is None or (_num(a.p3) is None and int(_num(a.p2)) & 0xFF == 4):
            return Result(RES_DENIED, "DO_SET_MODE: base/main/sub mode not set")
        return self.cmdr.set_mode(now, px4.mode_from_command(a.p1, a.p2, _num(a.p3) or 0.0))

    def _cmd_takeoff(self, now: float, a: Cmd) -> Result:
        """MAV_CMD_NAV_TAKEOFF: param7 is AMSL; unset (NaN) or below home + MIS_TAKEOFF_ALT, the
        take-off goes to home + MIS_TAKEOFF_ALT (PX4 navigator, takeoff.cpp)."""
        alt_amsl = a.alt
        home_alt = HOME[2] + float(self.nav.home[2])
        mis = self.params["MIS_TAKEOFF_ALT"]
        note = ""
        if alt_amsl is not None and abs(alt_amsl) >= 1e5:
            return Result(RES_DENIED, "NAV_TAKEOFF: invalid altitude")
        if alt_amsl is None:
            rel = mis
        elif alt_amsl < home_alt + mis - 0.1:
            rel, note = mis, f"Using minimum takeoff altitude: {mis:.2f} m"
        else:
            rel = alt_amsl - home_alt
        res = self.cmdr.set_mode(now, "AUTO.TAKEOFF")
        if res.code == RES_ACCEPTED:
            self.nav.takeoff_alt = rel
            if self.cmdr.mode == "AUTO.TAKEOFF" and not self.cmdr.mode_changed:
                self.cmdr.mode_changed = True  # a new take-off while in take-off: new target
            res.reason = note
        return res

    def _cmd_land(self, now: float, a: Cmd) -> Result:
        if a.lat is not None or a.lon is not None:
            if not _geo_ok(a.lat, a.lon):
                return Result(RES_DENIED, "NAV_LAND: invalid latitude/longitude")
            self.nav.land_xy = ned_to_enu(geodetic_to_ned(a.lat, a.lon, HOME[2], HOME))[:2]
        return self.cmdr.set_mode(now, "AUTO.LAND")

    def _cmd_rtl(self, now: float, a: Cmd) -> Result:
        return self.cmdr.set_mode(now, "AUTO.RTL")

    def _cmd_reposition(self, now: float, a: Cmd) -> Result:
        c, st = self.cmdr, a.st
        if not c.armed or c.landed or st is None:
            return Result(RES_TEMP_REJECTED, "Reposition denied: not flying")
        if int(_num(a.p2) or 0) & 1 and c.mode != "AUTO.LOITER":
            r = c.set_mode(now, "AUTO.LOITER")
            if r.code != RES_ACCEPTED:
                return r
            self.nav.enter("AUTO.LOITER", st.p, st.rpy[2])
            c.mode_changed = False
        elif c.mode != "AUTO.LOITER":
            return Result(RES_TEMP_REJECTED, "Reposition denied: not in Hold")
        target = st.p.copy()
        lat, lon, alt = a.lat, a.lon, a.alt
        if (lat is not None or lon is not None) and not _geo_ok(lat, lon):
            return Result(RES_DENIED, "DO_REPOSITION: invalid latitude/longitude")
        if alt is not None and abs(alt) >= 1e5:
            return Result(RES_DENIED, "DO_REPOSITION: invalid altitude")
        if lat is not None and lon is not None:
            target[:2] = ned_to_enu(geodetic_to_ned(lat, lon, HOME[2], HOME))[:2]
        if alt is not None:
            target[2] = alt - HOME[2]
        self.nav.reposition(target)
        return Result(RES_ACCEPTED)

    def _cmd_set_home(self, now: float, a: Cmd) -> Result:
        if _num(a.p1) == 1.0 and a.st is not None:
            self.nav.home = a.st.p.copy()
        elif _geo_ok(a.lat, a.lon, a.alt):
            self.nav.home = ned_to_enu(geodetic_to_ned(a.lat, a.lon, a.alt, HOME))
        else:
            return Result(RES_DENIED, "DO_SET_HOME: no position given")
        self.send_stream("HOME_POSITION", now)
        return Result(RES_ACCEPTED)

    def _cmd_terminate(self, now: float, a: Cmd) -> Result:
        if (_num(a.p1) or 0.0) < 0.5:
            return Result(RES_DENIED, "DO_FLIGHTTERMINATION: param1 must be 1")
        self.cmdr.terminate()
        return Result(RES_ACCEPTED)

    # ---- messages ------------------------------------------------------------------------------
    def _msg_name(self, msg_id: float | None) -> str | None:
        if msg_id is None or not 0 <= msg_id < 1 << 24:
            return None
        cls = self.mod.mavlink_map.get(int(msg_id))
        return cls.msgname if cls is not None else None

    def _cmd_set_interval(self, now: float, a: Cmd) -> Result:
        name = self._msg_name(_num(a.p1))
        iv = _num(a.p2)
        if name is None or name not in self.streams:
            return Result(RES_UNSUPPORTED, f"SET_MESSAGE_INTERVAL: message {a.p1:g} not streamed")
        if iv is None or iv < -1:
            return Result(RES_DENIED, f"SET_MESSAGE_INTERVAL: interval {a.p2:g} us")
        self.streams[name] = DEFAULT_STREAMS[name] if iv == 0 else 0.0 if iv < 0 else min(1e6 / max(iv, 1.0), 500.0)
        self.next_t[name] = 0.0
        return Result(RES_ACCEPTED)

    def _cmd_request_message(self, now: float, a: Cmd) -> Result:
        name = self._msg_name(_num(a.p1))
        if name is None or (name not in self.streams and name not in ONE_SHOT):
            return Result(RES_UNSUPPORTED, f"REQUEST_MESSAGE: message {a.p1:g} not available", quiet=True)
        self.send_stream(name, now)
        return Result(RES_ACCEPTED)

    def _cmd_request_capabilities(self, now: float, a: Cmd) -> Result:
        if (_num(a.p1) or 0.0) < 1.0:
            return Result(RES_DENIED, "REQUEST_AUTOPILOT_CAPABILITIES: param1 must be 1")
        self.send_stream("AUTOPILOT_VERSION", now)
        return Result(RES_ACCEPTED)

    # ---- test hooks (not PX4) ------------------------------------------------------------------
    def _cmd_test_push(self, now: float, a: Cmd) -> Result:
        f = [_num(x) for x in (a.p1, a.p2, a.p3, a.p4)]
        if any(x is None for x in f) or not 0.0 <= f[3] <= 60.0 or max(abs(x) for x in f[:3]) > 1000.0:
            return Result(RES_DENIED, "test push: force (N) and duration (s) must be finite and sane")
        f_enu = ned_to_enu(f[:3])
        ok = self.backend.push(f_enu, f[3])
        self.log(event="push", force_enu=[round(float(x), 2) for x in f_enu], duration=f[3], applied=ok)
        return Result(RES_ACCEPTED if ok else RES_UNSUPPORTED)

    def _cmd_test_stats(self, now: float, a: Cmd) -> Result:
        for name, value in self.stats().items():
            v = max(-(2**31), min(2**31 - 1, int(value)))  # a counter past int32 saturates
            self.send(self.mod.MAVLink_named_value_int_message(self.boot_ms(now), name.encode()[:10], v))
        return Result(RES_ACCEPTED)

    #: MAV_CMD id -> handler(self, now, Cmd)
    COMMANDS: ClassVar[dict[int, Callable[[Any, float, Cmd], Result]]] = {
        CMD_ARM: _cmd_arm,
        CMD_SET_MODE: _cmd_set_mode,
        CMD_TAKEOFF: _cmd_takeoff,
        CMD_LAND: _cmd_land,
        CMD_RTL: _cmd_rtl,
        CMD_REPOSITION: _cmd_reposition,
        CMD_SET_HOME: _cmd_set_home,
        CMD_TERMINATE: _cmd_terminate,
        CMD_SET_INTERVAL: _cmd_set_interval,
        CMD_REQUEST_MESSAGE: _cmd_request_message,
        CMD_REQUEST_CAPABILITIES: _cmd_request_capabilities,
        px4.CMD_TEST_PUSH: _cmd_test_push,
        px4.CMD_TEST_STATS: _cmd_test_stats,
    }

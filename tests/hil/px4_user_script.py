"""What a PX4 user's MAVSDK-Python script does, step by step, with every result written down.

``python tests/hil/px4_user_script.py URL OUT.json [--grpc-port N]`` connects MAVSDK (its
bundled ``mavsdk_server``) to ``URL`` (``udpin://0.0.0.0:14540`` for a vehicle that sends to
14540, ``udpout://127.0.0.1:PORT`` for one that listens) and runs: wait for the vehicle, its
version, "wait until healthy", read parameters, set the take-off altitude, arm, AUTO.TAKEOFF,
Hold, offboard attitude (set point first, then start at once, as MAVSDK's examples do), Hold,
return to launch (lands and disarms), arm, take-off, land, then arm and kill on the ground.

Each step is one record ``{"step", "ok", "result", "value", "t"}`` (``result``: "Success" or
MAVSDK's error result / the exception) in ``OUT.json``; the script goes on after a failed
step, so one run gives the whole table. Exit 0 when every step passed, 1 otherwise.
"""

from __future__ import annotations

import argparse
import asyncio
import enum
import json
import math
import sys
import time
import warnings
from pathlib import Path
from typing import Any

warnings.filterwarnings("ignore", message=".*renamed to 'mavsdk-grpc'", category=FutureWarning)

from mavsdk import System  # noqa: E402
from mavsdk.offboard import Attitude  # noqa: E402
from mavsdk.telemetry import FlightMode, LandedState  # noqa: E402

TAKEOFF_ALT = 2.5  # m: PX4's MIS_TAKEOFF_ALT default
RTL_ALT = 4.0  # m, set with set_return_to_launch_altitude (PX4's default, 30 m, is far above a test)


class Script:
    def __init__(self, url: str, out: Path, grpc_port: int) -> None:
        self.url, self.out, self.grpc_port = url, out, grpc_port
        self.records: list[dict[str, Any]] = []
        self.t0 = time.monotonic()
        self.drone = System(port=grpc_port)

    def note(self, step: str, ok: bool, result: str, value: Any = None) -> None:
        rec = {"step": step, "ok": bool(ok), "result": result, "value": value, "t": round(time.monotonic() - self.t0, 2)}
        self.records.append(rec)
        print(json.dumps(rec), flush=True)
        self.out.write_text(json.dumps(self.records, indent=1))

    async def call(self, step: str, coro: Any, timeout: float = 10.0) -> Any:
        """Await one MAVSDK call; note Success and its value, or the error's result."""
        try:
            value = await asyncio.wait_for(coro, timeout)
        except TimeoutError:
            self.note(step, False, "timeout")
            return None
        except Exception as exc:  # noqa: BLE001 - every MAVSDK error is a result to write down
            res = getattr(getattr(exc, "_result", None), "result", None)
            self.note(step, False, str(res) if res is not None else f"{type(exc).__name__}: {exc}")
            return None
        self.note(step, True, "Success", _plain(value))
        return value if value is not None else True

    async def first(self, step: str, stream: Any, pred: Any = lambda _x: True, timeout: float = 10.0) -> Any:
        """The first item of a telemetry stream for which ``pred`` holds (or a timeout)."""

        async def scan() -> Any:
            async for x in stream:
                if pred(x):
                    return x
            return None

        return await self.call(step, scan(), timeout)

    async def altitude(self) -> float:
        pos = await asyncio.wait_for(_anext(self.drone.telemetry.position()), 5.0)
        return float(pos.relative_altitude_m)

    async def wait_altitude(self, step: str, lo: float, hi: float, timeout: float) -> Any:
        tel = self.drone.telemetry
        return await self.first(step, tel.position(), lambda p: lo <= p.relative_altitude_m <= hi, timeout)

    async def run(self) -> bool:
        d = self.drone
        await d.connect(system_address=self.url)
        tel = d.telemetry
        await self.first("connect", d.core.connection_state(), lambda s: s.is_connected, 20.0)
        await self.call("info.get_version", d.info.get_version())
        await self.first("telemetry.health_all_ok", tel.health_all_ok(), bool, 20.0)
        await self.first("telemetry.health", tel.health())
        await self.first("telemetry.home", tel.home())
        await self.first("telemetry.gps_info", tel.gps_info())
        await self.first("telemetry.battery", tel.battery(), lambda b: not math.isnan(b.voltage_v))
        await self.first("telemetry.position", tel.position())
        hover = await self.call("param.get_param_float MPC_THR_HOVER", d.param.get_param_float("MPC_THR_HOVER"))
        await self.call("param.get_param_float COM_OF_LOSS_T", d.param.get_param_float("COM_OF_LOSS_T"))
        await self.call("param.get_param_int COM_OBL_RC_ACT", d.param.get_param_int("COM_OBL_RC_ACT"))
        await self.call("action.set_takeoff_altitude", d.action.set_takeoff_altitude(TAKEOFF_ALT))
        await self.call("action.get_takeoff_altitude", d.action.get_takeoff_altitude())
        await self.call("action.set_return_to_launch_altitude", d.action.set_return_to_launch_altitude(RTL_ALT))

        # flight 1: take-off, hold, offboard attitude, hold, return to launch
        await self.call("action.arm", d.action.arm())
        await self.call("action.takeoff", d.action.takeoff())
        await self.wait_altitude("takeoff reaches MIS_TAKEOFF_ALT", TAKEOFF_ALT - 0.3, TAKEOFF_ALT + 0.5, 20.0)
        await self.first("flight_mode HOLD after take-off", tel.flight_mode(), lambda m: m == FlightMode.HOLD, 10.0)
        await asyncio.sleep(2.0)
        await self.call("hold keeps altitude", self._in_band(TAKEOFF_ALT - 0.3, TAKEOFF_ALT + 0.3))
        thrust = float(hover) if hover else 0.5
        att = await asyncio.wait_for(_anext(tel.attitude_euler()), 5.0)
        yaw = float(att.yaw_deg)
        await self.call("offboard.set_attitude", d.offboard.set_attitude(Attitude(0.0, 0.0, yaw, thrust)))
        await self.call("offboard.start", d.offboard.start())
        await self.first("flight_mode OFFBOARD", tel.flight_mode(), lambda m: m == FlightMode.OFFBOARD, 5.0)
        for roll, pitch, secs in ((0.0, 0.0, 1.5), (0.0, -5.0, 1.5), (0.0, 0.0, 1.0)):  # hover, nose down (forward), level
            await d.offboard.set_attitude(Attitude(roll, pitch, yaw, thrust))
            await asyncio.sleep(secs)
        await self.call("offboard attitude flight stays airborne", self._in_band(0.8, 6.0))
        await self.call("offboard.stop", d.offboard.stop())
        await self.first("flight_mode HOLD after offboard", tel.flight_mode(), lambda m: m == FlightMode.HOLD, 5.0)
        await self.call("action.return_to_launch", d.action.return_to_launch())
        await self.first("flight_mode RETURN_TO_LAUNCH", tel.flight_mode(), lambda m: m == FlightMode.RETURN_TO_LAUNCH, 5.0)
        await self.first("RTL lands and disarms", tel.armed(), lambda a: not a, 60.0)
        await self.call("RTL landed near home", self._near_home(1.0))

        # flight 2: take-off, land
        await self.call("action.arm (2)", d.action.arm())
        await self.call("action.set_takeoff_altitude (2)", d.action.set_takeoff_altitude(1.5))
        await self.call("action.takeoff (2)", d.action.takeoff())
        await self.wait_altitude("takeoff (2) reaches 1.5 m", 1.2, 2.0, 20.0)
        await self.call("action.land", d.action.land())
        await self.first("landed_state ON_GROUND", tel.landed_state(), lambda s: s == LandedState.ON_GROUND, 30.0)
        await self.first("land disarms", tel.armed(), lambda a: not a, 10.0)

        # kill: armed on the ground, forced disarm
        await self.call("action.arm (3)", d.action.arm())
        await self.first("armed", tel.armed(), bool, 5.0)
        await self.call("action.kill", d.action.kill())
        await self.first("kill disarms", tel.armed(), lambda a: not a, 5.0)
        texts = await self._texts(0.5)
        self.note("statustext after the flights", True, "Success", texts)
        return all(r["ok"] for r in self.records)

    async def _in_band(self, lo: float, hi: float) -> float:
        z = await self.altitude()
        if not lo <= z <= hi:
            raise ValueError(f"relative altitude {z:.2f} m outside [{lo}, {hi}] m")
        return z

    async def _near_home(self, radius: float) -> float:
        home = await asyncio.wait_for(_anext(self.drone.telemetry.home()), 5.0)
        pos = await asyncio.wait_for(_anext(self.drone.telemetry.position()), 5.0)
        n = (pos.latitude_deg - home.latitude_deg) * 111_320.0
        e = (pos.longitude_deg - home.longitude_deg) * 111_320.0 * math.cos(math.radians(home.latitude_deg))
        dist = math.hypot(n, e)
        if dist > radius:
            raise ValueError(f"landed {dist:.2f} m from home")
        return dist

    async def _texts(self, secs: float) -> list[str]:
        out: list[str] = []

        async def collect() -> None:
            async for t in self.drone.telemetry.status_text():
                out.append(f"{t.type}: {t.text}")

        try:
            await asyncio.wait_for(collect(), secs)
        except TimeoutError:
            pass
        return out


async def _anext(it: Any) -> Any:
    async for x in it:
        return x
    return None


def _plain(v: Any) -> Any:
    if isinstance(v, enum.Enum):
        return v.name
    if v is None or isinstance(v, bool | int | float | str):
        return v
    if isinstance(v, list | tuple):
        return [_plain(x) for x in v]
    d = getattr(v, "__dict__", None)
    return {k: _plain(x) for k, x in d.items()} if d else str(v)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("url")
    p.add_argument("out")
    p.add_argument("--grpc-port", type=int, default=50051)
    a = p.parse_args(argv)
    s = Script(a.url, Path(a.out), a.grpc_port)
    try:
        ok = asyncio.run(asyncio.wait_for(s.run(), 240.0))
    except TimeoutError:
        s.note("script", False, "timeout")
        ok = False
    finally:
        s.drone._stop_mavsdk_server()  # noqa: SLF001 - MAVSDK has no public way to stop its server
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

"""/api/flight: arm, take off, hover, land, kill, per-axis set points, yaw, controller preset."""

from __future__ import annotations

from typing import Any, Literal

from fastapi import APIRouter
from pydantic import Field

from ...core import PRESETS
from ...live.session import Session
from ..deps import SessionDep, StrictBody, run_on_loop
from ..kill_switch import kill_now
from ..schemas import KillAnswer, PilotAnswer, PresetAnswer, returns

router = APIRouter(prefix="/api/flight", tags=["flight"])


class ArmRequest(StrictBody):
    confirm: bool = Field(False, description="required (true) to arm a vehicle on a MAVLink link")


class TakeoffRequest(StrictBody):
    z: float = Field(0.5, ge=0.05, le=3.0, allow_inf_nan=False, description="hover height (m above take-off)")


class AxisRequest(StrictBody):
    axis: Literal["x", "y", "z"]
    mode: Literal["position", "velocity"]
    value: float = Field(allow_inf_nan=False, description="m (position) or m/s (velocity), world ENU")


class YawRequest(StrictBody):
    yaw: float = Field(allow_inf_nan=False, description="heading set point (rad, ENU)")


class PresetRequest(StrictBody):
    preset: Literal[tuple(PRESETS)]  # type: ignore[valid-type]


def _pilot(session: Session, fn) -> dict[str, Any]:  # noqa: ANN001
    def call(s: Session) -> None:
        if not s.manual:
            raise ValueError("a scenario file is flying: reset to a manual flight first")
        fn(s.pilot)

    run_on_loop(session, call)
    return {
        "flight": session.pilot.state,
        "setpoint": {
            "modes": [m.value for m in session.pilot.modes],
            "p": session.pilot.p,
            "v": session.pilot.v,
            "yaw": session.pilot.yaw,
        },
    }


@router.post("/arm", **returns(PilotAnswer), summary="Arm (on a MAVLink link: needs confirm=true and dry run off)")
def arm(session: SessionDep, req: ArmRequest | None = None) -> dict[str, Any]:
    confirm = bool(req and req.confirm)
    return _pilot(session, lambda p: session.arm(confirm=confirm))


@router.post("/disarm", **returns(PilotAnswer), summary="Motors off (on the ground)")
def disarm(session: SessionDep) -> dict[str, Any]:
    return _pilot(session, lambda p: session.disarm())


@router.post("/kill", **returns(KillAnswer), summary="Motors off at once, in the air too, on any plant: always available")
async def kill(session: SessionDep) -> dict[str, Any]:
    """Never waits for the control loop: answers (and stops the motors) with the loop busy,
    stuck or restarting. Async on purpose: it runs on the server's event loop at once, with no
    hand-over to a worker thread (the kill path only takes its own short locks)."""
    return kill_now(session, "KILL from the API")


@router.post("/takeoff", **returns(PilotAnswer))
def takeoff(req: TakeoffRequest, session: SessionDep) -> dict[str, Any]:
    return _pilot(session, lambda p: (session.refuse_if_crashed(), p.arm(), p.takeoff(req.z)))


@router.post("/hover", **returns(PilotAnswer))
def hover(session: SessionDep) -> dict[str, Any]:
    return _pilot(session, lambda p: p.hover())


@router.post("/land", **returns(PilotAnswer))
def land(session: SessionDep) -> dict[str, Any]:
    return _pilot(session, lambda p: p.land())


@router.put("/setpoint", **returns(PilotAnswer), summary="One axis: position (m) or velocity (m/s) mode and set point")
def setpoint(req: AxisRequest, session: SessionDep) -> dict[str, Any]:
    return _pilot(session, lambda p: p.set_axis(req.axis, req.mode, req.value))


@router.put("/yaw", **returns(PilotAnswer))
def yaw(req: YawRequest, session: SessionDep) -> dict[str, Any]:
    return _pilot(session, lambda p: p.set_yaw(req.yaw))


@router.put("/preset", **returns(PresetAnswer), summary="Switch controller preset in flight (bumpless)")
def preset(req: PresetRequest, session: SessionDep) -> dict[str, Any]:
    run_on_loop(session, lambda s: s.book.set_preset(req.preset))
    return {"preset": session.preset}

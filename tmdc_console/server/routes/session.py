"""/api/session: state, pause/resume/single-step, speed, reset; vehicles and scenarios on offer."""

from __future__ import annotations

import shlex
from typing import Annotated, Any, Literal

from fastapi import APIRouter
from pydantic import Field

from ...live.replay import write_replay
from ...live.session import SPEEDS
from ...loop.runner import check_scenario
from ...scenarios import ScenarioError, load_scenario
from ...scenarios.model import SCENARIO_DIR
from ...vehicle import VEHICLE_DIR
from ..deps import NotBool, SessionDep, StrictBody, run_on_loop, unprocessable
from ..schemas import Reproduction, SessionState, Status, returns

router = APIRouter(prefix="/api", tags=["session"])


class SpeedRequest(StrictBody):
    speed: Annotated[Literal[SPEEDS], NotBool] = Field(description="wall-clock pacing factor")  # type: ignore[valid-type]


class StepRequest(StrictBody):
    seconds: float = Field(0.1, gt=0, le=10, description="plant time to advance while paused (s)")


class ResetRequest(StrictBody):
    scenario: str | None = Field(None, description="a scenario name to run, or none for a manual flight")
    seed: int = Field(0, ge=0, le=2**31 - 1)


class VehicleRequest(StrictBody):
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$")


@router.get(
    "/session", **returns(SessionState), summary="Session state: time, speed, flight state, preset, vehicle, crash, pacing"
)
async def get_state(session: SessionDep) -> dict[str, Any]:  # a snapshot read: no worker thread needed
    return session.status.model_dump(exclude_unset=True) | {"last_gain_change": session.book.last_gain_change}


@router.post("/session/pause", **returns(Status))
def pause(session: SessionDep) -> Status:
    run_on_loop(session, lambda s: s.pause(True))
    return session.status.model_copy(update={"paused": True})


@router.post("/session/resume", **returns(Status))
def resume(session: SessionDep) -> Status:
    run_on_loop(session, lambda s: s.pause(False))
    return session.status.model_copy(update={"paused": False})


@router.post("/session/step", **returns(Status), summary="Advance a little while paused")
def single_step(req: StepRequest, session: SessionDep) -> Status:
    run_on_loop(session, lambda s: s.single_step(req.seconds))
    return session.status


@router.put("/session/speed", **returns(Status))
def set_speed(req: SpeedRequest, session: SessionDep) -> Status:
    run_on_loop(session, lambda s: s.set_speed(float(req.speed)))
    return session.status.model_copy(update={"speed": req.speed})


@router.post("/session/reset", **returns(Status), summary="A new flight: manual, or a scenario file")
def reset(req: ResetRequest, session: SessionDep) -> Status:
    if req.scenario is not None and req.scenario not in scenarios():
        raise unprocessable(["body", "scenario"], f"no scenario named {req.scenario!r}; shipped: {', '.join(scenarios())}")
    if req.scenario is not None and session.run.caps.scenarios:
        try:  # refused here, before the flight starts, not by the loop mid-flight
            check_scenario(load_scenario(req.scenario), session.vehicle, session.gains)
        except ScenarioError as exc:
            raise unprocessable(["body", "scenario"], str(exc)) from None
    run_on_loop(session, lambda s: s.reset(scenario=req.scenario, seed=req.seed))
    return session.status


@router.put("/session/vehicle", **returns(Status), summary="Fly another vehicle file (starts a new flight)")
def set_vehicle(req: VehicleRequest, session: SessionDep) -> Status:
    if req.name not in vehicles():
        raise unprocessable(["body", "name"], f"no vehicle named {req.name!r}; shipped: {', '.join(vehicles())}")
    run_on_loop(session, lambda s: s.set_vehicle(req.name))
    return session.status


@router.get("/vehicles")
def vehicles() -> list[str]:
    return sorted(p.stem for p in VEHICLE_DIR.glob("*.yaml"))


@router.get("/scenarios")
def scenarios() -> list[str]:
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


@router.post(
    "/session/reproduce",
    **returns(Reproduction),
    summary="Write this simulated flight as a replay file: `tmdc-console replay FILE` flies it again headless, tick for tick",
)
def reproduce(session: SessionDep) -> dict[str, Any]:
    path = run_on_loop(session, write_replay)  # a link's flight: 409
    st = session.status
    return {
        "path": str(path),
        "command": f"tmdc-console replay {shlex.quote(str(path))}",
        "seed": st.seed,
        "t": st.t,
    }

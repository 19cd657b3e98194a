"""/api/scenario: inject events (validated exactly as in scenario files); tuning steps."""

from __future__ import annotations

import json
from typing import Any, Literal

from fastapi import APIRouter
from pydantic import Field, ValidationError

from ...core import GainError
from ...loop.runner import scaled_rates
from ...scenarios.model import EVENTS
from ..deps import SessionDep, StrictBody, run_on_loop, unprocessable
from ..schemas import InjectedEvent, LiveMetrics, StepResult, TimelineEvent, returns

router = APIRouter(prefix="/api", tags=["scenario"])


class EventRequest(StrictBody):
    kind: Literal[tuple(EVENTS)]  # type: ignore[valid-type]
    params: dict[str, Any] = Field(default_factory=dict, description="the event's parameters, as in a scenario file")


class TuningStep(StrictBody):
    axis: Literal["x", "y", "z", "yaw"]
    size: float = Field(allow_inf_nan=False, ge=-1.6, le=1.6, description="m, or rad for yaw")


@router.post(
    "/scenario/events",
    **returns(InjectedEvent),
    summary="Apply a grasp, release, push, fan, gusts, battery, rates or sensor event now",
)
def inject(req: EventRequest, session: SessionDep) -> dict[str, Any]:
    try:
        # strict, as JSON: true/false or "1" are not numbers (a scenario file's YAML is read laxly)
        params = EVENTS[req.kind].model_validate_json(json.dumps(req.params), strict=True)
        if req.kind == "rates" and session.run.caps.scenarios:  # a plant without scenarios refuses rates itself
            scaled_rates(session.gains, params.scale)
    except GainError as exc:
        raise unprocessable(["body", "params", "scale"], f"rates: {exc}") from None
    except ValidationError as exc:
        err = exc.errors()[0]
        raise unprocessable(["body", "params", *[str(x) for x in err["loc"]]], f"{req.kind}: {err['msg']}") from None
    except TypeError as exc:
        raise unprocessable(["body", "params"], f"{req.kind}: {exc}") from None
    ev = run_on_loop(session, lambda s: s.inject(req.kind, req.params))
    return {"kind": ev.kind, "t": session.run.time, "params": ev.params.model_dump()}


@router.get(
    "/scenario/events",
    **returns(list[TimelineEvent]),
    summary="This flight's events -- disturbances and tuning actions -- with each one's response",
    description="Each event: kind, t (sim clock, s), t_flight (s since arming), params, label, and its response "
    "(peak_z, peak_xy in m; recovery_z_s, recovery_xy_s in s after the event) measured until its window closes "
    "(closed_by: recovered, the next event, the flight's end, or 20 s), then frozen.",
)
def events(session: SessionDep) -> list[dict[str, Any]]:
    return session.timeline.as_list()


@router.get(
    "/metrics",
    **returns(LiveMetrics),
    summary="Live metrics: recent RMSE, this flight's events with their response, tuning steps",
)
def metrics(session: SessionDep) -> dict[str, Any]:
    return session.live_metrics()


@router.post("/tuning/step", **returns(StepResult), summary="A set-point step whose response is measured after 6 s")
def tuning_step(req: TuningStep, session: SessionDep) -> dict[str, Any]:
    res = run_on_loop(session, lambda s: s.tuning_step(req.axis, req.size))
    return res.__dict__

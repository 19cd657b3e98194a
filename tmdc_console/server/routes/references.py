"""/api/references: A/B references -- keep the live flight under a name (saved, so it outlives a
restart), choose which one is A, line A up with the live flight B, compare their metrics."""

from __future__ import annotations

from typing import Any, Literal

from fastapi import APIRouter, HTTPException
from pydantic import Field

from ...live.session import ALIGNS
from ..deps import SessionDep, StrictBody, run_on_loop
from ..schemas import AbMetrics, References, returns

router = APIRouter(prefix="/api/references", tags=["A/B references"])

NamePattern = r"^[A-Za-z0-9][A-Za-z0-9 _.-]{0,63}$"


class KeepRequest(StrictBody):
    name: str = Field(pattern=NamePattern, description="a name for the kept flight (an existing one is replaced)")


class ActiveRequest(StrictBody):
    name: str | None = Field(None, pattern=NamePattern, description="the reference to show as A; null for none")


class AlignRequest(StrictBody):
    align: Literal[ALIGNS] = Field("flight time", description="'flight time' (both since arming) or 'last event'")  # type: ignore[valid-type]
    offset: float = Field(0.0, ge=-3600, le=3600, allow_inf_nan=False, description="s added to A's time")


def _state(session) -> dict[str, Any]:  # noqa: ANN001
    ref = session.compare.reference
    return {
        "active": None if ref is None else {"name": ref.name, "kind": ref.kind, "label": ref.label, "meta": ref.meta},
        "align": session.compare.reference_align,
        "offset": session.compare.reference_offset,
        "kept": session.compare.references.summaries(),
    }


@router.get("", **returns(References), summary="Kept references (newest first) and the one shown as A")
def list_references(session: SessionDep) -> dict[str, Any]:
    return _state(session)


@router.post("", **returns(References), summary="Keep the live flight as a named reference and show it as A")
def keep(req: KeepRequest, session: SessionDep) -> dict[str, Any]:
    try:  # here, not on the loop: writing the file must not delay a tick
        session.keep_reference(req.name)
    except ValueError as exc:
        raise HTTPException(status_code=409, detail=str(exc)) from None
    return _state(session)


@router.put("/active", **returns(References), summary="Show a kept reference as A (or none)")
def set_active(req: ActiveRequest, session: SessionDep) -> dict[str, Any]:
    run_on_loop(session, lambda s: s.compare.select(req.name))
    return _state(session)


@router.put(
    "/align", **returns(References), summary="Line A up with B: by flight time, or A's newest disturbance on B's; plus an offset"
)
def set_align(req: AlignRequest, session: SessionDep) -> dict[str, Any]:
    run_on_loop(session, lambda s: s.compare.set_align(req.align, req.offset))
    return _state(session)


@router.delete("/{name}", **returns(References), summary="Forget a kept reference")
def delete(name: str, session: SessionDep) -> dict[str, Any]:
    run_on_loop(session, lambda s: s.compare.delete(name))
    return _state(session)


@router.get("/ab", **returns(AbMetrics), summary="A and B side by side: what each is, RMSE, the newest disturbance of each kind")
def ab(session: SessionDep) -> dict[str, Any]:
    return session.ab_metrics()

"""/api/gains: read, change (validated against the declarations), reset, undo, profiles."""

from __future__ import annotations

import time
from typing import Any

from fastapi import APIRouter, HTTPException, Path
from pydantic import BaseModel, Field, create_model, model_validator

from ...core import GainError, Gains, block_names, spec, specs
from ...core.gains import _BLOCKS
from ...live.session import Session
from ...loop.runner import scaled_rates
from ...profiles import PROFILE_NAME
from ..deps import SessionDep, StrictBody, run_on_loop, unprocessable
from ..schemas import GainsApplied, GainSpec, GainsView, ProfileLoaded, ProfilePreview, ProfileSaved, returns

router = APIRouter(prefix="/api/gains", tags=["gains"])


def _optional_block(block: str) -> type[BaseModel]:
    """The block's model with every field optional, same ranges: a partial update."""
    cls = _BLOCKS[block]
    fields: dict[str, Any] = {}
    for name in cls.model_fields:
        if name == "title":
            continue
        s = spec(f"{block}.{name}")
        if s.kind == "switch":
            fields[name] = (bool | None, Field(None, description=s.description))
        else:
            fields[name] = (
                float | None,
                Field(None, ge=s.min, le=s.max, allow_inf_nan=False, description=f"{s.description} [{s.unit}]"),
            )
    return create_model(f"{cls.__name__}Patch", __config__=StrictBody.model_config, **fields)


class _DottedOrNested(StrictBody):
    """Accepts ``{"tmaf": {"alpha_z": 0.7}}``, ``{"tmaf.alpha_z": 0.7}`` or both mixed, as the
    Python API does: dotted keys are folded into their block before validation."""

    @model_validator(mode="before")
    @classmethod
    def _fold_dotted_keys(cls, data: Any) -> Any:
        if not isinstance(data, dict) or not any(isinstance(k, str) and "." in k for k in data):
            return data
        out: dict[str, Any] = {k: (dict(v) if isinstance(v, dict) else v) for k, v in data.items() if "." not in k}
        for key, value in data.items():
            if "." not in key:
                continue
            block, _, name = key.partition(".")
            fields = out.setdefault(block, {})
            if not isinstance(fields, dict):
                raise ValueError(f"{key!r} and {block!r} both given: use one form for a block")
            if name in fields and fields[name] != value:
                raise ValueError(f"{key!r} given twice with different values ({fields[name]!r} and {value!r})")
            fields[name] = value
        return out


#: A partial update of any blocks, generated from the gain declarations (ranges in the schema);
#: dotted keys (``"tmaf.alpha_z"``) are accepted beside the nested blocks.
GainsPatch: type[BaseModel] = create_model(
    "GainsPatch", __base__=_DottedOrNested, **{b: (_optional_block(b) | None, None) for b in block_names()}
)


class GainValue(StrictBody):
    value: float | bool


class ProfileRequest(StrictBody):
    name: str = Field(pattern=f"^{PROFILE_NAME.pattern}$", description="a letter, then letters, digits, _ or -")


def gains_view(g: Gains) -> dict[str, Any]:
    return {"values": g.nested(), "changed": {k: {"default": a, "value": b} for k, (a, b) in g.diff().items()}}


@router.get("", **returns(GainsView), summary="The gains in force, and what differs from the paper's")
def get_gains(session: SessionDep) -> dict[str, Any]:
    return gains_view(session.gains)


@router.get("/schema", **returns(list[GainSpec]), summary="Every declared gain: range, step, unit, description, default")
def gains_schema() -> list[dict[str, Any]]:
    return [s.__dict__ | {"key": s.key} for s in specs()]


@router.patch(
    "",
    **returns(GainsApplied),
    summary="Change any gains (nested blocks or dotted keys); applied on the next tick, bumplessly",
    description='Nested `{"tmaf": {"alpha_z": 0.7}}` and dotted `{"tmaf.alpha_z": 0.7}` (as in the Python API) '
    "are the same request and can be mixed. One undo step.",
)
def patch_gains(patch: GainsPatch, session: SessionDep) -> dict[str, Any]:  # type: ignore[valid-type]
    flat = {f"{b}.{f}": v for b, fields in patch.model_dump(exclude_none=True).items() for f, v in fields.items()}
    return _apply(session, flat)


@router.put("/{key}", **returns(GainsApplied), summary="Change one gain by its dotted key, e.g. tmaf.alpha_z")
def put_gain(session: SessionDep, body: GainValue, key: str = Path(examples=["tmaf.alpha_z"])) -> dict[str, Any]:
    return _apply(session, {key: body.value})


def _apply(session: Session, flat: dict[str, Any]) -> dict[str, Any]:
    asked = time.time()
    try:
        new = session.gains.with_updates(flat)
        scaled_rates(new, session.run.rate_scale)  # a rates event in force scales them
    except GainError as exc:
        raise unprocessable(["body", *(exc.key or "").split(".")], str(exc)) from None
    changed = run_on_loop(session, lambda s: s.book.set_gains(new, note="api", requested_wall=asked))
    return gains_view(session.gains) | {"applied": {k: v[1] for k, v in changed.items()}}


@router.post("/reset", **returns(GainsView), summary="Back to the paper's table (all, or the keys given)")
def reset_gains(session: SessionDep, keys: list[str] | None = None) -> dict[str, Any]:
    if keys:
        try:
            defaults = {k: spec(k).default for k in keys}
        except GainError as exc:
            raise unprocessable(["body"], str(exc)) from None
        new = session.gains.with_updates(defaults)
    else:
        new = Gains()
    run_on_loop(session, lambda s: s.book.set_gains(new, note="reset"))
    return gains_view(session.gains)


@router.post("/undo", **returns(GainsView), summary="Undo the last gain change")
def undo_gains(session: SessionDep) -> dict[str, Any]:
    def undo(s: Session) -> None:
        if not s.book.undo():
            raise ValueError("nothing to undo")

    run_on_loop(session, undo)
    return gains_view(session.gains)


@router.get("/profiles", summary="Saved gain profiles")
def list_profiles(session: SessionDep) -> list[str]:
    return session.book.profiles()


@router.post("/profiles/save", **returns(ProfileSaved), summary="Save the gains in force as a named YAML profile")
def save_profile(req: ProfileRequest, session: SessionDep) -> dict[str, str]:
    path = run_on_loop(session, lambda s: s.save_profile(req.name))
    return {"saved": str(path)}


@router.get(
    "/profiles/{name}/diff",
    **returns(ProfilePreview),
    summary="What loading a profile would change: its gains that differ from those in force, its preset",
)
def profile_diff(name: str, session: SessionDep) -> dict[str, Any]:
    try:
        return session.book.profile_preview(session.book.profile_path(name), name)
    except ValueError as exc:
        raise HTTPException(status_code=404, detail=str(exc)) from None


@router.post("/profiles/load", **returns(ProfileLoaded), summary="Load a named profile and its preset (bumpless; one undo step)")
def load_profile(req: ProfileRequest, session: SessionDep) -> dict[str, Any]:
    preview = (
        session.book.profile_preview(session.book.profile_path(req.name), req.name)
        if req.name in session.book.profiles()
        else None
    )
    run_on_loop(session, lambda s: s.book.load_profile(req.name))
    return gains_view(session.gains) | {"loaded": preview, "preset": session.preset}

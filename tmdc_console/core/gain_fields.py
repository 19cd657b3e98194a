"""How a gain is declared: the field helpers and the frozen block every gain block derives from
(:mod:`.gains` declares the controller's blocks; :mod:`.px4_gains` PX4-HTE's)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

FieldKind = Literal["gain", "switch"]


def gain(default: float, lo: float, hi: float, step: float, unit: str, description: str, label: str = "") -> Any:
    """Declare one numeric gain: a slider from ``lo`` to ``hi`` in ``step`` increments.

    ``label``: what a slider calls it, when not its field name (the PX4 block shows PX4's
    parameter names)."""
    extra: dict[str, Any] = {"step": step, "unit": unit, "kind": "gain"}
    if label:
        extra["label"] = label
    return Field(default, ge=lo, le=hi, allow_inf_nan=False, description=description, json_schema_extra=extra)


def switch(default: bool, description: str) -> Any:
    """Declare one on/off option (a checkbox, not a slider)."""
    return Field(default, description=description, json_schema_extra={"kind": "switch", "unit": ""})


class _Block(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", validate_default=True)

    #: Human label of the block, shown as the slider group title.
    title: str = Field("", exclude=True, repr=False)

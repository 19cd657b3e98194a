"""The gains: in force, declared, changed, saved and loaded as profiles."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field

from .common import Body, Number

#: a gain's value: a number, or true/false for a switch
GainNumber = Number | bool


class GainDiff(Body):
    default: GainNumber = Field(description="the paper's value")
    value: GainNumber = Field(description="the value in force")


class GainsView(Body):
    """The gains in force, by block, and what differs from the paper's table. Units per gain:
    GET /api/gains/schema."""

    values: dict[str, dict[str, GainNumber]] = Field(
        description='every gain by block and name, e.g. {"tmaf": {"alpha_z": 0.6, ...}, ...}'
    )
    changed: dict[str, GainDiff] = Field(description='the gains off the paper\'s table, by dotted key ("tmaf.alpha_z")')


class GainsApplied(GainsView):
    """PATCH and PUT: the gains after the change, and what the change set."""

    applied: dict[str, GainNumber] = Field(description="the gains this request changed, by dotted key, and their new values")


class GainSpec(Body):
    """One declared gain: what a slider, a profile file and this API need."""

    block: str = Field(description="the block, e.g. tmaf")
    name: str = Field(description="the field in its block, e.g. alpha_z")
    kind: Literal["gain", "switch"] = Field(description="gain (a number) or switch (true/false)")
    default: GainNumber = Field(description="the paper's value")
    min: Number | None = Field(description="lowest value allowed (in the gain's unit); null for a switch")
    max: Number | None = Field(description="highest value allowed (in the gain's unit); null for a switch")
    step: Number | None = Field(description="a slider's step (in the gain's unit); null for a switch")
    unit: str = Field(description='the unit, e.g. "1/s", "%/(m/s^2)/tick"; "" for a switch')
    description: str = Field(description="what the gain does")
    block_title: str = Field(description="the block's title as the UI shows it")
    label: str = Field(description="what the UI calls the gain: its name, or PX4's parameter name in the px4 block")
    key: str = Field(description="the dotted key, e.g. tmaf.alpha_z")


class ProfileSaved(Body):
    saved: str = Field(description="the profile file written (server path)")


class ProfilePreview(Body):
    """What loading a profile would change, before it is loaded. Pairs are [in force, profile]
    for ``changes`` and [paper, profile] for ``from_paper``."""

    name: str = Field(description="the profile's name")
    path: str = Field(description="its file (server path)")
    preset: str | None = Field(description="the controller preset the profile names; null when it names none (or an unknown one)")
    preset_in_force: str = Field(description="the preset in force now")
    changes: dict[str, list[GainNumber]] = Field(
        description="dotted key -> [in force, profile] for each gain loading would change"
    )
    identical_to_paper: bool = Field(description="the profile is the paper's table itself")
    from_paper: dict[str, list[GainNumber]] = Field(description="dotted key -> [paper, profile] for each gain off the paper's")
    note: str = Field(description="the profile's note")
    meta: dict[str, Any] = Field(description="the file's metadata (name, preset, vehicle, saved: an ISO time, ...)")


class ProfileLoaded(GainsView):
    """The gains after loading a profile, what the preview said, and the preset."""

    loaded: ProfilePreview | None = Field(description="the profile's preview before it was loaded; null for a file not listed")
    preset: str = Field(description="the controller preset now in force")


class TunedLoaded(Body):
    """POST /api/sweeps/autotune/{name}/load: the preset, then the gains in force."""

    preset: str = Field(description="the controller preset now in force")
    values: dict[str, dict[str, GainNumber]] = Field(description="every gain by block and name")
    changed: dict[str, GainDiff] = Field(description="the gains off the paper's table, by dotted key")

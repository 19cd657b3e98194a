"""What a console flight was told, in order: the pilot's commands, gain and preset changes,
injected events and KILLs, each at the sim time it was applied (between two controller ticks).
A simulated flight is deterministic given its seed and this script, so replaying it headless
(:mod:`.replay`) flies the same flight, tick for tick."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

#: what an entry does: a pilot command (its method name), or one of these
RUN_ACTIONS = ("gains", "preset", "event", "kill")
PILOT_ACTIONS = ("arm", "disarm", "takeoff", "hover", "land", "set_axis", "set_yaw")


@dataclass(frozen=True)
class ScriptEntry:
    """One command: at sim time ``t`` (s), ``what`` (a pilot command or a run action) with its
    arguments (``gains``: the gains off the paper's table, key -> value; ``preset``: name;
    ``event``: kind and params; pilot commands: their keyword arguments)."""

    t: float
    what: str
    args: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


Script = list[ScriptEntry]

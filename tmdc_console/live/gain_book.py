"""The gains and preset in force, their undo stack, gestures (a slider's drag as one change), and
the gain profiles -- the part of the live session a tuner edits. Loop thread, except where a
method says otherwise."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

from ..core import PRESETS, Gains
from ..loop.runs import Run
from ..profiles import PROFILE_NAME, SHIPPED_PROFILES, ProfileError, check_profile_name, load_profile, save_profile
from .timeline import Timeline, TimelineEvent

#: s between two updates of one slider within which they are one gesture (viser's slider sends
#: no release: a drag is a run of updates, as QGC and Betaflight take an edit as one change)
BURST_GAP_S = 0.4
UNDO_KEPT = 100

#: ``add_event(kind, params, label)``: an event on the flight's timeline
AddEvent = Callable[[str, dict[str, Any], str], None]


@dataclass
class _Burst:
    """A gesture's changes so far: its name, the gains before it, its one event, its last change."""

    name: str
    before: Gains
    event: TimelineEvent
    last_wall: float  # time.time() of its newest change (s)


@dataclass
class _UndoStep:
    """The gains before a change, the preset when the change switched it (else None), and the
    profile they came from."""

    gains: Gains
    preset: str | None
    profile: Profile | None = None


@dataclass(frozen=True)
class Profile:
    """A profile as loaded: its name and the gains it set."""

    name: str
    gains: Gains


def gains_label(in_force: dict[str, Any]) -> str:
    """What flew, in a few words: ``profile heavy``, ``profile heavy, 2 gains edited``, ``paper
    gains`` or ``3 gains off the paper's (alpha_z 1.4, ...)`` -- from :meth:`GainBook.in_force`."""
    off = in_force.get("off_paper") or {}
    if in_force.get("profile"):
        edited = in_force.get("edited") or 0
        return f"profile {in_force['profile']}" + (f", {edited} gain{'s' if edited != 1 else ''} edited" if edited else "")
    if not off:
        return "paper gains"
    shown = ", ".join(
        f"{k.split('.', 1)[-1]} {v:g}" if not isinstance(v, bool) else f"{k.split('.', 1)[-1]} {v}"
        for k, v in list(off.items())[:3]
    )
    more = f" +{len(off) - 3}" if len(off) > 3 else ""
    return f"{len(off)} gain{'s' if len(off) != 1 else ''} off the paper's ({shown}{more})"


class GainBook:
    """Gains and preset, applied to the run in force through ``run()``; each change is an event
    (``add_event``) and an undo step; ``notify(what)`` tells listeners."""

    def __init__(
        self,
        gains: Gains,
        preset: str,
        profiles_dir: Path,
        run: Callable[[], Run],
        timeline: Callable[[], Timeline],
        add_event: AddEvent,
        notify: Callable[[str], None],
    ) -> None:
        self.gains = gains
        self.preset = preset
        #: the user's saved profiles (the shipped ones in sim/profiles/ are read-only here)
        self.profiles_dir = profiles_dir
        #: the newest change: keys, wall times requested / received / first applied, note
        self.last_gain_change: dict[str, Any] | None = None
        self._run = run
        self._timeline = timeline
        self._add_event = add_event
        self._notify = notify
        #: the profile the gains were loaded from (they may have been edited since), or None
        self.profile: Profile | None = None
        self._undo: list[_UndoStep] = []
        self._burst: _Burst | None = None  # the gesture the newest change belongs to
        self._quiet = False  # inside a profile load: its gains and preset are one event

    @property
    def can_undo(self) -> bool:
        return bool(self._undo)

    def in_force(self) -> dict[str, Any]:
        """The gains flying now, as each event records them: the preset, the profile they were
        loaded from (None: none) and how many of its gains were edited since, and every gain
        off the paper's table (key -> value)."""
        prof = self.profile
        return {
            "preset": self.preset,
            "profile": prof.name if prof is not None else None,
            "edited": len(self.gains.diff(prof.gains)) if prof is not None else 0,
            "off_paper": {k: v for k, (_, v) in self.gains.diff().items()},
        }

    def _event(self, kind: str, params: dict[str, Any], label: str) -> None:
        if not self._quiet:
            self._add_event(kind, params, label)

    def _push_undo(self, step: _UndoStep) -> None:
        self._undo.append(step)
        del self._undo[:-UNDO_KEPT]

    def set_gains(
        self, gains: Gains, note: str = "", requested_wall: float | None = None, burst: str | None = None
    ) -> dict[str, tuple[Any, Any]]:
        """Apply gains bumplessly between ticks; remember the old ones for undo.

        ``requested_wall`` (time.time() when the UI or API received the change) is kept with
        the wall time of the first tick that uses the new gains: the change's latency.
        ``burst`` names a gesture (a slider's drag): changes with the same name less than
        :data:`BURST_GAP_S` apart, with nothing else between them, are one change -- one undo
        step (back to before the gesture) and one event (from the gesture's first value to its
        last) -- as a tuner means a drag. Each value still reaches the controller at once.
        """
        changed = gains.diff(self.gains)
        if not changed:
            return {}
        self._run().set_gains(gains)  # first: a refusal (a rate scale in force) changes nothing
        now = time.time()
        before, self.gains = self.gains, gains  # in force before its event: the event records it
        profile_before = self.profile
        if not gains.diff():
            self.profile = None  # back on the paper's table: no profile flies any more
        b = self._burst
        timeline = self._timeline()
        going_on = (
            burst is not None
            and b is not None
            and b.name == burst
            and now - b.last_wall < BURST_GAP_S
            and timeline.last() is b.event
            and bool(self._undo)
            and self._undo[-1].gains is b.before
        )
        if going_on and not gains.diff(b.before):  # back where the gesture began: it leaves nothing
            self._undo.pop()
            timeline.events.pop()
            self._burst = None
            self._notify("event")
        elif going_on:
            b.last_wall = now
            total = gains.diff(b.before)
            b.event.params = {"changed": {k: list(v) for k, v in total.items()}, "note": note}
            b.event.label = describe_gains(total, note)
            b.event.gains = self.in_force()
            self._notify("event")
        else:
            if not self._quiet:  # a profile load pushes its own single undo step
                self._push_undo(_UndoStep(before, None, profile_before))
            self._event(
                "gains", {"changed": {k: list(v) for k, v in changed.items()}, "note": note}, describe_gains(changed, note)
            )
            last = timeline.last()
            started = burst is not None and last is not None and last.kind == "gains" and self._undo[-1].gains is before
            self._burst = _Burst(burst, before, last, now) if started else None
        self.last_gain_change = {
            "keys": list(changed),
            "requested_wall": requested_wall or now,
            "received_wall": now,
            "note": note,
            "applied_tick_wall": None,
        }
        self._notify("gains")
        return changed

    def mark_applied(self, t: float) -> None:
        """A tick ran at sim time ``t``: the newest change, if not yet, is in force since it."""
        change = self.last_gain_change
        if change is not None and change.get("applied_tick_wall") is None:
            change["applied_tick_wall"] = time.time()
            change["applied_sim_t"] = t

    def undo(self) -> bool:
        """Back to the gains (and preset) before the newest change; False with nothing to undo."""
        if not self._undo:
            return False
        step = self._undo[-1]
        self._run().set_gains(step.gains)  # first: a refusal leaves the undo stack as it was
        self._undo.pop()
        changed = step.gains.diff(self.gains)
        self.gains = step.gains
        self.profile = step.profile
        label = describe_gains(changed, "undo")
        if step.preset is not None and step.preset != self.preset:
            self._quiet = True
            try:
                self.set_preset(step.preset)
            finally:
                self._quiet = False
            label += f", preset back to {step.preset}"
        self._event("gains", {"changed": {k: list(v) for k, v in changed.items()}, "note": "undo", "preset": step.preset}, label)
        self._notify("gains")
        return True

    def set_preset(self, preset: str) -> None:
        if preset not in PRESETS:
            raise ValueError(f"unknown preset {preset!r}; choose one of {', '.join(PRESETS)}")
        old, self.preset = self.preset, preset
        self._run().set_preset(preset)
        if old != preset:
            self._event("preset", {"from": old, "to": preset}, f"preset {old} -> {preset}")
        self._notify("preset")

    # ---- profiles -----------------------------------------------------------------------------
    def save_profile(self, name: str, vehicle: str) -> Path:
        """Save the gains in force as the user's profile ``name`` (in ``profiles_dir``)."""
        check_profile_name(name)
        if (SHIPPED_PROFILES / f"{name}.yaml").exists():
            raise ProfileError(f"{name!r} is a shipped profile (sim/profiles/); save under another name")
        meta = {"name": name, "preset": self.preset, "vehicle": vehicle, "saved": datetime.now().isoformat(timespec="seconds")}
        return save_profile(self.profiles_dir / f"{name}.yaml", self.gains, meta)

    def profile_path(self, name: str) -> Path:
        """The file of profile ``name``: the user's, else a shipped one. ProfileError if none."""
        check_profile_name(name)
        for folder in (self.profiles_dir, SHIPPED_PROFILES):
            if (folder / f"{name}.yaml").is_file():
                return folder / f"{name}.yaml"
        raise ProfileError(f"no profile named {name!r} (yours: {self.profiles_dir}; shipped: sim/profiles/)")

    def profile_preview(self, path: Path | str, name: str | None = None) -> dict[str, Any]:
        """What loading a profile file would change, before it is loaded: the gains it sets
        that differ from those in force (key -> [in force, profile]), its preset, and whether
        it is the paper's table itself. Any thread: reads the file and the gains in force."""
        gains, meta = load_profile(path)
        preset = meta.get("preset") if meta.get("preset") in PRESETS else None
        return {
            "name": name or Path(path).stem,
            "path": str(path),
            "preset": preset,
            "preset_in_force": self.preset,
            "changes": {k: [a, b] for k, (a, b) in gains.diff(self.gains).items()},
            "identical_to_paper": not gains.diff(),
            "from_paper": {k: [a, b] for k, (a, b) in gains.diff().items()},
            "note": meta.get("note", ""),
            "meta": meta,
        }

    def load_profile(self, name: str) -> dict[str, tuple[Any, Any]]:
        return self.load_profile_file(self.profile_path(name), note=f"profile {name}", name=name)

    def load_profile_file(self, path: Path, note: str | None = None, name: str | None = None) -> dict[str, tuple[Any, Any]]:
        """Apply a profile file (an auto-tune's best_profile.yaml, say) and its preset: one event
        on the timeline and one undo step, which restores the gains and the preset before it."""
        preview = self.profile_preview(path, name)
        gains, _ = load_profile(path)
        old_gains, old_preset, old_profile = self.gains, self.preset, self.profile
        self._quiet = True
        try:
            changed = self.set_gains(gains, note=note or f"profile {path}")
            if preview["preset"] is not None and preview["preset"] != self.preset:
                self.set_preset(preview["preset"])
        finally:
            self._quiet = False
        self.profile = Profile(preview["name"], gains)
        if changed or self.preset != old_preset:
            self._push_undo(_UndoStep(old_gains, old_preset if self.preset != old_preset else None, old_profile))
        label = f"profile {preview['name']}: " + (
            "the paper's table" if preview["identical_to_paper"] else f"{len(preview['from_paper'])} gains off the paper's"
        )
        label += f", {len(changed)} changed" + (f", preset {old_preset} -> {self.preset}" if self.preset != old_preset else "")
        self._add_event("profile", {k: preview[k] for k in ("name", "path", "preset", "changes", "identical_to_paper")}, label)
        return changed

    def profiles(self) -> list[str]:
        """Profile names on offer: the user's and the shipped ones."""
        names = {p.stem for folder in (self.profiles_dir, SHIPPED_PROFILES) for p in folder.glob("*.yaml")}
        return sorted(n for n in names if PROFILE_NAME.fullmatch(n))


def describe_gains(changed: dict[str, tuple[Any, Any]], note: str) -> str:
    """``alpha_z 0.6 -> 0.7`` style label for a gain change (the first few keys)."""
    parts = [f"{k} {a:g} -> {b:g}" if not isinstance(a, bool) else f"{k} {a} -> {b}" for k, (a, b) in list(changed.items())[:3]]
    more = f" (+{len(changed) - 3} more)" if len(changed) > 3 else ""
    return ", ".join(parts) + more + (f" [{note}]" if note and note not in ("slider", "api") else "")


def gains_flown(segments: list[tuple[float, dict[str, Any] | None]], t_end: float) -> dict[str, Any]:
    """What gains a flight flew, from ``segments`` -- (sim time s, :meth:`GainBook.in_force`)
    at its start and at each of its events, oldest first -- up to ``t_end``: the seconds it
    flew, the profiles and presets it used, and for each gain it flew off the paper's table the
    values it took and for how long (s)."""
    known = [(t, g) for t, g in segments if g is not None and t <= t_end]
    off: dict[str, dict[str, Any]] = {}
    profiles: list[str] = []
    presets: list[str] = []
    for (t, g), nxt in zip(known, [*known[1:], (t_end, None)], strict=True):
        seconds = max(nxt[0] - t, 0.0)
        if g.get("profile") and g["profile"] not in profiles:
            profiles.append(g["profile"])
        if g.get("preset") and g["preset"] not in presets:
            presets.append(g["preset"])
        for k, v in (g.get("off_paper") or {}).items():
            entry = off.setdefault(k, {"values": [], "seconds": 0.0})
            if v not in entry["values"]:
                entry["values"].append(v)
            entry["seconds"] += seconds
    start = known[0][0] if known else t_end
    return {"seconds": max(t_end - start, 0.0), "profiles": profiles, "presets": presets, "off_paper": off}


def flown_label(flown: dict[str, Any]) -> str:
    """``paper gains`` or ``alpha_z 1.4-1.49 for 70 of 95 s, ...``: what :func:`gains_flown` found."""
    off = flown.get("off_paper") or {}
    prof = ", ".join(f"profile {p}" for p in flown.get("profiles") or [])
    if not off:
        return prof or "paper gains"
    parts = []
    for k, e in list(off.items())[:2]:
        vals = [v for v in e["values"] if not isinstance(v, bool)]
        span = (
            f"{min(vals):g}"
            if vals and min(vals) == max(vals)
            else f"{min(vals):g}-{max(vals):g}"
            if vals
            else str(e["values"][-1])
        )
        parts.append(f"{k.split('.', 1)[-1]} {span} for {e['seconds']:.0f} of {flown.get('seconds', 0.0):.0f} s")
    more = f" +{len(off) - 2} more" if len(off) > 2 else ""
    return (prof + "; " if prof else "") + ", ".join(parts) + more

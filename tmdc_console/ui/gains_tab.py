"""The Gains tab of one browser tab: every declared gain, found fast.

- A filter box matches names, descriptions, units and block titles (every word must match).
- Blocks come in the paper's tuning order (TMAF, then PID_v, then PID_p and yaw), one block at
  a time or all; one compact row per gain (a slider with its number field; range, step, unit and
  description from the declaration; the unit never wraps inside itself).
- A per-block multiplier scales a block's loop gains (kp/ki/kd, alpha/beta, lambda) together for
  one axis group, as one change -- so one Undo takes it back, like any other change.
- Profiles: save, and load after a preview of what the load changes.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

from ..core import Gains, block_names, spec, specs
from ..core.gains import GainSpec
from ..live.session import Session
from .markup import code, md, text

#: blocks in the order the paper tunes them, then the rest
TUNING_ORDER = ("tmaf", "pid_v", "pid_p", "yaw")
ALL = "all blocks"
#: the loop gains a block multiplier scales (name prefixes)
SCALED = ("kp", "ki", "kd", "alpha", "beta", "lambda")
AXIS_GROUPS = {"z": ("z",), "x and y": ("x", "y"), "all axes": ("x", "y", "z", "")}
#: how a unit is drawn in a label: viser lets a label break after every "/" (and anywhere a
#: word does not fit), so slashes become U+2215 DIVISION SLASH and powers superscripts -- the
#: unit is one short token that wraps, if at all, only as a whole
UNIT_GLYPHS = (("/", "\u2215"), ("^-1", "\u207b\u00b9"), ("^2", "\u00b2"), ("^3", "\u00b3"), (" ", "\u00a0"))


def block_order() -> list[str]:
    return [b for b in TUNING_ORDER if b in block_names()] + [b for b in block_names() if b not in TUNING_ORDER]


def unit_label(unit: str) -> str:
    """The unit as one unbreakable token (``%/(m/s^2)/tick`` -> ``%∕(m∕s²)∕tick``)."""
    for a, b in UNIT_GLYPHS:
        unit = unit.replace(a, b)
    return unit


def gain_label(sp: GainSpec) -> str:
    """The slider's label: the declared label (PX4's parameter name in the px4 block, else the
    field name) and the unit."""
    return f"{sp.label} ({unit_label(sp.unit)})" if sp.unit and sp.unit != "-" else sp.label


def matches(sp: GainSpec, query: str) -> bool:
    text = f"{sp.key} {sp.name} {sp.label} {sp.description} {sp.unit} {sp.block_title}".lower()
    return all(w in text for w in query.lower().split())


def scaled_keys(block: str, group: str) -> list[str]:
    """The gains of ``block`` a multiplier scales for an axis group (``z``, ``x and y``, ``all axes``)."""
    axes = AXIS_GROUPS[group]
    out = []
    for sp in specs():
        if sp.block != block or sp.kind != "gain" or not sp.name.startswith(SCALED):
            continue
        axis = sp.name.rsplit("_", 1)[1] if "_" in sp.name and sp.name.rsplit("_", 1)[1] in ("x", "y", "z") else ""
        if axis in axes:
            out.append(sp.key)
    return out


def scale_block(gains: Gains, block: str, group: str, factor: float) -> Gains:
    """``gains`` with a block's loop gains for an axis group times ``factor`` (on each gain's
    slider step, inside its range). ValueError for a factor that is not a positive number."""
    if not math.isfinite(factor) or factor <= 0:
        raise ValueError(f"the multiplier must be a positive number, got {factor!r}")
    updates = {}
    for key in scaled_keys(block, group):
        sp = spec(key)
        v = float(gains.get(key)) * factor
        if sp.step:
            v = round(round(v / sp.step) * sp.step, 10)
        updates[key] = min(max(v, sp.min), sp.max)
    if not updates:
        raise ValueError(f"{block} has no {group} loop gains to scale")
    return gains.with_updates(updates)


class GainsTab:
    """Builds the tab into the current container of ``gui``; ``submit(ev, fn, done)`` runs
    ``fn(session)`` on the loop and reports back to the browser that asked."""

    def __init__(self, gui: Any, session: Session, submit: Callable[..., None], client: Any = None) -> None:
        self.gui, self.session, self._submit, self.client = gui, session, submit, client
        self.sliders: dict[str, Any] = {}
        self.switches: dict[str, Any] = {}
        self.rows: dict[str, Any] = {}  # key -> the row's handle (slider or checkbox)
        self.headers: dict[str, Any] = {}
        self.scalers: dict[str, list[Any]] = {}
        g = session.gains
        row = gui.add_button_group("All gains", options=("Reset all to paper", "Undo"))
        row.on_click(self._on_all_gains)
        self._picked_before_filter: str | None = None  # the block chosen before a filter took over
        self.filter = gui.add_text("Filter", initial_value="", hint="Words in a gain's name, description, unit or block.")
        self.filter.on_update(lambda ev: self._apply_filter())
        order = block_order()
        titles = {b: next(sp.block_title for sp in specs() if sp.block == b) for b in order}
        self.block_options = {titles[b]: b for b in order}
        self.block_pick = gui.add_dropdown(
            "Block", options=(*self.block_options, ALL), initial_value=titles[order[0]], hint="In the paper's tuning order."
        )
        self.block_pick.on_update(lambda ev: self._apply_filter())
        self.diff_md = gui.add_markdown("")
        for block in order:
            items = [sp for sp in specs() if sp.block == block]
            self.headers[block] = gui.add_markdown(md(f"**{text(titles[block])}**"))
            if any(sp.name.startswith(SCALED) for sp in items if sp.kind == "gain"):
                factor = gui.add_number(
                    "× multiplier",
                    initial_value=1.0,
                    min=0.1,
                    max=5.0,
                    step=0.05,
                    hint="Scales the block's kp/ki/kd (alpha/beta, lambda) together.",
                )
                group = gui.add_dropdown("axes", options=tuple(AXIS_GROUPS), initial_value="z" if block != "yaw" else "all axes")
                apply = gui.add_button(f"Scale {block} (one undo step)")
                apply.on_click(lambda ev, b=block, f=factor, gr=group: self._scale(ev, b, gr.value, float(f.value)))
                self.scalers[block] = [factor, group, apply]
            for sp in items:
                hint = f"{sp.description} [{sp.unit}]" + (f" range {sp.min:g} .. {sp.max:g}" if sp.kind == "gain" else "")
                if sp.kind == "switch":
                    box = gui.add_checkbox(sp.name, initial_value=bool(g.get(sp.key)), hint=sp.description)
                    box.on_update(lambda ev, k=sp.key: ev.client and self._set_gain(ev, k, bool(ev.target.value)))
                    self.switches[sp.key] = self.rows[sp.key] = box
                    continue
                sl = gui.add_slider(
                    gain_label(sp), min=sp.min, max=sp.max, step=sp.step, initial_value=float(g.get(sp.key)), hint=hint
                )
                sl.on_update(lambda ev, k=sp.key: ev.client and self._set_gain(ev, k, float(ev.target.value)))
                self.sliders[sp.key] = self.rows[sp.key] = sl
        with gui.add_folder("Profiles", expand_by_default=True):  # open in every new tab: saving is a daily act
            self.profile_name = gui.add_text("Profile name", initial_value="my-tuning")
            gui.add_button("Save profile").on_click(
                lambda ev: self._submit(
                    ev, lambda s, n=self.profile_name.value: (s.save_profile(n), self.refresh_profiles()), "Saved"
                )
            )
            self.profile_pick = gui.add_dropdown("Saved profiles", options=tuple(session.book.profiles()) or ("(none)",))
            gui.add_button("Load profile...", hint="Shows what it changes first; one Undo takes it back.").on_click(
                self._preview_profile
            )
        self._apply_filter()
        self.refresh_diff()

    # ---- filtering ------------------------------------------------------------------------------
    def _apply_filter(self) -> None:
        query = self.filter.value.strip()
        # a filter searches every block: the dropdown says so, and gets its block back once cleared
        if query and self.block_pick.value != ALL:
            self._picked_before_filter = self.block_pick.value
            self.block_pick.value = ALL
        elif not query and self._picked_before_filter is not None:
            self.block_pick.value, self._picked_before_filter = self._picked_before_filter, None
        chosen = self.block_options.get(self.block_pick.value)  # None: all blocks
        for block in block_order():
            keys = [sp.key for sp in specs() if sp.block == block]
            if query:
                shown = {k for k in keys if matches(spec(k), query)}
            else:
                shown = set(keys) if chosen in (None, block) else set()
            for k in keys:
                vis = k in shown
                if self.rows[k].visible != vis:
                    self.rows[k].visible = vis
            self.headers[block].visible = bool(shown)
            for h in self.scalers.get(block, []):
                h.visible = bool(shown) and not query

    # ---- changes --------------------------------------------------------------------------------
    def _set_gain(self, ev: Any, key: str, value: float | bool) -> None:
        asked = time.time()
        self._submit(
            ev,
            lambda s: s.book.set_gains(
                s.gains.with_updates({key: value}), note="slider", requested_wall=asked, burst=f"slider {key}"
            ),
        )

    def _scale(self, ev: Any, block: str, group: str, factor: float) -> None:
        def apply(s: Session) -> None:
            new = scale_block(s.gains, block, group, factor)
            if not s.book.set_gains(new, note=f"{block} x{factor:g} ({group})"):
                raise ValueError("nothing changed (the gains are at their limits)")

        self._submit(ev, apply, f"{block} x{factor:g} ({group})")

    def _on_all_gains(self, ev: Any) -> None:
        if ev.target.value == "Undo":

            def undo(s: Session) -> None:
                if not s.book.undo():
                    raise ValueError("nothing to undo")

            self._submit(ev, undo)
        else:
            self._submit(ev, lambda s: s.book.set_gains(Gains(), note="reset all"), "The paper's gains")

    # ---- profiles -------------------------------------------------------------------------------
    def _preview_profile(self, ev: Any) -> None:
        """A dialog with what loading the profile changes, before anything is loaded."""
        name = self.profile_pick.value
        client = ev.client
        if client is None or name == "(none)":
            return
        try:
            pv = self.session.book.profile_preview(self.session.book.profile_path(name), name)
        except ValueError as exc:
            client.add_notification("Cannot load", str(exc), color="red", auto_close_seconds=6.0)
            return
        lines = []
        if pv["identical_to_paper"]:
            lines.append("**Identical to the paper's table** (this profile changes no gain from the defaults).")
        else:
            lines.append(f"{len(pv['from_paper'])} gains differ from the paper's table.")
        if pv["changes"]:
            lines.append("Against the gains in force it would change:")
            lines += [f"- {code(k)}: {text(_v(a))} → **{text(_v(b))}**" for k, (a, b) in pv["changes"].items()]
        else:
            lines.append("It changes none of the gains in force.")
        if pv["preset"] and pv["preset"] != pv["preset_in_force"]:
            lines.append(f"It also switches the controller: **{text(pv['preset_in_force'])} → {text(pv['preset'])}**.")
        if pv["note"]:
            lines.append(f"\n*{text(pv['note'])}*")
        with client.gui.add_modal(f"Load profile {name}?") as modal:
            client.gui.add_markdown(md("\n".join(lines)))
            ok = client.gui.add_button("Load (one undo step)", color="blue")
            cancel = client.gui.add_button("Cancel")

            def load(e: Any) -> None:
                modal.close()
                self._submit(e, lambda s: s.book.load_profile(name), f"Loaded {name}")

            ok.on_click(load)
            cancel.on_click(lambda _e: modal.close())

    def refresh_profiles(self) -> None:
        names = tuple(self.session.book.profiles()) or ("(none)",)
        if tuple(self.profile_pick.options) != names:
            self.profile_pick.options = names

    # ---- mirror the session ---------------------------------------------------------------------
    def sync(self) -> None:
        """Show the gains in force (after any change, from any tab or the API)."""
        g = self.session.gains
        for key, sl in self.sliders.items():
            v = float(g.get(key))
            if sl.value != v:
                sl.value = v  # fires on_update with client None: ignored there
        for key, box in self.switches.items():
            if box.value != bool(g.get(key)):
                box.value = bool(g.get(key))
        self.refresh_diff()

    def refresh_diff(self) -> None:
        diff = self.session.gains.diff()
        if not diff:
            self.diff_md.content = "*All gains at the paper's defaults.*"
            return
        lines = [f"- {code(k)}: {text(_v(a))} → **{text(_v(b))}**" for k, (a, b) in diff.items()]
        self.diff_md.content = md("**Changed from default:**\n" + "\n".join(lines))


def _v(x: Any) -> str:
    return f"{x:g}" if isinstance(x, float) and not isinstance(x, bool) else str(x)


__all__ = [
    "ALL",
    "AXIS_GROUPS",
    "TUNING_ORDER",
    "GainsTab",
    "block_order",
    "gain_label",
    "matches",
    "scale_block",
    "scaled_keys",
    "unit_label",
]

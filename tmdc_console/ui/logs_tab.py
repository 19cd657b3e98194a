"""The Logs tab of one browser tab: a flight log under review, A/B references and the recordings.

- Review a flight log: open a ROS 1/2 bag, MCAP or ULog by its path under the logs folder (one
  uploaded from the top bar's "Open log..." lands in ``logs/uploads``): it becomes A on the live
  plots and in the A/B table, and the tab shows the whole flight on its own time axis (phases
  shaded, take-off, touchdown, event and parameter-change marks), the phases, events, parameter
  changes, what decided them, where the log's own state and the fallback disagree, and the
  levels learned from the log. The import runs in a child process (:mod:`..live.log_import`).
  "Fly this in the simulator" flies the log's set points (or phases) on the console's vehicle and
  controller in a child process and sets the simulated flight beside the real one (one picture,
  the residuals, whether the comparison holds).
- A/B reference: keep this flight under a name (kept across restarts), pick a kept one to show as
  A (dashed, in the plots and side by side in Metrics), line it up (and offset it), or forget it.
- Recordings: the newest runs in the logs folder (ROS 2 MCAP), each a download link when the
  console was handed ``download_link``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import viser

from ..live.log_import import SimBeside, fly_beside, resolve_log
from ..live.session import ALIGNS, Session
from ..recording.catalogue import list_recordings
from .markup import code, md, text
from .widgets import Submit


class LogsTab:
    """Builds the tab into the current container of ``gui``; ``submit(ev, fn, done)`` runs
    ``fn(session)`` on the loop and reports back; ``client`` is told when keeping a flight fails;
    ``download_link(name)`` is the link to recording ``name``'s file (None: names only)."""

    def __init__(
        self,
        gui: viser.GuiApi,
        session: Session,
        submit: Submit,
        client: viser.ClientHandle,
        download_link: Callable[[str], str] | None,
    ) -> None:
        self.gui, self.session, self._submit, self.client = gui, session, submit, client
        self.download_link = download_link
        with gui.add_folder("Review a flight log", expand_by_default=True):
            self.review_path = gui.add_text(
                "Log (under logs/)",
                initial_value="",
                hint="A .ulg, .bag, .mcap, .db3 or ROS 2 bag folder in the logs folder, relative to it "
                "(an upload from the top bar's 'Open log...' is in uploads/).",
            )
            gui.add_button("Open for review").on_click(self.open_review)
            self.review_image = gui.add_image(np.full((8, 8, 3), 255, np.uint8), label="whole flight", visible=False)
            self.review_md = gui.add_markdown("*No log under review.*")
            gui.add_button(
                "Fly this in the simulator",
                hint="Fly the log's set points (or its phases) on the console's vehicle and controller, and set the "
                "simulated flight beside the real one.",
            ).on_click(self.fly_in_sim)
            self.sim_image = gui.add_image(np.full((8, 8, 3), 255, np.uint8), label="log and simulator", visible=False)
            self.sim_md = gui.add_markdown("")
        self._shown: str | None = None
        with gui.add_folder("A/B reference", expand_by_default=True):
            self.ref_name = gui.add_text(
                "Keep as", initial_value="A", hint="A name for this flight as a reference (kept across restarts)."
            )
            gui.add_button("Keep this flight as A/B reference").on_click(self._keep_reference)
            self.ref_pick = gui.add_dropdown("Show as A", options=("(none)",), initial_value="(none)")
            self.ref_pick.on_update(lambda ev: ev.client and self._pick_reference(ev))
            self.ref_align = gui.add_dropdown("Line A up by", options=ALIGNS, initial_value=self.session.compare.reference_align)
            self.ref_offset = gui.add_number("A offset (s)", initial_value=0.0, step=0.1, min=-3600.0, max=3600.0)
            apply = gui.add_button_group("", options=("Apply alignment", "Forget this reference"))
            apply.on_click(self._on_reference_action)
            self.ref_md = gui.add_markdown("")
        self.logs_md = gui.add_markdown("")
        self.refresh_references()

    def open_review(self, ev: Any) -> None:
        """On viser's callback thread, not the loop: the import (in a child process) can take a while."""
        try:
            path = resolve_log(self.session.logs_dir, self.review_path.value)
            self.review_md.content = md(f"*Importing {code(path.name)} ...*")
            self.session.compare.load_overlay(path)
        except (OSError, ValueError) as exc:  # LogError is a ValueError
            self.client.add_notification("Log not opened", str(exc), color="red", auto_close_seconds=8.0)
            self.review_md.content = md(f"**Not opened**: {text(exc)}")
            return
        self.client.add_notification(
            f"Opened {path.name} for review", "It is A on the plots now.", color="green", auto_close_seconds=3.0
        )
        self.refresh_review()

    def fly_in_sim(self, ev: Any) -> None:
        """On viser's callback thread: the flight is simulated in a child process."""
        ov = self.session.compare.overlay
        if ov is None:
            self.client.add_notification("No log under review", "Open a log first.", color="yellow", auto_close_seconds=4.0)
            return
        path = Path(ov["path"])
        vehicle, preset = self.session.vehicle, self.session.preset
        self.sim_md.content = md(f"*Flying {code(path.name)} on {code(vehicle.name)} with {code(preset)} ...*")
        try:
            res = fly_beside(path, vehicle, preset, self.session.compare.import_limits)
        except (OSError, ValueError) as exc:  # LogError is a ValueError
            self.sim_md.content = md(f"**Not flown**: {text(exc)}")
            return
        if res.image is not None:
            self.sim_image.image = res.image
            self.sim_image.visible = True
        self.sim_md.content = md(sim_text(res))

    def refresh_review(self) -> None:
        """The log under review (follows the session: the REST API or another tab may load one)."""
        ov = self.session.compare.overlay
        key = None if ov is None else f"{ov['path']}@{ov.get('offset')}"
        if key == self._shown:
            return
        self._shown = key
        if ov is None:
            self.review_image.visible = False
            self.review_md.content = md("*No log under review.*")
            return
        image = self.session.compare.overlay_image
        if image is not None:
            self.review_image.image = image
            self.review_image.visible = True
        self.review_md.content = md(review_text(ov))

    def _keep_reference(self, ev: Any) -> None:
        """On viser's callback thread, not the loop: writing the file must not delay a tick."""
        name = self.ref_name.value.strip()
        try:
            self.session.keep_reference(name)
        except (OSError, ValueError) as exc:
            self.client.add_notification("Not kept", str(exc), color="red", auto_close_seconds=6.0)
            return
        self.client.add_notification(f"Kept this flight as {name!r}", "", color="green", auto_close_seconds=2.0)

    def _pick_reference(self, ev: Any) -> None:
        name = ev.target.value
        self._submit(ev, lambda s: s.compare.select(None if name == "(none)" else name))

    def _on_reference_action(self, ev: Any) -> None:
        if ev.target.value == "Apply alignment":
            align, off = self.ref_align.value, float(self.ref_offset.value)
            self._submit(ev, lambda s: s.compare.set_align(align, off), f"A lined up by {align}")
        else:
            name = self.ref_pick.value
            if name != "(none)":
                self._submit(ev, lambda s: s.compare.delete(name), f"Forgot {name}")

    def refresh_references(self) -> None:
        """The kept references and which one is A now (follows the session: any tab may change it)."""
        kept = self.session.compare.references.summaries()
        names = ("(none)", *(k["name"] for k in kept))
        ref = self.session.compare.reference
        active = ref.name if ref is not None and ref.kind == "flight" and ref.name in names else "(none)"
        if tuple(self.ref_pick.options) != names:
            self.ref_pick.options = names
        if self.ref_pick.value != active:
            self.ref_pick.value = active
        lines = [f"A now: **{text(ref.label)}**" if ref is not None else "A now: **none**"]
        lines += [
            f"- {code(k['name'])}: {text(k['meta'].get('preset', '?'))}, kept {text(k['meta'].get('kept', '?'))}"
            for k in kept[:8]
        ]
        self.ref_md.content = md("\n".join(lines))

    def refresh_logs(self) -> None:
        """The newest recordings, with download links when the console has them."""

        recs = list_recordings(self.session.logs_dir)[:12]
        cur = self.session.recording_dir
        lines = ["**Recordings** (ROS 2 MCAP: opens in Foxglove, PlotJuggler, rosbags)"]
        for r in recs:
            mark = " *(recording now)*" if cur is not None and r["path"] == str(cur.parent) else ""
            name = text(r["name"])
            link = f"[{name}]({self.download_link(r['name'])})" if self.download_link is not None else name
            lines.append(f"- {link} — {r['size_mb']:.1f} MB{mark}")
        self.logs_md.content = md("\n".join(lines))


def review_text(overlay: dict[str, Any]) -> str:
    """The review of a loaded log, as markdown: what decided, phases, events (parameter changes
    with their old and new value), disagreements, learned levels and notes."""
    sm, mt = overlay["summary"], overlay.get("metrics") or {}
    lines = [
        f"**{text(overlay['name'])}** ({text(sm.get('format'))}, {sm.get('duration_s', 0):.1f} s), offset {overlay.get('offset', 0):+.1f} s on the plots"
    ]
    lines.append(f"- decided by: {text(sm.get('phase_source') or '-')}")
    lines.append("")
    lines.append("| phase | start (s) | end (s) |")
    lines.append("|---|---|---|")
    lines += [f"| {text(p['kind'])}[{p['index']}] | {p['start_s']:.2f} | {p['end_s']:.2f} |" for p in sm.get("phases", [])]
    events = sm.get("events", [])
    lines.append("")
    lines.append("**Events**: " + (", ".join(_event(e) for e in events) or "none"))
    for d in sm.get("disagreements", []):
        st = "none" if d["state_s"] is None else f"{d['state_s']:.2f} s"
        fb = "none" if d["fallback_s"] is None else f"{d['fallback_s']:.2f} s"
        lines.append(f"- disagree: {text(d['what'])} at {st} (the log's state, which decides) vs {fb} (fallback)")
    for note in (sm.get("levels") or {}).get("notes", []):
        lines.append(f"- learned: {text(note)}")
    if mt:
        lines.append(f"- max tilt {mt.get('max_tilt_deg', 0):.1f} deg; the log's numbers are A in the Metrics tab's A/B table")
    lines += [f"- note: {text(n)}" for n in sm.get("notes", [])[:6]]
    return "\n".join(lines)


def _event(e: dict[str, Any]) -> str:
    p = e.get("params") or {}
    if e["kind"] == "param":
        return f"{e['t_s']:.1f} s {text(p.get('name'))} {p.get('was')} -> {p.get('value')}"
    extra = " HARD" if e["kind"] == "touchdown" and p.get("hard") else ""
    return f"{e['t_s']:.1f} s {text(e['kind'])}{extra}"


def sim_text(res: SimBeside) -> str:
    """The simulated flight beside the log, as markdown: whether it holds, the offset, the residuals."""
    head = (
        f"**Simulated** on {code(res.vehicle)} with {code(res.controller)}: "
        + ("the comparison holds" if not res.problems else "**it does not hold**: " + text("; ".join(res.problems)))
        + f"; log time = sim time {res.offset_s:+.2f} s; {100 * res.coverage:.0f} % of the log's airborne time compared"
    )
    lines = [head, "", "| signal (log - sim) | rmse | mean | max |", "|---|---|---|---|"]
    lines += [f"| {text(k)} | {v['rmse']:.3g} | {v['mean']:+.3g} | {v['max_abs']:.3g} |" for k, v in res.residuals.items()]
    lines += [f"- note: {text(n)}" for n in res.notes[:5]]
    return "\n".join(lines)

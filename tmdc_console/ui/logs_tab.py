"""The Logs tab of one browser tab: A/B references and the recordings.

- A/B reference: keep this flight under a name (kept across restarts), pick a kept one to show as
  A (dashed, in the plots and side by side in Metrics), line it up (and offset it), or forget it.
- Recordings: the newest runs in the logs folder (ROS 2 MCAP), each a download link when the
  console was handed ``download_link``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import viser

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

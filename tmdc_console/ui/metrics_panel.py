"""The Metrics tab of the plots panel of one browser tab, and the A/B summary above the plots.

- Live metrics (truth): position-hold RMSE per axis and the largest tilt over the last window,
  then the events (push, grasp, ...) with their response -- peak, time back within 2 cm, and what
  closed each event's window.
- A/B: the reference (A, dashed in the plots) and this flight (B), how they are lined up, and
  their metrics side by side.
"""

from __future__ import annotations

import viser

from ..live.session import Session
from .markup import md, text
from .widgets import fmt

#: how a row's better side is shown: a coloured mark and the side (text, not colour alone)
BETTER = {"A": "🔴 A better", "B": "🟢 B better", "same": "⚪ same"}


class MetricsPanel:
    """Builds the Metrics tab into the current container of ``gui``; ``ab_md`` is the A/B line
    above the plots (built with them, in the Live tab), which :meth:`refresh_ab` keeps too."""

    def __init__(self, gui: viser.GuiApi, session: Session, ab_md: viser.GuiMarkdownHandle) -> None:
        self.session, self.ab_md = session, ab_md
        self.metrics_md = gui.add_markdown("")
        self.ab_table_md = gui.add_markdown("")

    def refresh(self) -> None:
        """The position-hold RMSE and tilt over the last window, and each event's response."""
        m = self.session.live_metrics()
        lines = [f"**Last {m['window_s']:.0f} s in position hold** (truth)"]
        lines.append(
            f"- RMSE x {fmt(m.get('rmse_x'), ' m', 3)}, y {fmt(m.get('rmse_y'), ' m', 3)}, z {fmt(m.get('rmse_z'), ' m', 3)}"
        )
        lines.append(f"- max tilt {fmt(m.get('max_tilt_deg'), ' deg', 1)}")
        evs = m.get("events") or []
        if evs:
            lines.append(
                "\n**Events** (newest first; each measured until it recovers, the next event starts, the flight ends or 20 s)\n"
            )
            lines.append("| flight t | event | peak z | back in 2 cm | peak xy | window |")
            lines.append("|---|---|---|---|---|---|")
            armed_at = self.session.armed_at
            for e in evs[::-1][:10]:
                t = e["t"] - armed_at if armed_at is not None else e["t"]  # the plots' time axis
                rec = fmt(e.get("recovery_z_s"), " s") if e.get("recovery_z_s") is not None else ("…" if e["open"] else "no")
                state = "open" if e["open"] else e["closed_by"]
                lines.append(
                    f"| {t:.1f} s | {text(e['label'])} | {fmt(e.get('peak_z'), ' m', 3)} | {rec} | {fmt(e.get('peak_xy'), ' m', 3)} | {state} |"
                )
        self.metrics_md.content = md("\n".join(lines))

    def refresh_ab(self) -> None:
        """Which flights are A and B and how they are lined up, and their metrics side by side."""
        ab = self.session.ab_metrics()
        if ab["A"] is None:
            self.ab_md.content = "*A/B: no reference (Logs tab: keep this flight, or pick a kept one).*"
            self.ab_table_md.content = ""
            return
        self.ab_md.content = md(
            f"**A** (dashed) {text(ab['A'])}  \n**B** {text(ab['B'])}  \nlined up {text(ab['aligned'])} (A shifted {ab['shift_s']:+.1f} s)"
        )
        lines = ["\n**A and B side by side** (lower is better)\n", "| | A | B | B - A | |", "|---|---|---|---|---|"]
        for r in ab["rows"]:
            digits = 2 if "(s)" in r["metric"] or "deg" in r["metric"] else 3
            delta = f"{r['delta']:+.{digits}f}" if r.get("delta") is not None else "-"
            verdict = BETTER.get(r.get("better"), "") if r.get("note") is None else f"*{text(r['note'])}*"
            lines.append(f"| {text(r['metric'])} | {fmt(r['A'], '', digits)} | {fmt(r['B'], '', digits)} | {delta} | {verdict} |")
        self.ab_table_md.content = md("\n".join(lines))

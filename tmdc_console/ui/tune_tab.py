"""The Tune tab of one browser tab: the tuning assistant and the sweeps.

- The paper's tuning order, then step buttons per axis (z, x, y, yaw) with their sizes; each step
  is measured (rise, overshoot, settling) and listed with the gains changed from the paper.
- "Sweeps and auto-tunes" (:class:`~.sweeps_panel.SweepsPanel`): background jobs and their results.
"""

from __future__ import annotations

import math
from typing import Any

import viser

from ..live.session import Session
from ..sweep.jobs import JobRunner
from .markup import md, text
from .sweeps_panel import SweepsPanel
from .widgets import Submit, fmt

TUNING_ORDER = """**The paper's tuning order** (TMAF first, then the loops around it; z first, then x and y):

1. **TMAF** alpha_z, beta_z — step z, watch thrust and e_a settle without ringing.
2. **PID_v z** — step z again: rise without a velocity overshoot.
3. **PID_p z**, then **PID_omega** (yaw) — step z, then yaw.
4. **PID_v x, y**, then **PID_p x, y** — step x and y.

Each step below is measured after 6 s: rise time (10-90 %), overshoot, settling (2 cm or 5 %).
"""


def gain_changes(before: dict[str, Any] | None, now: dict[str, Any]) -> str:
    """What a step's gains changed against the step before (``before`` None: the first one
    shown, whose gains off the paper's are listed in full); ``same`` when nothing did."""

    def show(k: str, v: Any) -> str:
        return f"{k}={v:g}" if not isinstance(v, bool) else f"{k}={v}"

    if before is None:
        return text(", ".join(show(k, v) for k, v in now.items())) or "paper"
    keys = [k for k in {**before, **now} if before.get(k) != now.get(k)]
    if not keys:
        return "same"
    return text(", ".join(show(k, now[k]) if k in now else f"{k} back to the paper's" for k in keys))


class TuneTab:
    """Builds the tab into the current container of ``gui``; ``submit(ev, fn, done)`` runs
    ``fn(session)`` on the loop and reports back. ``client`` and ``jobs`` go to the sweeps section."""

    def __init__(
        self, gui: viser.GuiApi, session: Session, submit: Submit, client: viser.ClientHandle, jobs: JobRunner | None
    ) -> None:
        self.gui, self.session, self._submit = gui, session, submit
        gui.add_markdown(TUNING_ORDER)
        self.step_size = {
            "z": gui.add_number("z step (m)", initial_value=0.2, min=0.02, max=1.0, step=0.01),
            "x": gui.add_number("x step (m)", initial_value=0.3, min=0.02, max=1.5, step=0.01),
            "y": gui.add_number("y step (m)", initial_value=0.3, min=0.02, max=1.5, step=0.01),
            "yaw": gui.add_number("yaw step (deg)", initial_value=30.0, min=2.0, max=90.0, step=1.0),
        }
        for ax in ("z", "x", "y", "yaw"):
            grp = gui.add_button_group(f"Step {ax}", options=(f"+{ax}", f"-{ax}"))
            grp.on_click(lambda ev, a=ax: self._step(ev, a, 1.0 if ev.target.value.startswith("+") else -1.0))
        self.steps_md = gui.add_markdown("*No steps yet: hover, then press a step.*")
        with gui.add_folder("Sweeps and auto-tunes", expand_by_default=False):
            self.sweeps = SweepsPanel(client, session, jobs, submit)

    def _step(self, ev: Any, axis: str, sign: float) -> None:
        size = float(self.step_size[axis].value)
        if axis == "yaw":
            size = math.radians(size)
        self._submit(ev, lambda s: s.tuning_step(axis, sign * size))

    def refresh_steps(self) -> None:
        """The measured steps, newest first (nothing until the first step)."""
        steps = self.session.steps.results
        if not steps:
            return
        lines = ["| axis | step | rise | overshoot | settling | gains since the step before |", "|---|---|---|---|---|---|"]
        shown = steps[-8:]
        before = steps[-9].gains_changed if len(steps) > 8 else None
        changes = []
        for st in shown:  # each row says what changed since the step before it, not every gain off the paper's
            changes.append(gain_changes(before, st.gains_changed))
            before = st.gains_changed
        for st, changed in list(zip(shown, changes, strict=True))[::-1]:
            unit = " rad" if st.axis == "yaw" else " m"
            if st.done:
                lines.append(
                    f"| {st.axis} | {st.start:.2f}→{st.end:.2f}{unit} | {fmt(st.rise_s, ' s')} | {fmt(st.overshoot_pct, ' %', 0)} | {fmt(st.settling_s, ' s')} | {changed} |"
                )
            else:
                lines.append(f"| {st.axis} | {st.start:.2f}→{st.end:.2f}{unit} | measuring... | | | {changed} |")
        self.steps_md.content = md("\n".join(lines))

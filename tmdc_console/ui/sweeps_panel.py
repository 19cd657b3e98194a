"""The Tune tab's "Sweeps and auto-tunes" section: run a shipped spec in the background with a
progress bar, then browse every result's maps and plots and load an auto-tune's profile.

Jobs are separate processes (see tmdc_console.sweep.jobs), so nothing here can stall the live
loop; this panel only starts, cancels and watches them, and reads their result folders.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import numpy as np
import viser

from ..live.session import Session
from ..sweep.jobs import JobBusy, JobRunner, SpecInfo, shipped_specs
from ..sweep.results import ResultSet, image_label, list_results
from ..sweep.spec import SweepError
from .markup import code, md, text

log = logging.getLogger(__name__)

NO_RESULTS = "(no sweeps yet)"


def _clock(seconds: float) -> str:
    m, s = divmod(int(round(seconds)), 60)
    return f"{m}:{s:02d}"


def job_line(job: dict[str, Any]) -> str:
    """One line of a job's state: runs done of planned, elapsed, and a remaining-time guess."""
    done, total, el = job["done"], max(job["total"], 1), job["elapsed_s"]
    what = f"**{job['kind']} {code(job['name'])}**"
    best = job.get("best")
    best_line = (
        f"  \nbest so far: trial {best['trial'] + 1}, cost {best['cost']:.4g}"
        + (f", {best['crashes']} crashed" if best.get("crashes") else "")
        + " — "
        + text(", ".join(f"{k.split('.', 1)[-1]} {v:g}" for k, v in list(best["params"].items())[:4]))
        + (f" +{len(best['params']) - 4}" if len(best["params"]) > 4 else "")
        if best
        else ""
    )
    if job["state"] == "running":
        left = f", ~{_clock(el / done * (total - done))} left" if done else ""
        return f"{what}: {done}/{total} runs ({text(job['stage'])}), {_clock(el)} elapsed{left}{best_line}"
    if job["state"] == "failed":
        return f"{what} failed after {_clock(el)}: {text(job['error'])}"
    if job["state"] == "cancelled":
        keep = " (finished cases kept: Run resumes)" if job["kind"] == "sweep" else ""
        return f"{what} cancelled at {done}/{total} runs{keep}{best_line}"
    return f"{what} finished: {total} runs in {_clock(el)}"


class SweepsPanel:
    """Builds the section into the current GUI container; ``refresh`` is called from the UI loop.

    submit(ev, fn, done): the console's way to run ``fn(session)`` on the loop and report back.
    """

    def __init__(
        self,
        server: viser.ViserServer,
        session: Session,
        jobs: JobRunner | None,
        submit: Callable[..., None],
    ) -> None:
        self.server, self.session, self.jobs, self._submit = server, session, jobs, submit
        gui = server.gui
        self._specs: dict[str, SpecInfo] = {}
        self._results: dict[str, tuple[ResultSet, Any]] = {}
        self._watching: int | None = None  # the job whose end selects its first figure
        gui.add_markdown(
            md(
                "Robustness maps, ablations and tuning runs: run a shipped spec here (in the background, "
                "at low priority: the flight keeps its pace), or from the shell with `tmdc-console sweep` / `autotune` "
                f"(results in {code(session.logs_dir / 'sweeps')}, {code(session.logs_dir / 'autotune')})."
            )
        )
        if jobs is not None:
            self._specs = {f"{s.kind} {s.name} ({s.runs} runs)": s for s in shipped_specs()}
            names = tuple(self._specs) or ("(no specs in sim/sweeps)",)
            self.spec_pick = gui.add_dropdown("Spec", options=names, initial_value=names[0])
            self.spec_md = gui.add_markdown("")
            self.spec_pick.on_update(lambda ev: self._describe())
            self._describe()
            run = gui.add_button_group("Job", options=("Run", "Cancel"))
            run.on_click(lambda ev: self._run(ev) if ev.target.value == "Run" else self._cancel(ev))
            self.progress = gui.add_progress_bar(0.0, visible=False, animated=True)
            self.job_md = gui.add_markdown("")
            self.best_button = gui.add_button(
                "Load best so far", visible=False, hint="Apply the running (or cancelled) auto-tune's best gains yet."
            )
            self.best_button.on_click(self._load_best_so_far)
        self.results_md = gui.add_markdown("")
        self.result_pick = gui.add_dropdown("Figure", options=(NO_RESULTS,))
        self.result_pick.on_update(lambda ev: self._show_result())
        self.result_image = gui.add_image(np.full((8, 8, 3), 255, np.uint8), label=None, format="png", visible=False)
        self.result_profile = gui.add_button(
            "Load this auto-tune's profile", visible=False, hint="Apply best_profile.yaml (and its controller)."
        )
        self.result_profile.on_click(self._load_result_profile)

    # ---- jobs -------------------------------------------------------------------------------------
    def _describe(self) -> None:
        s = self._specs.get(self.spec_pick.value)
        self.spec_md.content = md(f"*{text(s.description)}* — {code(s.path.name)}") if s and s.description else ""

    def _notify(self, ev: Any, title: str, body: str, color: str) -> None:
        client = getattr(ev, "client", None)
        if client is not None:
            client.add_notification(title, body, color=color, auto_close_seconds=6.0)

    def _run(self, ev: Any) -> None:
        s = self._specs.get(self.spec_pick.value)
        if s is None or self.jobs is None:
            return
        try:
            job = self.jobs.start(s.path, live_gains=self.session.gains)
        except (SweepError, JobBusy) as exc:
            self._notify(ev, "Not started", str(exc), "red")
            return
        self._watching = job.id
        self.refresh_job()

    def _cancel(self, ev: Any) -> None:
        job = self.jobs.running() if self.jobs is not None else None
        if job is None:
            self._notify(ev, "Nothing to cancel", "no job is running", "yellow")
            return
        self.jobs.cancel(job.id)
        self.refresh_job()

    def refresh_job(self) -> None:
        """Progress of the newest job; when the watched one finishes, show its first figure."""
        if self.jobs is None or not self.jobs.jobs:
            return
        job = self.jobs.jobs[-1]
        d = job.to_dict()
        self.job_md.content = md(job_line(d))
        running = d["state"] == "running"
        self.best_button.visible = d["state"] != "finished" and job.best_so_far() is not None
        self.progress.visible = running or d["state"] == "finished"
        self.progress.value = 100.0 * d["done"] / max(d["total"], 1) if running else 100.0
        self.progress.animated = running
        if not running and self._watching == job.id:
            self._watching = None
            self.refresh_results()
            label = next((lab for lab, (rs, _) in self._results.items() if rs.folder == job.out), None)
            if label is not None:
                self.result_pick.value = label
                self._show_result()

    # ---- results ----------------------------------------------------------------------------------
    def refresh_results(self) -> None:
        sets = list_results(self.session.logs_dir)
        self._results = {image_label(rs, img): (rs, img) for rs in sets for img in rs.images}
        self.results_md.content = (
            md("\n".join(f"- **{text(rs.kind)} {code(rs.name)}** — {text(rs.summary)}" for rs in sets[:8])) or "*None yet.*"
        )
        options = tuple(self._results) or (NO_RESULTS,)
        if tuple(self.result_pick.options) != options:
            keep = self.result_pick.value
            self.result_pick.options = options
            if keep in self._results:
                self.result_pick.value = keep
            self._show_result()

    def _show_result(self) -> None:
        item = self._results.get(self.result_pick.value)
        if item is None:
            self.result_image.visible = self.result_profile.visible = False
            return
        rs, img = item
        try:
            from PIL import Image  # noqa: PLC0415 - Pillow loads only when this runs

            with Image.open(img) as im:
                self.result_image.image = np.asarray(im.convert("RGB"))
        except OSError as exc:  # deleted or half-written: say so, keep the console running
            self.results_md.content += f"\n\n*Cannot show {img.name}: {exc}*"
            self.result_image.visible = False
            return
        self.result_image.visible = True
        self.result_profile.visible = rs.kind == "autotune" and (rs.folder / "best_profile.yaml").exists()

    def _load_best_so_far(self, ev: Any) -> None:
        job = self.jobs.jobs[-1] if self.jobs is not None and self.jobs.jobs else None
        path = job.best_so_far() if job is not None else None
        if path is None:
            self._notify(ev, "Nothing to load", "no auto-tune has finished a trial yet", "yellow")
            return
        self._submit(
            ev, lambda s: s.book.load_profile_file(path, note=f"auto-tune {job.spec.name}, best so far"), "Best so far loaded"
        )

    def _load_result_profile(self, ev: Any) -> None:
        item = self._results.get(self.result_pick.value)
        if item is None:
            return
        path = item[0].folder / "best_profile.yaml"
        self._submit(ev, lambda s: s.book.load_profile_file(path, note=f"auto-tune {item[0].name}"), "Tuned profile loaded")

"""The console's GUI (viser), generated from the declarations it shows -- one view per browser tab.

Each tab gets its own GUI and 3D scene (:class:`TabView`), built when it connects, and its own
pump thread: it sends the tab a frame (scene, plots, status, metrics), then waits until the
page has processed it (a round trip through the page's message queue) before the next. A slow
page -- software WebGL, a busy CPU -- therefore gets fewer, fresh frames instead of a backlog
that grows without bound, and its clicks are not stuck behind seconds of queued drawing.

- Main panel (docked right): KILL, session controls and the status (here), then tabs Fly
  (:mod:`.fly_tab`), Gains (:mod:`.gains_tab`: one slider per declared gain), Scenario
  (:mod:`.scenario_tab`), Tune (:mod:`.tune_tab`, with :mod:`.sweeps_panel`), Logs
  (:mod:`.logs_tab`: A/B references, recordings) and Link (:mod:`.link_tab`).
- Plots panel (docked left): a View choice (3D + plots, light 3D + plots, plots only; here), live
  uPlot charts with the A/B reference overlaid (:mod:`.plots`), and Metrics
  (:mod:`.metrics_panel`: events with their frozen response, A and B side by side).

Each tab module builds its widgets into the container it is handed and is given what it needs
(the GUI, the session, the submit function, ...); none imports this module. What they share is
in :mod:`.widgets`.

Callbacks run on viser's thread pool; they never touch the controller: they hand work to the
session's loop (``Session.submit``), which applies it between two ticks.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import viser

from ..live.session import SPEEDS, Session
from ..sweep.jobs import JobRunner
from .fly_tab import FlyTab
from .gains_tab import GainsTab
from .link_tab import LinkTab
from .logs_tab import LogsTab
from .markup import code, md, text
from .metrics_panel import MetricsPanel
from .plots import LivePlots
from .scenario_tab import ScenarioTab
from .scene import CAMERA_LOOK_AT, CAMERA_POSITION, SceneView
from .tune_tab import TuneTab
from .widgets import submit

log = logging.getLogger(__name__)

FRAME_HZ = 30.0  # the most frames a tab gets a second
ACK_TIMEOUT = 10.0  # s to wait for a page to confirm a frame before sending the next anyway
#: the tab's layout: the 3D view with every detail, a light 3D view for software renderers, or
#: no 3D view at all (the plots fill the page)
VIEWS = ("3D + plots", "light 3D + plots", "plots only")
VIEW_KEY = "tmdc_view"  # browser localStorage: the tab remembers its view across reloads
#: set by the page itself (web/viser-boot.js) when it chose plots only for a software renderer
AUTO_VIEW_KEY = "tmdc_view_auto"
#: a tab that never chose its View steps down one (3D -> light -> plots only) once its frames
#: have each taken longer than SLOW_FRAME_MS to be confirmed by the page for SLOW_FOR_S in a row
#: (at least two frames): its main thread, which every button (KILL too) shares, is busy drawing
SLOW_FRAME_MS, SLOW_FOR_S = 250.0, 2.0
#: hides the 3D canvas of a tab in the plots-only layout (uPlot's canvases are inside .uplot);
#: a hidden canvas is out of view, and viser then renders nothing at all
HIDE_3D = "<style>canvas:not(.uplot canvas){display:none !important}</style>"


class ConsoleUI:
    """All of the browser UI for one :class:`Session`: a :class:`TabView` per connected tab."""

    def __init__(
        self,
        server: viser.ViserServer,
        session: Session,
        jobs: JobRunner | None = None,
        download_link: Callable[[str], str] | None = None,
    ) -> None:
        """``download_link(name)``: the link to recording ``name``'s file that a plain browser
        click may follow (the web server's route, signed in token mode); None: no links."""
        self.server, self.session, self.jobs = server, session, jobs
        self.download_link = download_link
        self.views: dict[int, TabView] = {}
        self._lock = threading.Lock()
        self._running = False
        server.gui.configure_theme(control_width="large", show_share_button=False, brand_color=(40, 90, 160))
        server.gui.set_panel_label("TMDC Console")
        session.on_change(self._on_session_change)
        server.on_client_connect(self._on_connect)
        server.on_client_disconnect(self._on_disconnect)

    def start(self) -> None:
        self._running = True

    def stop(self) -> None:
        self._running = False
        with self._lock:
            views = list(self.views.values())
        for v in views:
            v.stop()

    def _on_connect(self, client: viser.ClientHandle) -> None:
        view = TabView(client, self.session, self.jobs, self.download_link)
        with self._lock:
            self.views[client.client_id] = view
        view.start()

    def _on_disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            view = self.views.pop(client.client_id, None)
        if view is not None:
            view.stop()

    def _on_session_change(self, what: str) -> None:
        """Session changed (loop thread): every tab mirrors it without re-sending."""
        with self._lock:
            views = list(self.views.values())
        for v in views:
            try:
                v.on_session_change(what)
            except Exception:  # a tab that is going away must not disturb the others
                log.exception("tab %s failed to follow %s", v.client.client_id, what)


class TabView:
    """The GUI, 3D scene and plots of one browser tab, and the pump that feeds them."""

    def __init__(
        self,
        client: viser.ClientHandle,
        session: Session,
        jobs: JobRunner | None,
        download_link: Callable[[str], str] | None,
    ) -> None:
        self.download_link = download_link
        self.client, self.gui, self.session, self.jobs = client, client.gui, session, jobs
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._due: dict[str, float] = {}
        self.page_ms: float | None = None  # how long the page took to confirm the last frame
        self.frames = 0
        self.view = self._stored_view()
        self._auto_reason = self._stored(AUTO_VIEW_KEY)
        # a tab whose View the user picked keeps it; the console picks only for the others
        self.view_chosen = self._stored(VIEW_KEY) is not None and self._auto_reason is None
        self._slow_s = 0.0  # s of frames in a row, each slower than SLOW_FRAME_MS
        self._slow_frames = 0
        self.scene = SceneView(client, light=self.view == "light 3D + plots")
        self._last_frame = time.perf_counter()
        self._build_main()
        self._build_plots()
        self._apply_view(initial=True)
        if self._auto_reason is not None and self.view == VIEWS[-1]:
            client.add_notification(
                "View: plots only",
                f"This browser draws WebGL in software ({self._auto_reason[:80]}): a 3D frame would hold up every "
                "button, KILL too. Pick a View to draw the 3D view anyway.",
                color="yellow",
                auto_close_seconds=12.0,
            )
        client.camera.up_direction = (0.0, 0.0, 1.0)
        client.camera.position = CAMERA_POSITION
        client.camera.look_at = CAMERA_LOOK_AT

    # ---- lifecycle ------------------------------------------------------------------------------
    def start(self) -> None:
        self._thread = threading.Thread(target=self._pump, name=f"tmdc-tab-{self.client.client_id}", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()

    def _stored(self, key: str) -> str | None:
        try:
            return self.client.local_storage.get_item(key, timeout=3.0)
        except (RuntimeError, TimeoutError):
            return None

    def _stored_view(self) -> str:
        v = self._stored(VIEW_KEY)
        return v if v in VIEWS else VIEWS[0]

    def _keep_pace(self, took_s: float) -> None:
        """Step the View down when the page cannot keep up, and say so (tabs that chose their View
        are left alone)."""
        if 1000 * took_s > SLOW_FRAME_MS:
            self._slow_s, self._slow_frames = self._slow_s + took_s, self._slow_frames + 1
        else:
            self._slow_s, self._slow_frames = 0.0, 0
        if self.view_chosen or self._slow_s < SLOW_FOR_S or self._slow_frames < 2 or self.view == VIEWS[-1]:
            return
        self._slow_s, self._slow_frames = 0.0, 0
        lighter = VIEWS[VIEWS.index(self.view) + 1]
        self._set_view(lighter)
        self.view_pick.value = lighter  # fires on_update without a client: not taken as the user's pick
        self.client.add_notification(
            f"View: {lighter}",
            f"The page took over {SLOW_FRAME_MS:.0f} ms per frame: the 3D view was slowing every button, KILL too. "
            "Pick a View to choose for yourself.",
            color="yellow",
            auto_close_seconds=12.0,
        )

    def _pump(self) -> None:
        """Frame, wait for the page to confirm it, frame again -- at most FRAME_HZ a second."""
        period = 1.0 / FRAME_HZ
        while not self._stop.is_set():
            t0 = time.perf_counter()
            try:
                self.frame()
                self.client.flush()
                self.client.local_storage.get_item("tmdc_ack", timeout=ACK_TIMEOUT)
            except TimeoutError:
                pass  # a stalled page: send it the next (fresh) frame anyway
            except RuntimeError:
                return  # the tab went away
            except Exception:  # the UI must never stop over one bad frame
                log.exception("UI frame failed")
            took = time.perf_counter() - t0
            self.page_ms = 1000 * took
            self._keep_pace(took)
            self._stop.wait(max(0.0, period - took))

    def _every(self, name: str, seconds: float) -> bool:
        now = time.perf_counter()
        if now >= self._due.get(name, 0.0):
            self._due[name] = now + seconds
            return True
        return False

    def frame(self) -> None:
        """One frame for this tab: scene, plots; status, metrics and logs at lower rates."""
        self.frames += 1
        now = time.perf_counter()
        dt, self._last_frame = now - self._last_frame, now
        st = self.session.scene
        with self.client.atomic():
            if self.view != "plots only":
                self.scene.update(st, dt * self.session.speed)
                if self.scene.follow_clients and self._every("follow", 0.1):
                    self.scene.follow(self.client, st)
            self.plots.update(self.session)
            if self._every("status", 0.2):
                self._refresh_status()
            if self._every("link", 0.33):
                self.link.refresh()
            if self._every("metrics", 0.5):
                self._refresh_metrics()
                self.tune.refresh_steps()
                self.sweeps.refresh_job()
            if self._every("logs", 5.0):
                self.logs.refresh_logs()
                self.sweeps.refresh_results()
                self.gains.refresh_profiles()
            if self._every("review", 1.0):
                self.logs.refresh_review()

    # ---- handing work to the loop, and KILL -------------------------------------------------------
    def _submit(self, ev: Any, fn: Callable[[Session], Any], done: str | None = None) -> None:
        """Queue ``fn(session)`` on the loop; report refusals to the browser that asked."""
        submit(self.session, ev, fn, done)

    def _on_kill(self, ev: Any) -> None:
        """KILL never queues behind the loop: it answers with the loop busy, stuck or restarting."""
        self.session.kill("KILL from the page")
        client = getattr(ev, "client", None)
        if client is not None:
            client.add_notification("Motors off", "", color="green", auto_close_seconds=2.0)

    # ---- main panel ---------------------------------------------------------------------------
    def _build_main(self) -> None:
        gui = self.gui
        gui.main_panel.dock_right()
        # the buttons first, the texts after them: a status that grows (a crash, an alert) moves
        # nothing a user presses in a hurry
        self.kill = gui.add_button(
            "KILL motors", color="red", hint="Motors off at once, in the air too (the vehicle falls); on a link, a forced disarm."
        )
        self.kill.on_click(self._on_kill)
        ctl = gui.add_button_group("Simulation", options=("Pause", "Resume", "Step 0.1 s", "Reset"))
        ctl.on_click(self._on_sim_control)
        self.speed = gui.add_dropdown("Speed", options=tuple(f"x{s:g}" for s in SPEEDS), initial_value=f"x{self.session.speed:g}")
        self.speed.on_update(lambda ev: ev.client and self._submit(ev, lambda s, v=float(ev.target.value[1:]): s.set_speed(v)))
        self.status_md = gui.add_markdown("starting ...")
        self.plant_md = gui.add_markdown("")
        tabs = gui.add_tab_group()
        with tabs.add_tab("Fly", viser.Icon.PLANE):
            self.fly = FlyTab(gui, self.session, self._submit, self.scene)
        with tabs.add_tab("Gains", viser.Icon.ADJUSTMENTS):
            self.gains = GainsTab(gui, self.session, self._submit, self.client)
        with tabs.add_tab("Scenario", viser.Icon.BOLT):
            self.scenario = ScenarioTab(gui, self.session, self._submit)
        with tabs.add_tab("Tune", viser.Icon.CHART_LINE):
            self.tune = TuneTab(gui, self.session, self._submit, self.client, self.jobs)
            self.sweeps = self.tune.sweeps
        with tabs.add_tab("Logs", viser.Icon.FILE_DOWNLOAD):
            self.logs = LogsTab(gui, self.session, self._submit, self.client, self.download_link)
        with tabs.add_tab("Link", viser.Icon.ANTENNA):
            self.link = LinkTab(gui, self.session, self._submit, self.plant_md)

    def _on_sim_control(self, ev: Any) -> None:
        action = ev.target.value
        if action == "Pause":
            self._submit(ev, lambda s: s.pause(True))
        elif action == "Resume":
            self._submit(ev, lambda s: s.pause(False))
        elif action == "Step 0.1 s":
            self._submit(ev, lambda s: s.single_step(0.1))
        elif action == "Reset":
            self._submit(ev, lambda s: s.reset(), "New flight")

    def on_session_change(self, what: str) -> None:
        """Session changed (loop thread): mirror it in this tab's widgets without re-sending."""
        if what in ("gains", "reset"):
            self.gains.sync()
        if what == "preset":
            self.fly.sync_preset()
        if what in ("vehicle", "reset") and self.view != "plots only":
            self.scene.build(self.session.vehicle, self.session.workspace)
        if what == "reference":
            self.logs.refresh_references()

    # ---- plots panel --------------------------------------------------------------------------------
    def _build_plots(self) -> None:
        gui = self.gui
        panel = gui.add_panel()
        panel.dock_left()
        panel.set_width(560)
        self.plots_panel = panel
        with panel.add_tab("Live", viser.Icon.CHART_LINE) as tab:
            self.view_pick = gui.add_dropdown(
                "View",
                options=VIEWS,
                initial_value=self.view,
                order=1,
                hint="light: no shadows or environment light, for a software (CPU) renderer; plots only: no 3D view at all. "
                "This browser remembers it.",
            )
            self.view_pick.on_update(lambda ev: ev.client and self._choose_view(ev.target.value))
            self.window_pick = gui.add_dropdown("Window", options=("10 s", "20 s", "30 s", "60 s"), initial_value="20 s", order=2)
            self.window_pick.on_update(lambda ev: setattr(self.plots, "window", float(ev.target.value.split()[0])))
            self.freeze = gui.add_checkbox("Pause plots", initial_value=False, order=3)
            self.freeze.on_update(lambda ev: setattr(self.plots, "frozen", bool(ev.target.value)))
            self.ab_md = gui.add_markdown("", order=4)
            self.hide_3d = gui.add_html(HIDE_3D, order=5, visible=False)
            self.plots = LivePlots(gui, tab)
        with panel.add_tab("Metrics", viser.Icon.LIST):
            self.metrics = MetricsPanel(gui, self.session, self.ab_md)

    def _choose_view(self, view: str) -> None:
        """The user's pick: kept, and never overridden by the console's own."""
        self.view_chosen = True
        self._auto_reason = None
        with contextlib.suppress(RuntimeError):
            self.client.local_storage.remove_item(AUTO_VIEW_KEY)
        self._set_view(view)

    def _set_view(self, view: str) -> None:
        self.view = view
        try:
            self.client.local_storage.set_item(VIEW_KEY, view)
        except RuntimeError:
            return
        self._apply_view()

    def _apply_view(self, initial: bool = False) -> None:
        plots_only = self.view == "plots only"
        self.hide_3d.visible = plots_only
        self.plots_panel.set_width(1100 if plots_only else 560)
        if plots_only:
            self.scene.clear()
        else:
            self.scene.light = self.view == "light 3D + plots"
            self.scene._built_for = None  # noqa: SLF001 - rebuild in the chosen detail
            self.scene.build(self.session.vehicle, self.session.workspace)

    def _refresh_status(self) -> None:
        st = self.session.status
        flag = f" — **CRASH: {text(st.crash)}** (Reset to fly again)" if st.crash else ""
        if st.alert:
            flag += f"\n\n⚠ **{text(st.alert)}**"
        pause = " ⏸ paused" if st.paused else ""
        clock = (
            f"**flight {st.flight_t:.1f} s** · sim clock {st.t:.1f} s"
            if st.flight_t is not None
            else f"**not armed** · sim clock {st.t:.1f} s"
        )
        payloads = ", ".join(text(p) for p in st.payloads) or "none"
        conditions = f" · seed {st.seed} · battery {st.battery:.0%}" if st.seed is not None and st.battery is not None else ""
        self.status_md.content = md(
            f"{clock} (x{st.speed:g}){pause} · **{text(st.flight)}** · {code(st.preset)} · "
            f"{text(st.vehicle)} · {text(st.scenario)}\n\n"
            f"z = {st.z:.3f} m · motors **{text(st.motors)}**, thrust {st.thrust:.1f} % · "
            f"payloads: {payloads}{conditions}{flag}"
        )

    def _refresh_metrics(self) -> None:
        """Metrics, the Scenario tab's event list, then A/B."""
        self.metrics.refresh()
        self.scenario.refresh_events()
        self.metrics.refresh_ab()


__all__ = ["VIEWS", "ConsoleUI", "TabView"]

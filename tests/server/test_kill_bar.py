"""KILL that does not wait for the 3D view, in a real headless Chromium (a software renderer, as
on a laptop without a GPU driver or a remote desktop):

- the top bar's KILL fires on pointerdown (the button still held), by Ctrl+Shift+K with the
  focus inside the console's frame, and by Enter on the focused button;
- a tab that never chose a View starts with plots only on a software renderer and says why;
- a tab whose frames fall behind (2 s of them) steps its View down by itself and says so, while a View the
  user picked is kept.
Latencies are printed by ``tests/benchmarks/bench_kill_click.py``, not asserted here.
"""

from __future__ import annotations

import contextlib
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
import uvicorn

from tmdc_console.assembly import ConsoleConfig, create_app

from .browser import ARGS, CHROMIUM, VIEW_STORAGE_KEY
from .test_browser import api, free_port, wait_for

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def console() -> Iterator[str]:
    root = Path(tempfile.mkdtemp())
    cfg = ConsoleConfig(logs_dir=root / "logs", profiles_dir=root / "p", record=False, speed=2.0)
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(create_app(cfg), host="127.0.0.1", port=port, log_level="warning"))
    th = threading.Thread(target=server.run, daemon=True)
    th.start()
    wait_for(lambda: server.started, 60, "the console to start")
    yield f"http://127.0.0.1:{port}"
    server.should_exit = True
    th.join(timeout=15)


@contextlib.contextmanager
def tab(base: str, init: str = "") -> Iterator[object]:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            tempfile.mkdtemp(), executable_path=CHROMIUM, args=ARGS, viewport={"width": 1400, "height": 900}
        )
        try:
            if init:
                ctx.add_init_script(init)
            page = ctx.new_page()
            page.set_default_timeout(90_000)
            page.goto(base + "/")
            page.frame_locator("#console").get_by_role("button", name="KILL motors").wait_for()
            yield page
        finally:
            ctx.close()


#: an element's box on the page (CSS px)
BOX = "e => { const r = e.getBoundingClientRect(); return [r.left, r.top, r.right, r.bottom]; }"
BOXES = f"es => es.map({BOX})"
#: the panel's buttons a user reaches for after a KILL or a crash
PANEL_BUTTONS = ("KILL motors", "Pause", "Reset")


def overlap(a: list[float], b: list[float]) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def flying(base: str) -> None:
    api(base, "/api/session/reset", {})
    api(base, "/api/flight/takeoff", {"z": 1.0})
    wait_for(lambda: api(base, "/api/session")["z"] > 0.2, 60, "the vehicle to climb")


def motors_off(base: str) -> bool:
    s = api(base, "/api/session")
    return s["armed"] is False and s["killed"] is not None


def test_the_top_bar_kill_fires_on_press_on_the_shortcut_and_on_enter(console):
    base = console
    with tab(base) as page:
        flying(base)
        before = [
            page.frame_locator("#console").get_by_role("button", name=n).first.evaluate(f"e => ({BOX})(e)") for n in PANEL_BUTTONS
        ]
        box = page.locator("#kill").bounding_box()
        page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        page.mouse.down()  # pressed, not released: a click would still be waiting
        wait_for(lambda: motors_off(base), 10, "KILL on pointerdown")
        page.mouse.up()

        # the panel's alert appeared (KILLED ...): what a user presses next did not move
        frame = page.frame_locator("#console")
        frame.get_by_text("motors off").first.wait_for(timeout=10_000)
        assert [frame.get_by_role("button", name=n).first.evaluate(f"e => ({BOX})(e)") for n in PANEL_BUTTONS] == before

        flying(base)
        frame.get_by_role("button", name="Take off").focus()  # the focus inside the console's frame
        page.keyboard.press("Control+Shift+K")
        wait_for(lambda: motors_off(base), 10, "KILL on Ctrl+Shift+K from inside the frame")

        flying(base)
        page.locator("#kill").focus()
        page.keyboard.press("Enter")
        wait_for(lambda: motors_off(base), 10, "KILL on Enter")


def test_a_software_renderer_starts_with_plots_only_and_says_why(console):
    with tab(console) as page:
        stored = page.evaluate(f"() => localStorage.getItem({VIEW_STORAGE_KEY!r})")
        assert stored == "plots only"
        frame = page.frame_locator("#console")
        frame.get_by_text("draws WebGL in software").first.wait_for(timeout=30_000)
        assert frame.locator("canvas:not(.uplot canvas)").evaluate_all("cs => cs.every(c => c.offsetParent === null)")
        # the toasts (ours, and viser's own about software WebGL) cover nothing pressed in a hurry
        toasts = frame.locator(".mantine-Notification-root").evaluate_all(BOXES)
        assert toasts, "no toast shown"
        pressed = [
            frame.get_by_role("button", name=name).first.evaluate(f"e => ({BOX})(e)")
            for name in ("KILL motors", "Pause", "Reset")
        ]
        pressed.append(frame.get_by_text("sim clock").first.evaluate(f"e => ({BOX})(e)"))  # the status line
        assert not [(t, b) for t in toasts for b in pressed if overlap(t, b)], (toasts, pressed)
        panel_left = min(b[0] for b in pressed)
        assert all(t[2] < panel_left for t in toasts), (toasts, panel_left)  # nor any slider below them


def test_frames_that_fall_behind_step_the_view_down_but_a_chosen_view_is_kept(console):
    # a tab the console chose a View for (as on a GPU that turns out slow), then throttled 8x
    auto = f"localStorage.setItem({VIEW_STORAGE_KEY!r}, '3D + plots'); localStorage.setItem('viser-user:tmdc_view_auto', 'test')"
    with tab(console, auto) as page:
        page.context.new_cdp_session(page).send("Emulation.setCPUThrottlingRate", {"rate": 8})
        frame = page.frame_locator("#console")
        frame.get_by_text("ms per frame").first.wait_for(timeout=60_000)
        wait_for(lambda: page.evaluate(f"() => localStorage.getItem({VIEW_STORAGE_KEY!r})") != "3D + plots", 30, "a lighter View")
    # the same throttle on a tab whose user picked the 3D view: kept
    chosen = f"localStorage.setItem({VIEW_STORAGE_KEY!r}, '3D + plots')"
    with tab(console, chosen) as page:
        page.context.new_cdp_session(page).send("Emulation.setCPUThrottlingRate", {"rate": 8})
        page.wait_for_timeout(8_000)  # four times what steps an unchosen View down
        assert page.evaluate(f"() => localStorage.getItem({VIEW_STORAGE_KEY!r})") == "3D + plots"
        assert page.frame_locator("#console").get_by_text("ms per frame").count() == 0

"""A slow browser keeps up: Chromium with its CPU throttled 4x (DevTools'
Emulation.setCPUThrottlingRate) in the plots-only layout, with software WebGL, on a machine
that is busy with other work. The newest sample the page has plotted (read back from its
charts) stays within 2 s of the sim clock, and a click is dispatched promptly. The same figure
with the 3D view on is printed beside it (not asserted: a CPU renderer is as slow as it is)."""

from __future__ import annotations

import statistics
import tempfile
import time

import pytest

from .browser import ARGS, CHROMIUM, PLOTTED_JS, VIEW_STORAGE_KEY
from .test_browser import ARTIFACTS, api, served, wait_for

pytestmark = pytest.mark.browser

SECONDS = 20.0


def lag_samples(page, base: str, seconds: float) -> list[float]:
    """Flight time on the server minus the newest flight time the page has plotted, sampled."""
    out = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        plotted = page.evaluate(PLOTTED_JS)
        now = api(base, "/api/session")["flight_t"]
        xs = [p["x_last"] for p in plotted if p["x_last"] is not None]
        if xs and now is not None:
            out.append(now - max(xs))
        page.wait_for_timeout(500)
    return out


def measure(p, base: str, view: str, throttle: float) -> dict:
    ctx = p.chromium.launch_persistent_context(
        tempfile.mkdtemp(), executable_path=CHROMIUM, args=ARGS, viewport={"width": 1600, "height": 1000}
    )
    try:
        ctx.add_init_script(f"localStorage.setItem({VIEW_STORAGE_KEY!r}, {view!r})")
        page = ctx.new_page()
        page.goto(base + "/viser/")
        page.get_by_role("tab", name="Gains").wait_for(timeout=120_000)
        cdp = ctx.new_cdp_session(page)
        cdp.send("Emulation.setCPUThrottlingRate", {"rate": throttle})
        wait_for(lambda: page.evaluate(PLOTTED_JS), 60, "the plots")
        page.wait_for_timeout(3000)  # settle
        lags = lag_samples(page, base, SECONDS)
        t0 = time.monotonic()
        page.get_by_role("tab", name="Scenario").click(timeout=60_000)
        page.get_by_role("button", name="Push 15 N").wait_for(timeout=60_000)
        click_s = time.monotonic() - t0
        page.screenshot(path=str(ARTIFACTS / f"slow_{view.replace(' ', '_').replace('+', 'and')}.png"), timeout=120_000)
        return {"view": view, "lags": lags, "click_s": click_s}
    finally:
        ctx.close()


@pytest.fixture(scope="module")
def console_x1(tmp_path_factory):
    with served(tmp_path_factory.mktemp("slow"), speed="1") as base:
        yield base


def test_a_4x_throttled_browser_keeps_its_plots_within_2_s_of_the_sim_clock(console_x1):
    from playwright.sync_api import sync_playwright

    base = console_x1
    ARTIFACTS.mkdir(exist_ok=True)
    api(base, "/api/session/reset", {})
    api(base, "/api/flight/takeoff", {"z": 0.5})
    wait_for(lambda: api(base, "/api/session")["flight"] == "flying", 90, "the hover")
    with sync_playwright() as p:
        plots_only = measure(p, base, "plots only", 4.0)
        with_3d = measure(p, base, "3D + plots", 4.0)
    for r in (plots_only, with_3d):
        lags = r["lags"]
        print(
            f"\n4x CPU throttle, {r['view']}: newest plotted sample behind the sim clock median {statistics.median(lags):.2f} s, "
            f"max {max(lags):.2f} s over {len(lags)} samples; a tab click took {r['click_s']:.2f} s"
        )
    assert len(plots_only["lags"]) >= 10
    assert max(plots_only["lags"]) < 2.0, plots_only["lags"]
    assert plots_only["click_s"] < 10.0

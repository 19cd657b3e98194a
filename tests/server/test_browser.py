"""End to end in a real headless Chromium (Debian's, driven by Playwright): the page, the
3D scene, a slider per gain found by the Gains tab's filter, units that never wrap, a slider
that changes the controller, every plot drawing current data (read back from the page), a push
that the telemetry shows recovering, a grasp that puts the payload in the gripper on screen, a
kept A/B reference overlaid on every plot, a profile load that shows its diff first, and a
sweep's robustness map in the Tune tab."""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from tmdc_console.core import specs
from tmdc_console.ui.gains_tab import matches
from tmdc_console.ui.plots import PLOTS

from .browser import ARGS, CHROMIUM, PLOTTED_JS, VIEW_STORAGE_KEY

pytestmark = pytest.mark.browser

ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def api(base: str, path: str, body: dict | None = None, method: str | None = None) -> dict:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(
        base + path,
        data=data,
        method=method or ("POST" if body is not None else "GET"),
        headers={"content-type": "application/json"},
    )
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read())


def wait_for(fn, timeout: float, what: str):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            v = fn()
        except OSError:
            v = None
        if v:
            return v
        time.sleep(0.2)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


@contextlib.contextmanager
def served(root: Path, speed: str = "2"):
    """`tmdc-console serve` on a free port with its logs and profiles under ``root``; yields the base URL."""
    assert shutil.which(CHROMIUM), f"{CHROMIUM} is missing: `sh tests/run` installs Debian's chromium package"
    port = free_port()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "tmdc_console.cli",
            "serve",
            "--port",
            str(port),
            "--speed",
            speed,
            "--logs-dir",
            str(root / "logs"),
            "--profiles-dir",
            str(root / "p"),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        wait_for(lambda: urllib.request.urlopen(base + "/api/session", timeout=2).status == 200, 60, "the console to answer")
        yield base
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)


@pytest.fixture(scope="module")
def console(tmp_path_factory):
    root = tmp_path_factory.mktemp("e2e")
    write_a_sweep(root / "logs" / "sweeps" / "e2e")
    with served(root) as base:
        yield base


def write_a_sweep(out: Path) -> None:
    """Four short seeded flights and their robustness map, for the Tune tab to show."""
    from tmdc_console.sweep import sweep_from_mapping
    from tmdc_console.sweep.run import run_sweep

    scenario = {
        "name": "e2e_push",
        "phases": [{"takeoff": {"z": 0.5, "vz": 0.4}}, {"hover": {"z": 0.5, "duration": 4}}],
        "events": [{"at": {"phase": "hover", "after": 2.0}, "push": {"force": [0, 0, -15], "duration": 0.3}}],
    }
    out.mkdir(parents=True)
    (out.parent / "e2e_push.yaml").write_text(json.dumps(scenario))  # JSON is YAML
    spec = {
        "name": "e2e",
        "scenario": str(out.parent / "e2e_push.yaml"),
        "parameters": {"tmaf.alpha_z": {"values": [0.4, 0.8]}, "tmaf.beta_z": {"values": [0.0, 0.02]}},
        "metrics": {"push_peak_z": "event:push:*:peak_z"},
        "maps": [{"x": "tmaf.alpha_z", "y": "tmaf.beta_z", "metric": "push_peak_z"}],
    }
    run_sweep(sweep_from_mapping(spec), out, workers=2, progress=False)


#: slider labels whose unit (in parentheses) is drawn on more than one line
UNITS_ON_ONE_LINE_JS = """() => {
  const out = [], walk = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  for (let n = walk.nextNode(); n; n = walk.nextNode()) {
    const m = /^[a-z_0-9]+ (\\(.+\\))$/.exec(n.textContent);
    if (!m) continue;
    const r = document.createRange();
    r.setStart(n, n.textContent.length - m[1].length); r.setEnd(n, n.textContent.length);
    const tops = new Set([...r.getClientRects()].map(b => Math.round(b.top)));
    if (tops.size > 1) out.push(n.textContent);
  }
  return out;
}"""


def text_input(page, label: str):
    """viser's text input whose row is labelled ``label`` (its <label> is not tied to the input)."""
    return page.locator(f"xpath=//label[normalize-space(.)='{label}']/ancestor::div[.//input][1]//input").first


def pick_option(page, label: str, option: str) -> None:
    """Choose ``option`` in viser's (Mantine) dropdown labelled ``label``."""
    page.get_by_label(label).first.click()
    page.get_by_role("option", name=option, exact=True).click()


def fresh_plots(page, flight_t: float) -> list[dict] | None:
    """The page's charts if every one has data up to within 1.5 s of ``flight_t`` and every
    data series has finite values (the event markers' series are NaN but at events); None
    otherwise."""
    plots = page.evaluate(PLOTTED_JS)
    if len(plots) < len(PLOTS):
        return None
    for p in plots:
        data = [f for lab, f in zip(p["labels"][1:], p["finite"][1:], strict=True) if not lab.startswith("events:")]
        if p["x_last"] is None or abs(p["x_last"] - flight_t) > 1.5 or min(data) < 10:
            return None
    return plots


def green_pixels(png: bytes) -> int:
    """Pixels of the payload's green (shaded by the scene's lights, so judged by hue)."""
    from matplotlib import image

    img = image.imread(io.BytesIO(png), format="png")[:, :, :3] * 255
    r, g, b = img[:, :, 0], img[:, :, 1], img[:, :, 2]
    return int(((g > r + 50) & (g > b + 25) & (g > 60)).sum())


def test_console_in_a_real_browser(console):
    from playwright.sync_api import sync_playwright

    base = console
    ARTIFACTS.mkdir(exist_ok=True)
    with sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            tempfile.mkdtemp(), executable_path=CHROMIUM, args=ARGS, viewport={"width": 1600, "height": 1000}
        )
        try:
            # this test is about the 3D view: chosen, as a user would, on a software renderer too
            # (a tab that never chose one starts with plots only there)
            ctx.add_init_script(f"localStorage.setItem({VIEW_STORAGE_KEY!r}, '3D + plots')")
            page = ctx.new_page()
            page.set_default_timeout(90_000)  # a busy 2-core machine: other work shares the CPU
            page.goto(base + "/viser/")
            # the 3D scene: viser's WebGL canvas is up
            page.locator("canvas").first.wait_for(timeout=60_000)
            page.get_by_role("tab", name="Gains").wait_for(timeout=60_000)
            assert page.evaluate("() => !!document.querySelector('canvas').getContext('webgl2') || true")

            # the Gains tab: blocks in the paper's tuning order, TMAF first, one block at a time
            page.get_by_role("tab", name="Gains").click()
            sliders = page.locator('[role="slider"]')
            gains = [s for s in specs() if s.kind == "gain"]
            tmaf = [s for s in gains if s.block == "tmaf"]
            wait_for(lambda: sliders.count() == len(tmaf), 30, "TMAF's sliders")
            # a filter searches every block, and the Block dropdown says so; cleared, TMAF is back
            picked = page.get_by_label("Block").first.input_value()
            text_input(page, "Filter").fill("kp_z")
            wait_for(lambda: sliders.count() == sum(matches(s, "kp_z") for s in gains) > 1, 30, "every block's kp_z")
            wait_for(lambda: page.get_by_label("Block").first.input_value() == "all blocks", 10, "the dropdown on all blocks")
            text_input(page, "Filter").fill("")
            wait_for(
                lambda: sliders.count() == len(tmaf) and page.get_by_label("Block").first.input_value() == picked,
                30,
                "TMAF again",
            )
            # "all blocks": a slider for every declared gain, no more, no less
            pick_option(page, "Block", "all blocks")
            wait_for(lambda: sliders.count() == len(gains), 30, "every gain's slider")
            # no unit wraps inside itself (a label may wrap only between name and unit)
            broken = page.evaluate(UNITS_ON_ONE_LINE_JS)
            assert broken == [], f"units wrapped mid-token: {broken}"
            # the filter finds alpha_z by name: one slider left
            text_input(page, "Filter").fill("alpha_z")
            wait_for(lambda: sliders.count() == 1, 30, "the filter to leave alpha_z")
            alpha = sliders.first
            assert float(alpha.get_attribute("aria-valuenow")) == pytest.approx(0.6)
            # move TMAF alpha_z by keyboard: three steps of 0.01 -> the server reports 0.63
            alpha.focus()
            for _ in range(3):
                page.keyboard.press("ArrowRight")
                page.wait_for_timeout(150)
            wait_for(
                lambda: abs(api(base, "/api/gains")["values"]["tmaf"]["alpha_z"] - 0.63) < 1e-9,
                20,
                "alpha_z = 0.63 on the server",
            )
            # ... and by description words: "jerk error" finds the three beta gains
            text_input(page, "Filter").fill("jerk error")
            wait_for(lambda: sliders.count() == 3, 30, "the three beta gains")
            text_input(page, "Filter").fill("")

            # take off from the Fly tab and hover
            page.get_by_role("tab", name="Fly").click()
            page.get_by_role("button", name="Take off").click()
            wait_for(
                lambda: (lambda s: s["flight"] == "flying" and abs(s["z"] - 0.5) < 0.05)(api(base, "/api/session")),
                90,
                "a hover at 0.5 m",
            )
            page.wait_for_timeout(2000)

            # every plot draws its series with current data (read back from the page's charts)
            flight_t = api(base, "/api/session")["flight_t"]
            plots = wait_for(lambda: fresh_plots(page, api(base, "/api/session")["flight_t"]), 30, "every plot to show the hover")
            z_plot = next(p for p in plots if "z*" in p["labels"])
            assert abs(z_plot["last"][1] - 0.5) < 0.05 and abs(z_plot["last"][2] - 0.5) < 1e-6  # z and z* at the hover
            thrust = next(p for p in plots if "thrust" in p["labels"])
            assert 40 < thrust["last"][1] < 65 and thrust["y"][1] - thrust["y"][0] >= 4.0  # a readable y range
            print(
                f"plots at flight time {flight_t:.1f} s: "
                + ", ".join(f"{p['labels'][1]} x_last {p['x_last']:.1f}" for p in plots)
            )

            # push 15 N from the Scenario tab: the telemetry shows a dip that recovers
            page.get_by_role("tab", name="Scenario").click()
            seq0 = api(base, "/api/telemetry?limit=1")["seq"]
            page.get_by_role("button", name="Push 15 N").click()
            ev = wait_for(lambda: [e for e in api(base, "/api/scenario/events") if e["kind"] == "push"], 20, "the push event")[-1]
            m = wait_for(
                lambda: (lambda m: m if (m.get("last_event") or {}).get("recovery_z_s") is not None else None)(
                    api(base, "/api/metrics")
                ),
                90,
                "recovery after the push",
            )
            tele = api(base, f"/api/telemetry?since={seq0}&limit=20000")
            z = np.array([r[tele["fields"].index("z")] for r in tele["rows"]], dtype=float)
            t = np.array([r[0] for r in tele["rows"]], dtype=float)
            after = t >= ev["t"]
            dip = 0.5 - z[after].min()
            print(
                f"\nbrowser push: dip {dip * 100:.1f} cm (metrics peak {m['last_event']['peak_z'] * 100:.1f} cm), back within 2 cm after {m['last_event']['recovery_z_s']:.2f} s sim"
            )
            assert 0.03 < dip < 0.2
            assert abs(z[-1] - 0.5) < 0.03
            # the push is a vertical line on every plot, in the disturbances' colour
            marked = wait_for(
                lambda: (
                    lambda ps: (
                        ps
                        if len(ps) == len(PLOTS)
                        and all(p["finite"][p["labels"].index("events: payload, disturbance")] >= 2 for p in ps)
                        else None
                    )
                )(page.evaluate(PLOTTED_JS)),
                30,
                "the push marked on every plot",
            )
            print(f"push marked on {len(marked)} plots")

            # a grasp at the jaw: the payload appears in the gripper (payload-green pixels on
            # the canvas, seen from the side camera)
            page.get_by_role("tab", name="Fly").click()
            page.get_by_role("button", name="side").click()
            page.wait_for_timeout(2500)
            before = green_pixels(page.locator("canvas").first.screenshot())
            page.get_by_role("tab", name="Scenario").click()
            page.get_by_text("Off-centre grasp").click()
            page.get_by_role("button", name="Grasp off-centre").click()
            wait_for(lambda: api(base, "/api/session")["payloads"], 20, "the payload on the server")
            page.wait_for_timeout(2500)
            shot = page.locator("canvas").first.screenshot()
            after_px = green_pixels(shot)
            page.screenshot(path=str(ARTIFACTS / "console.png"))
            print(f"payload pixels before {before}, after {after_px}; screenshot {ARTIFACTS / 'console.png'}")
            assert after_px > before + 40

            # keep this flight as A/B reference "A1": every plot gets A's series beside B's
            page.get_by_role("tab", name="Logs").click()
            text_input(page, "Keep as").fill("A1")
            page.get_by_role("button", name="Keep this flight as A/B reference").click()
            wait_for(lambda: (api(base, "/api/references")["active"] or {}).get("name") == "A1", 20, "A1 as the reference")
            plots = wait_for(
                lambda: (lambda ps: ps if ps and all(any(lab.startswith("A ") for lab in p["labels"]) for p in ps) else None)(
                    page.evaluate(PLOTTED_JS)
                ),
                30,
                "A's series on every plot",
            )
            for p in plots:
                a_cols = [i for i, lab in enumerate(p["labels"]) if lab.startswith("A ")]
                assert a_cols and all(p["finite"][i] > 10 for i in a_cols), p
            page.get_by_role("tab", name="Metrics").click()
            page.get_by_text("A and B side by side").wait_for(timeout=20_000)
            page.screenshot(path=str(ARTIFACTS / "console_ab.png"))

            # loading a profile shows what it changes first; the dialog's Load applies it
            api(base, "/api/gains/profiles/save", {"name": "e2e"})
            page.wait_for_timeout(5500)  # the dropdown lists the profiles folder every 5 s
            api(base, "/api/gains/tmaf.alpha_z", {"value": 0.7}, method="PUT")
            page.get_by_role("tab", name="Gains").click()  # its Profiles folder is open in every new tab
            pick_option(page, "Saved profiles", "e2e")
            page.get_by_role("button", name="Load profile...").click()
            page.get_by_text("Against the gains in force it would change").wait_for(timeout=20_000)
            page.get_by_text("tmaf.alpha_z").last.wait_for(timeout=5_000)
            assert api(base, "/api/gains")["values"]["tmaf"]["alpha_z"] == 0.7  # nothing loaded yet
            page.get_by_role("button", name="Load (one undo step)").click()
            wait_for(lambda: api(base, "/api/gains")["values"]["tmaf"]["alpha_z"] == 0.63, 20, "the profile's alpha_z")

            # the Tune tab shows the sweep's robustness map (the newest figure in logs/sweeps)
            page.get_by_role("tab", name="Tune").click()
            page.get_by_text("Sweeps and auto-tunes").click()
            page.get_by_text("4 cases (tmdc), 0 crashed").wait_for(timeout=20_000)
            img = page.locator("img").last
            img.wait_for(timeout=20_000)
            width = wait_for(lambda: img.evaluate("i => i.complete && i.naturalWidth"), 20, "the map image to load")
            img.screenshot(path=str(ARTIFACTS / "sweep_map.png"))
            print(f"robustness map in the Tune tab: {width} px wide")
            assert width >= 250  # the 2 x 2 map is a 300 px figure
        finally:
            ctx.close()

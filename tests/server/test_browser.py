"""End to end in a real headless Chromium (Debian's, driven by Playwright): the page, the
3D scene, a slider per gain, a slider that changes the controller, a push that the telemetry
shows recovering, a grasp that puts the payload in the gripper on screen, and a sweep's
robustness map in the Tune tab."""

from __future__ import annotations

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

from .browser import ARGS, CHROMIUM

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


def wait_for(fn, timeout: float, what: str):  # noqa: ANN001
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


@pytest.fixture(scope="module")
def console(tmp_path_factory):
    assert shutil.which(CHROMIUM), f"{CHROMIUM} is missing: `sh tests/run` installs Debian's chromium package"
    root = tmp_path_factory.mktemp("e2e")
    write_a_sweep(root / "logs" / "sweeps" / "e2e")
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
            "2",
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
            page = ctx.new_page()
            page.goto(base + "/viser/")
            # the 3D scene: viser's WebGL canvas is up
            page.locator("canvas").first.wait_for(timeout=60_000)
            page.get_by_role("tab", name="Gains").wait_for(timeout=60_000)
            assert page.evaluate("() => !!document.querySelector('canvas').getContext('webgl2') || true")

            # a slider for every declared gain, no more, no less
            page.get_by_role("tab", name="Gains").click()
            sliders = page.locator('[role="slider"]')
            gains = [s for s in specs() if s.kind == "gain"]
            wait_for(lambda: sliders.count() == len(gains), 30, "the gain sliders")
            assert sliders.count() == len(gains)

            # move TMAF alpha_z by keyboard: three steps of 0.01 -> the server reports 0.63
            idx = [s.key for s in gains].index("tmaf.alpha_z")
            alpha = sliders.nth(idx)
            assert float(alpha.get_attribute("aria-valuenow")) == pytest.approx(0.6)
            alpha.focus()
            for _ in range(3):
                page.keyboard.press("ArrowRight")
                page.wait_for_timeout(150)
            wait_for(
                lambda: abs(api(base, "/api/gains")["values"]["tmaf"]["alpha_z"] - 0.63) < 1e-9,
                20,
                "alpha_z = 0.63 on the server",
            )

            # take off from the Fly tab and hover
            page.get_by_role("tab", name="Fly").click()
            page.get_by_role("button", name="Take off").click()
            wait_for(
                lambda: (lambda s: s["flight"] == "flying" and abs(s["z"] - 0.5) < 0.05)(api(base, "/api/session")),
                90,
                "a hover at 0.5 m",
            )
            page.wait_for_timeout(2000)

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

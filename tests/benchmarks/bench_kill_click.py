"""KILL and other buttons, press to server, in headless Chromium (software WebGL, as on a
machine without a GPU driver), with the CPU as it is and throttled 4x.

    python tests/benchmarks/bench_kill_click.py [--presses 5] [--throttles 1 4]

Starts `tmdc-console serve` at x1 on a free port, flies, then per View (plots only, 3D + plots)
and throttle: presses the top bar's KILL (fires on pointerdown), the panel's KILL (a viser
button: fires on click, through viser's websocket) and Pause. The time runs from the moment
the press is sent to the browser (a press that waits for a busy page's main thread counts) to
the server's wall clock when the command ran (KILL's record in /api/session; Pause: the moment
/api/session says paused, an upper bound), same machine, same
clock. Targets (issue): KILL under 100 ms, every other button under 300 ms. Printed, never
asserted: these machines are shared.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from tests.server.browser import ARGS, CHROMIUM, VIEW_STORAGE_KEY
from tests.server.test_browser import served, wait_for

#: the page's press times: the top bar's own button, and any pointerdown inside the frame
PRESS_JS = """() => {
  window.__press = [];
  document.getElementById('kill').addEventListener('pointerdown', () => window.__press.push(Date.now()), true);
  document.getElementById('console').contentWindow.addEventListener('pointerdown', () => window.__press.push(Date.now()), true);
}"""


def api(base: str, path: str, body: dict | None = None) -> dict:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(
        base + path, data=data, headers={"content-type": "application/json"}, method="POST" if data else "GET"
    )
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read())


def fly(base: str) -> None:
    api(base, "/api/session/resume", {})
    api(base, "/api/session/reset", {})
    api(base, "/api/flight/takeoff", {"z": 1.0})
    wait_for(lambda: api(base, "/api/session")["z"] > 0.2, 60, "the vehicle to climb")


def press(page, locator) -> tuple[float, float]:
    """Mouse down and up on ``locator``; returns (wall clock when the press was sent to the
    browser, the page's Date.now() when its handler saw it), ms. The first includes the time
    the press waited for a busy page's main thread."""
    page.evaluate("() => { window.__press = []; }")
    box = locator.bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    sent = time.time() * 1000
    page.mouse.down()
    page.mouse.up()
    wait_for(lambda: page.evaluate("() => window.__press.length"), 30, "the press to reach the page")
    return sent, page.evaluate("() => window.__press[0]")


def measure(base: str, view: str, throttle: float, presses: int) -> dict[str, list[float]]:
    from playwright.sync_api import sync_playwright

    out: dict[str, list[float]] = {"top bar KILL": [], "panel KILL": [], "panel Pause": []}
    with sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            tempfile.mkdtemp(), executable_path=CHROMIUM, args=ARGS, viewport={"width": 1600, "height": 1000}
        )
        try:
            ctx.add_init_script(f"localStorage.setItem({VIEW_STORAGE_KEY!r}, {view!r})")
            page = ctx.new_page()
            page.set_default_timeout(120_000)
            page.goto(base + "/")
            frame = page.frame_locator("#console")
            panel_kill = frame.get_by_role("button", name="KILL motors")
            panel_kill.wait_for()
            time.sleep(3.0)
            for close in frame.locator("button.mantine-Notification-closeButton").all():
                close.click()  # viser's toasts sit over the panel's top buttons
            page.evaluate(PRESS_JS)
            if throttle > 1:
                page.context.new_cdp_session(page).send("Emulation.setCPUThrottlingRate", {"rate": throttle})
            for _ in range(presses):
                for name, target in (("top bar KILL", page.locator("#kill")), ("panel KILL", panel_kill)):
                    fly(base)
                    before = (api(base, "/api/session")["killed"] or {}).get("wall")
                    t0, _ = press(page, target)
                    killed = wait_for(
                        lambda b=before: (k := api(base, "/api/session")["killed"]) and k["wall"] != b and k, 60, name
                    )
                    out[name].append(killed["wall"] * 1000 - t0)
                api(base, "/api/session/resume", {})
                t0, _ = press(page, frame.get_by_role("button", name="Pause"))
                wait_for(lambda: api(base, "/api/session")["paused"], 60, "Pause")
                out["panel Pause"].append(time.time() * 1000 - t0)
                api(base, "/api/session/resume", {})
        finally:
            ctx.close()
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--presses", type=int, default=5)
    ap.add_argument("--throttles", type=float, nargs="+", default=[1.0, 4.0])
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as root, served(Path(root), speed="1") as base:
        for view in ("plots only", "3D + plots"):
            for throttle in args.throttles:
                res = measure(base, view, throttle, args.presses)
                for name, ms in res.items():
                    rows.append((view, throttle, name, statistics.median(ms), max(ms)))
                    print(
                        f"{view:12s} x{throttle:g} {name:13s} median {statistics.median(ms):7.0f} ms  max {max(ms):7.0f} ms",
                        flush=True,
                    )
    print("\n| View | CPU | button | median (ms) | max (ms) |\n|---|---|---|---|---|")
    for view, throttle, name, med, mx in rows:
        print(f"| {view} | x{throttle:g} | {name} | {med:.0f} | {mx:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Console performance: slider-to-controller latency, telemetry and plot rates reaching the
browser, and the loop's pacing error -- with one browser tab, then with three more clients.

    python tests/benchmarks/bench_console.py [--presses 20]

Starts `tmdc-console serve` at x1 on a free port, hovers, then:
- latency: a slider moved by keyboard in headless Chromium (Date.now() at the key press) to the
  first controller tick that uses the new value (the session stamps that tick, same clock);
- plots: uPlot redraws per second in the page (counted by hooking the chart canvases);
- telemetry: rows and messages per second on /api/telemetry/ws for each raw websocket client;
- pacing: the loop's tick error against the wall clock (median, p95), from /api/session.
Targets (issue): latency < 100 ms, plots >= 30 Hz, pacing error < 1 ms median.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request

import websockets

CHROMIUM = "/usr/bin/chromium"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
]
FPS = """() => new Promise(done => { let n = 0; const t0 = performance.now();
  const f = () => { n++; if (performance.now() - t0 < 2000) requestAnimationFrame(f); else done(n / 2); };
  requestAnimationFrame(f); })"""


VISER_FRAMES: list[int] = []  # one entry per websocket frame the page receives from viser


def api(base: str, path: str, body: dict | None = None) -> dict:
    req = urllib.request.Request(
        base + path,
        data=None if body is None else json.dumps(body).encode(),
        method="POST" if body is not None else "GET",
        headers={"content-type": "application/json"},
    )
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read())


class WsClient(threading.Thread):
    """A raw telemetry websocket client counting what it receives."""

    def __init__(self, url: str) -> None:
        super().__init__(daemon=True)
        self.url, self.rows, self.msgs, self.stop = url, 0, 0, threading.Event()

    def run(self) -> None:
        try:
            asyncio.run(self._main())
        except websockets.ConnectionClosed:
            pass  # the server stopped at the end of the benchmark

    async def _main(self) -> None:
        async with websockets.connect(self.url, max_size=None) as ws:
            await ws.recv()
            while not self.stop.is_set():
                msg = json.loads(await ws.recv())
                self.msgs += 1
                self.rows += len(msg.get("rows", []))


def measure(page, base: str, presses: int, seconds: float, clients: list[WsClient]) -> dict:
    # frames the page renders, viser messages reaching it, telemetry rows, over a quiet window
    frames0 = len(VISER_FRAMES)
    r0 = [(c.rows, c.msgs) for c in clients]
    page.wait_for_timeout(int(seconds * 1000))
    frames = page.evaluate(FPS)
    viser_msgs = len(VISER_FRAMES) - frames0
    ws_rates = [((c.rows - a) / seconds, (c.msgs - b) / seconds) for c, (a, b) in zip(clients, r0, strict=True)]
    # slider latency: ArrowRight / ArrowLeft alternately on TMAF alpha_z
    page.get_by_role("tab", name="Gains").click()
    filt = page.locator("xpath=//label[normalize-space(.)='Filter']/ancestor::div[.//input][1]//input").first
    filt.fill("alpha_z")  # the Gains tab's filter leaves tmaf.alpha_z's slider alone
    slider = page.locator('[role="slider"]').first
    lat, server_part = [], []
    for k in range(presses):
        slider.focus()
        t_press = page.evaluate("() => Date.now()") / 1000.0
        page.keyboard.press("ArrowRight" if k % 2 == 0 else "ArrowLeft")
        for _ in range(100):
            change = api(base, "/api/session").get("last_gain_change") or {}
            if change.get("applied_tick_wall") and change.get("received_wall", 0) >= t_press - 0.001:
                lat.append(change["applied_tick_wall"] - t_press)
                server_part.append(change["applied_tick_wall"] - change["requested_wall"])
                break
            time.sleep(0.01)
        page.wait_for_timeout(150)
    s = api(base, "/api/session")
    return {
        "latency_ms_median (key press -> tick)": 1000 * statistics.median(lat) if lat else None,
        "latency_ms_max": 1000 * max(lat) if lat else None,
        "server part ms median (UI callback -> tick)": 1000 * statistics.median(server_part) if server_part else None,
        "latency_samples": len(lat),
        "viser messages into the page per s": viser_msgs / seconds,
        "page frames rendered per s": frames,
        "ws_rows_per_s": [round(r, 1) for r, _ in ws_rates],
        "ws_msgs_per_s": [round(m, 1) for _, m in ws_rates],
        "pacing_ms_median": s["pacing_error_ms_median"],
        "pacing_ms_p95": s["pacing_error_ms_p95"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--presses", type=int, default=20)
    ap.add_argument("--seconds", type=float, default=8.0)
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    with socket.socket() as sk:
        sk.bind(("127.0.0.1", 0))
        port = sk.getsockname()[1]
    tmp = tempfile.mkdtemp()
    proc = subprocess.Popen(
        [sys.executable, "-m", "tmdc_console.cli", "serve", "--port", str(port), "--logs-dir", tmp, "--profiles-dir", tmp],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        for _ in range(200):
            try:
                api(base, "/api/session")
                break
            except OSError:
                time.sleep(0.2)
        api(base, "/api/flight/takeoff", {"z": 0.5})
        while api(base, "/api/session")["flight"] != "flying":
            time.sleep(0.5)
        with sync_playwright() as p:
            ctx = p.chromium.launch_persistent_context(
                tempfile.mkdtemp(), executable_path=CHROMIUM, args=ARGS, viewport={"width": 1600, "height": 1000}
            )
            page = ctx.new_page()
            page.on(
                "websocket",
                lambda ws: ws.on("framereceived", lambda _f: VISER_FRAMES.append(1)) if ws.url.endswith("/viser") else None,
            )
            page.goto(base + "/viser/")
            page.get_by_role("tab", name="Gains").wait_for(timeout=60_000)
            page.wait_for_timeout(3000)
            one = [WsClient(f"ws://127.0.0.1:{port}/api/telemetry/ws")]
            for c in one:
                c.start()
            r1 = measure(page, base, args.presses, args.seconds, one)
            three = one + [WsClient(f"ws://127.0.0.1:{port}/api/telemetry/ws") for _ in range(2)]
            for c in three[1:]:
                c.start()
            time.sleep(1.0)
            r3 = measure(page, base, args.presses, args.seconds, three)
            # the same tab in the light 3D view, then in the plots-only layout (the View choice)
            for view in ("light 3D + plots", "plots only"):
                page.get_by_label("View").first.click()
                page.get_by_role("option", name=view, exact=True).click()
                page.wait_for_timeout(2500)
                if view.startswith("light"):
                    rs = measure(page, base, args.presses, args.seconds, three)
                else:
                    r0 = measure(page, base, args.presses, args.seconds, three)
            ctx.close()
        print(f"{'':44s} {'1 tab + 1 ws':>14s} {'1 tab + 3 ws':>14s} {'light 3D, 3 ws':>17s} {'plots only, 3 ws':>16s}")
        for key in r1:
            print(
                f"{key:44s} {str(_round(r1[key])):>14s} {str(_round(r3[key])):>14s} {str(_round(rs[key])):>17s} {str(_round(r0[key])):>16s}"
            )
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=15)


def _round(v):
    return round(v, 2) if isinstance(v, float) else v


if __name__ == "__main__":
    main()

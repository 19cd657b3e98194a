"""Memory over a long console flight: RSS of `tmdc-console serve` sampled while it hovers at x4
with three clients connected, and the slope printed.

    python tests/benchmarks/bench_memory.py [--minutes 30] [--speed 4]

Starts the console on a free port (recording on, as a user runs it), takes off, and keeps it
hovering for ``--minutes`` of flight time (7.5 min of wall time at x4 for 30). Clients: two raw
telemetry websockets (/api/telemetry/ws) and one viser websocket (/viser, the 3D page's own
stream), all reading as fast as the server sends, plus /api/session and /api/metrics polled
once a second as the page does. RSS (VmRSS of the server process, MB) is sampled every 5 s
against flight time; the slope (MB per flight minute, least squares) is printed for the whole
run and for its second half, when every bounded buffer has filled.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request

import numpy as np
import viser
import websockets


def api(base: str, path: str, body: dict | None = None) -> dict:
    req = urllib.request.Request(
        base + path,
        data=None if body is None else json.dumps(body).encode(),
        method="POST" if body is not None else "GET",
        headers={"content-type": "application/json"},
    )
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read())


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError(f"no VmRSS for pid {pid}")


class WsReader(threading.Thread):
    """A websocket client that reads everything the server sends (and counts the bytes)."""

    def __init__(self, url: str, subprotocols: list[str] | None = None) -> None:
        super().__init__(daemon=True)
        self.url, self.subprotocols, self.bytes, self.msgs = url, subprotocols, 0, 0
        self.stop = threading.Event()

    def run(self) -> None:
        try:
            asyncio.run(self._main())
        except (websockets.ConnectionClosed, OSError):
            pass  # the server stopped at the end of the benchmark

    async def _main(self) -> None:
        async with websockets.connect(self.url, max_size=None, subprotocols=self.subprotocols) as ws:
            while not self.stop.is_set():
                msg = await ws.recv()
                self.msgs += 1
                self.bytes += len(msg)


def slope(t_min: np.ndarray, mb: np.ndarray) -> float:
    """Least-squares slope (MB per flight minute)."""
    if t_min.size < 3 or np.ptp(t_min) <= 0:
        return float("nan")
    return float(np.polyfit(t_min, mb, 1)[0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=30.0, help="flight time to hover (min)")
    ap.add_argument("--speed", type=float, default=4.0, choices=(1.0, 2.0, 4.0))
    ap.add_argument("--every", type=float, default=5.0, help="RSS sample period (s of wall time)")
    args = ap.parse_args()

    with socket.socket() as sk:
        sk.bind(("127.0.0.1", 0))
        port = sk.getsockname()[1]
    tmp = tempfile.mkdtemp()
    cmd = [sys.executable, "-m", "tmdc_console.cli", "serve", "--port", str(port), "--speed", f"{args.speed:g}"]
    proc = subprocess.Popen(
        [*cmd, "--logs-dir", tmp, "--profiles-dir", tmp],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    base = f"http://127.0.0.1:{port}"
    clients: list[WsReader] = []
    try:
        for _ in range(300):
            try:
                api(base, "/api/session")
                break
            except OSError:
                time.sleep(0.2)
        api(base, "/api/flight/takeoff", {"z": 0.5})
        while api(base, "/api/session")["flight"] != "flying":
            time.sleep(0.5)
        clients = [
            WsReader(f"ws://127.0.0.1:{port}/api/telemetry/ws"),
            WsReader(f"ws://127.0.0.1:{port}/api/telemetry/ws"),
            WsReader(f"ws://127.0.0.1:{port}/viser", subprotocols=[f"viser-v{viser.__version__}"]),
        ]
        for c in clients:
            c.start()
        t_end = api(base, "/api/session")["t"] + 60.0 * args.minutes
        samples: list[tuple[float, float, float]] = []  # (wall s, flight s, RSS MB)
        w0 = time.monotonic()
        next_sample = 0.0
        print(f"{'wall s':>8s} {'flight min':>10s} {'RSS MB':>8s} {'flight':>8s}", flush=True)
        while True:
            s = api(base, "/api/session")
            api(base, "/api/metrics")
            wall = time.monotonic() - w0
            if wall >= next_sample:
                next_sample += args.every
                samples.append((wall, s["t"], rss_mb(proc.pid)))
                if len(samples) % 12 == 1:
                    print(f"{wall:8.0f} {s['t'] / 60:10.2f} {samples[-1][2]:8.1f} {s['flight']:>8s}", flush=True)
            if s["t"] >= t_end or s.get("crash") or proc.poll() is not None:
                break
            time.sleep(1.0)
        a = np.array(samples)
        t_min, mb = a[:, 1] / 60.0, a[:, 2]
        half = t_min >= t_min[0] + 0.5 * (t_min[-1] - t_min[0])
        print()
        print(f"flight: {t_min[-1] - t_min[0]:.1f} min in {a[-1, 0] / 60:.1f} min of wall time at x{args.speed:g}, 3 clients")
        print(f"  (client bytes read: {[c.bytes for c in clients]}; crash: {s.get('crash')})")
        print(f"RSS: {mb[0]:.1f} MB at take-off + clients, {mb.max():.1f} MB peak, {mb[-1]:.1f} MB at the end")
        print(f"slope, whole run:   {slope(t_min, mb):+.3f} MB per flight minute")
        print(f"slope, second half: {slope(t_min[half], mb[half]):+.3f} MB per flight minute")
    finally:
        for c in clients:
            c.stop.set()
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=15)


if __name__ == "__main__":
    main()

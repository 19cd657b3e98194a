"""A real server process and real sockets: a client that stops reading, and clients that drop
without a goodbye, never stall the loop or the other clients."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request

import pytest
import websockets


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def get(base: str, path: str) -> dict:
    with urllib.request.urlopen(base + path, timeout=10) as r:
        return json.loads(r.read())


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    root = tmp_path_factory.mktemp("live")
    port = free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "tmdc_console.cli", "serve", "--port", str(port), "--logs-dir", str(root), "--no-record"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    base = f"http://127.0.0.1:{port}"
    for _ in range(300):
        try:
            get(base, "/api/session")
            break
        except OSError:
            time.sleep(0.2)
    yield base, port
    os.killpg(proc.pid, signal.SIGTERM)
    proc.wait(timeout=15)


def test_stalled_and_vanished_clients_do_not_stall_the_loop(server):
    base, port = server

    async def scenario() -> tuple[float, float, int]:
        url = f"ws://127.0.0.1:{port}/api/telemetry/ws"
        # 1) a client that connects and then never reads again (its socket buffers fill up)
        stalled = await websockets.connect(url, max_size=None, max_queue=1)
        # 2) clients that vanish without a close frame: their TCP connection is just cut
        for _ in range(3):
            ws = await websockets.connect(url, max_size=None)
            await ws.recv()
            ws.transport.abort()
        for path in ("/viser",):
            try:
                v = await websockets.connect(f"ws://127.0.0.1:{port}{path}", subprotocols=["viser-v0.0.0"], open_timeout=5)
                v.transport.abort()
            except (OSError, websockets.InvalidHandshake):
                pass
        # 3) a healthy client alongside, for 6 s of wall time
        t0 = get(base, "/api/session")["t"]
        rows = 0
        async with websockets.connect(url, max_size=None) as good:
            await good.recv()
            end = time.monotonic() + 6.0
            while time.monotonic() < end:
                rows += len(json.loads(await good.recv()).get("rows", []))
        t1 = get(base, "/api/session")["t"]
        stalled.transport.abort()
        return t0, t1, rows

    t0, t1, rows = asyncio.run(scenario())
    # the flight kept its wall-clock pace (x1) and the healthy client got the full 80 Hz stream
    assert t1 - t0 > 5.0
    assert rows > 5.0 * 70
    s = get(base, "/api/session")
    # how exactly the loop keeps its pace is the console benchmark's number (a loaded machine
    # moves it); here it only has to be measured and reported
    assert s["pacing_error_ms_median"] is not None and s["pacing_error_ms_p95"] is not None

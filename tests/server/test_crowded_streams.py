"""Fifty telemetry clients at once, most of which never read: a real uvicorn server in this
process (so its memory is this process's), real sockets on 127.0.0.1.

The clients that never read complete the websocket handshake and then never call recv, so
their receive windows close and the server's sends to them back up. The server must refuse
the clients past its limit with a reason, drop the stalled ones it took (close code, log line),
keep its memory bounded, keep the flight's clock at its pace, keep streaming to a healthy
client, and answer KILL while the stalled clients hang.
"""

from __future__ import annotations

import asyncio
import gc
import json
import logging
import threading
import time
import urllib.request

import pytest
import uvicorn
import websockets

from tmdc_console.assembly import ConsoleConfig, create_app
from tmdc_console.server import stream_limits

from .raw_clients import StalledClient, read_to_end, rss_bytes
from .test_live_server import free_port

SPEED = 2.0
STALLED = 50
#: bytes of memory the stalled clients may cost the server between them: per client, the
#: transport's 64 KiB high-water mark and a message or two, 50 times, and room for the allocator
RSS_GROWTH_MAX = 40 * 1024 * 1024


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    """The console on uvicorn in a thread, configured as ``tmdc-console serve`` configures it."""
    root = tmp_path_factory.mktemp("crowded")
    app = create_app(ConsoleConfig(speed=SPEED, logs_dir=root / "logs", profiles_dir=root / "p", record=False, ui=False))
    port = free_port()
    config = uvicorn.Config(
        app, host="127.0.0.1", port=port, log_level="warning", ws_max_size=64 * 1024 * 1024, ws_per_message_deflate=False
    )
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    end = time.monotonic() + 60
    while not server.started:
        assert time.monotonic() < end and thread.is_alive(), "the console did not start"
        time.sleep(0.05)
    yield app, port
    server.should_exit = True
    thread.join(timeout=15)


def api(port: int, path: str, body: dict | None = None) -> dict:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(f"http://127.0.0.1:{port}{path}", data=data, headers={"content-type": "application/json"})
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read())


class HealthyReader:
    """A websocket client in its own thread that reads the telemetry stream as fast as it comes."""

    def __init__(self, port: int) -> None:
        self.rows = 0
        self.connected = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=lambda: asyncio.run(self._read(port)), daemon=True)
        self._thread.start()
        assert self.connected.wait(30), "the healthy client did not connect"

    async def _read(self, port: int) -> None:
        async with websockets.connect(f"ws://127.0.0.1:{port}/api/telemetry/ws", max_size=None) as ws:
            await ws.recv()  # the field names
            self.connected.set()
            while not self._stop.is_set():
                try:
                    self.rows += len(json.loads(await asyncio.wait_for(ws.recv(), 1.0)).get("rows", []))
                except TimeoutError:
                    continue

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=10)


@pytest.mark.slow
def test_fifty_clients_that_never_read_are_refused_or_dropped_and_the_console_goes_on(live, caplog):
    app, port = live
    limit = stream_limits.MAX_TELEMETRY_CLIENTS
    caplog.set_level(logging.WARNING, logger="tmdc_console.server.stream_limits")
    end = time.monotonic() + 30
    while api(port, "/api/session")["t"] < 0.5:
        assert time.monotonic() < end, "the loop did not start"
        time.sleep(0.05)
    healthy = HealthyReader(port)
    stalled: list[StalledClient] = []
    try:
        gc.collect()
        rss0, t0, wall0, rows0 = rss_bytes(), api(port, "/api/session")["t"], time.monotonic(), healthy.rows
        stalled = [StalledClient(port, "/api/telemetry/ws") for _ in range(STALLED)]
        assert all(c.handshake.status == 101 for c in stalled)
        taken = limit - 1  # the healthy client holds a slot

        # the clients past the limit were told why, at once
        for c in stalled[taken:]:
            e = read_to_end(c, deadline_s=10)
            assert e.code == stream_limits.TOO_MANY and "too many telemetry clients" in e.reason, e
            assert e.data_frames == 0

        # KILL answers while the stalled clients hang
        kill = api(port, "/api/flight/kill", {})
        assert kill["motors"] == "off"

        # the stalled clients the server took are dropped once their sends have waited too long
        def dropped() -> int:
            return sum("dropped" in r.getMessage() and "too slow" in r.getMessage() for r in caplog.records)

        end = time.monotonic() + 60
        while dropped() < taken:
            assert time.monotonic() < end, f"{dropped()} of {taken} stalled clients dropped"
            time.sleep(0.2)
        assert api(port, "/api/flight/kill", {})["motors"] == "off"
        gc.collect()
        rss1, t1, wall1, rows1 = rss_bytes(), api(port, "/api/session")["t"], time.monotonic(), healthy.rows
        print(
            f"\n{STALLED} stalled telemetry clients ({taken} taken, {STALLED - taken} refused): RSS "
            f"{rss0 / 2**20:.1f} -> {rss1 / 2**20:.1f} MiB; sim clock {t1 - t0:.2f} s in {wall1 - wall0:.2f} s "
            f"at x{SPEED:g}; healthy client {rows1 - rows0} rows"
        )
        assert rss1 - rss0 < RSS_GROWTH_MAX
        # the flight kept its pace, and the healthy client got its stream all along (80 rows per s of sim)
        assert t1 - t0 > 0.7 * SPEED * (wall1 - wall0)
        assert rows1 - rows0 > 0.7 * 80 * (t1 - t0)
        # the dropped connections end on the server's side once what it held for them is read
        # (after a close frame that got through, once uvicorn's 10 s wait for the answer is over)
        for c in stalled[:taken]:
            e = read_to_end(c, deadline_s=30)
            assert e.ended and e.code in (None, stream_limits.TOO_SLOW), e

        # and their slots are free again: a new client is served
        async def one_message() -> dict:
            async with websockets.connect(f"ws://127.0.0.1:{port}/api/telemetry/ws") as ws:
                return json.loads(await ws.recv())

        assert "fields" in asyncio.run(one_message())
    finally:
        healthy.stop()
        for c in stalled:
            c.close()

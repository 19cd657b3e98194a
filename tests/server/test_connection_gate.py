"""The connection gate on a real uvicorn server in this process (so the test can read the gate's
counts), with small caps and a 1 s header deadline: stalled and idle connections are closed,
the oldest waiting one makes room for a new one, a full house of websockets refuses the next
connection at accept, and both of the console's websockets work through the gated protocol."""

from __future__ import annotations

import asyncio
import contextlib
import http.client
import socket
import threading
import time
from collections.abc import Iterator

import pytest
import uvicorn
import viser
import websockets

from tmdc_console.assembly import ConsoleConfig, create_app
from tmdc_console.server.connection_gate import ConnectionGate, gated_http_protocol

from .serve_process import free_port
from .slowloris import PARTIAL, open_stalled, wait_closed

DEADLINE_S = 1.0
SOFT, HARD = 6, 8


@contextlib.contextmanager
def gated_server(app, gate: ConnectionGate, impl: str) -> Iterator[int]:
    port = free_port()
    config = uvicorn.Config(
        app, host="127.0.0.1", port=port, log_level="warning", ws_per_message_deflate=False, http=gated_http_protocol(gate, impl)
    )
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    end = time.monotonic() + 60
    while not server.started:
        assert time.monotonic() < end and thread.is_alive(), "the server did not start"
        time.sleep(0.05)
    try:
        yield port
    finally:
        server.should_exit = True
        thread.join(timeout=15)


def post(port: int, path: str) -> int:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=15)
    try:
        conn.request("POST", path, body=b"{}", headers={"content-type": "application/json"})
        return conn.getresponse().status
    finally:
        conn.close()


@pytest.fixture(scope="module")
def console(tmp_path_factory):
    """The whole console (UI included, for /viser), behind a gate with small caps."""
    root = tmp_path_factory.mktemp("gate")
    app = create_app(ConsoleConfig(speed=1.0, logs_dir=root / "logs", profiles_dir=root / "p", record=False))
    gate = ConnectionGate(SOFT, HARD, header_deadline_s=DEADLINE_S)
    with gated_server(app, gate, "httptools") as port:
        yield app, gate, port


def test_both_websockets_work_through_the_gate_and_outlive_the_header_deadline(console):
    _, _, port = console

    async def talk() -> tuple[int, int]:
        async with (
            websockets.connect(
                f"ws://127.0.0.1:{port}/viser", subprotocols=[f"viser-v{viser.__version__}"], max_size=None
            ) as gui,
            websockets.connect(f"ws://127.0.0.1:{port}/api/telemetry/ws", max_size=None) as tele,
        ):
            await gui.recv()
            await tele.recv()
            await asyncio.sleep(2 * DEADLINE_S)  # past the deadline: a websocket has none
            got_tele = 0
            for _ in range(5):
                await asyncio.wait_for(tele.recv(), 10)
                got_tele += 1
            await gui.ping()
            return got_tele, 1

    assert asyncio.run(talk()) == (5, 1)


def test_stalled_and_idle_connections_are_closed_after_the_header_deadline(console):
    _, gate, port = console
    before = gate.timed_out
    stalled, failed = open_stalled(port, 3)
    # a keep-alive connection: one full request answered, then the next one stalls mid-header
    idle = socket.create_connection(("127.0.0.1", port), timeout=10)
    idle.sendall(b"GET /api/session HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
    assert idle.recv(65536).startswith(b"HTTP/1.1 200")
    idle.sendall(PARTIAL)
    idle.setblocking(False)
    closed = wait_closed([*stalled, idle], timeout=30)
    print(f"\nclosed after {', '.join(f'{c:.2f}' for c in closed if c is not None)} s (deadline {DEADLINE_S} s)")
    assert failed == 0 and None not in closed
    assert gate.timed_out - before == 4


def test_a_kill_request_makes_room_past_the_cap(console):
    app, gate, port = console
    before = gate.evicted
    stalled, failed = open_stalled(port, SOFT + 4)
    t0 = time.perf_counter()
    status = post(port, "/api/flight/kill")
    print(f"\nKILL past the cap: {status} in {1000 * (time.perf_counter() - t0):.1f} ms; {gate.evicted - before} evicted")
    assert status == 200 and app.state.session.killed is not None
    # the oldest waiting connections were closed to make room: for the stalled ones past the
    # cap and for KILL's own
    assert gate.evicted - before >= 5
    assert None not in wait_closed(stalled, timeout=30)


def test_past_the_hard_cap_with_nothing_waiting_a_new_connection_is_refused(console):
    _, gate, port = console
    before = gate.refused

    async def full_house() -> bytes:
        sockets = [await websockets.connect(f"ws://127.0.0.1:{port}/api/telemetry/ws", max_size=None) for _ in range(HARD)]
        try:
            await asyncio.sleep(0.2)
            reader, writer = await asyncio.open_connection("127.0.0.1", port)
            writer.write(b"GET /api/session HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
            try:
                return await asyncio.wait_for(reader.read(), 10)
            except ConnectionError:
                return b""
            finally:
                writer.close()
        finally:
            for ws in sockets:
                ws.transport.abort()

    assert asyncio.run(full_house()) == b""  # closed unanswered
    assert gate.refused - before == 1
    end = time.monotonic() + 10  # once the websockets are gone the console answers again
    while post(port, "/api/session/reset") != 200:
        assert time.monotonic() < end
        time.sleep(0.1)


def test_the_h11_protocol_is_gated_alike():
    """uvicorn falls back to h11 without httptools: the same deadline and room-making there."""

    async def app(scope, receive, send) -> None:
        if scope["type"] != "http":
            return
        await send({"type": "http.response.start", "status": 200, "headers": [(b"content-length", b"2")]})
        await send({"type": "http.response.body", "body": b"ok"})

    gate = ConnectionGate(2, 3, header_deadline_s=DEADLINE_S)
    with gated_server(app, gate, "h11") as port:
        stalled, _ = open_stalled(port, 4)
        assert post(port, "/") == 200
        assert None not in wait_closed(stalled, timeout=30)
    assert gate.evicted >= 3 and gate.timed_out >= 1

"""``serve --foxglove``: the console's own session streamed, and the options checked."""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
from typing import Any

import pytest

from tests.foxglove.flights import FoxgloveClient, advertised_typestore
from tests.server.clients import local_client
from tests.server.test_live_server import free_port
from tmdc_console.assembly import ConsoleConfig, create_app
from tmdc_console.cli import main
from tmdc_console.foxglove.address import StreamAddress, parse_address


def test_the_consoles_live_flight_reaches_a_foxglove_client(tmp_path):
    cfg = ConsoleConfig(logs_dir=tmp_path, ui=False, foxglove=StreamAddress("127.0.0.1", 0))
    app = create_app(cfg)

    async def watch(stream: Any, session: Any) -> list:
        client = await FoxgloveClient.connect(stream.port)
        await client.subscribe(["/truth/odom"])
        got = []
        while len(got) < 20:
            frame = await asyncio.wait_for(client.ws.recv(), 30)
            if isinstance(frame, bytes):
                got.append(client.decode(frame))
        assert stream.tapped is session.run.live_recorder()  # the recording of the console's run
        types = advertised_typestore(client.channels)
        await client.ws.close()
        return [types.deserialize_cdr(m.cdr, "nav_msgs/msg/Odometry") for m in got]

    with local_client(app):
        stream = app.state.foxglove
        odoms = asyncio.run(watch(stream, app.state.session))
    assert stream.tapped is None  # the client gone and the console stopped: the tap is off
    assert all(o.header.frame_id == "world" and o.child_frame_id == "base_link" for o in odoms)
    stamps = [o.header.stamp.sec * 10**9 + o.header.stamp.nanosec for o in odoms]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)


def test_the_stream_needs_the_recording():
    with pytest.raises(ValueError, match="recording"):
        create_app(ConsoleConfig(record=False, foxglove=StreamAddress("127.0.0.1", 0)))


@pytest.mark.parametrize(
    ("text", "address"),
    [
        ("", ("127.0.0.1", 8765)),
        ("9000", ("127.0.0.1", 9000)),
        ("0.0.0.0:9001", ("0.0.0.0", 9001)),
        ("[::1]:9002", ("::1", 9002)),
    ],
)
def test_foxglove_addresses(text, address):
    assert parse_address(text) == address


@pytest.mark.parametrize("text", ["localhost", "host:port", "1.2.3.4:70000", ":"])
def test_a_bad_foxglove_address_says_what_it_takes(text):
    with pytest.raises(ValueError, match="--foxglove"):
        parse_address(text)


def test_serve_with_foxglove_says_where_and_streams(tmp_path):
    """The real command: ``serve --foxglove HOST:PORT`` prints the stream's address once it
    listens, and a client there gets the live flight."""
    port, fox_port = free_port(), free_port()
    argv = ["serve", "--port", str(port), "--logs-dir", str(tmp_path), "--foxglove", f"127.0.0.1:{fox_port}"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "tmdc_console.cli", *argv], stdout=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        assert proc.stdout is not None
        lines = []
        for line in proc.stdout:
            lines.append(line)
            if "Foxglove:" in line:
                break
        assert f"ws://127.0.0.1:{fox_port}" in lines[-1], lines

        async def first_odom() -> Any:
            client = await FoxgloveClient.connect(fox_port)
            await client.subscribe(["/truth/odom"])
            while not isinstance(frame := await asyncio.wait_for(client.ws.recv(), 30), bytes):
                pass
            await client.ws.close()
            return advertised_typestore(client.channels).deserialize_cdr(client.decode(frame).cdr, "nav_msgs/msg/Odometry")

        assert asyncio.run(first_odom()).header.frame_id == "world"
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=15)


def test_serve_refuses_foxglove_without_the_recording(capsys):
    assert main(["serve", "--foxglove", "--no-record"]) == 2
    assert "--no-record" in capsys.readouterr().err

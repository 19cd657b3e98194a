"""A console killed mid-flight loses at most the last couple of seconds of its recording.

A real ``tmdc-console serve`` records a real flight at real-time pace. Its live recording
downloads as a valid, closed MCAP (the length it says it sends, rosbags reads it). Then the
process gets SIGKILL; the next console started on the same logs folder recovers the file, lists
it as recovered, and ``logs info`` on it lists every topic up to within 2 s of the kill.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

from tmdc_console.cli import main as cli
from tmdc_console.recording import TOPICS

pytestmark = pytest.mark.slow
PER_CALL = [t for t in TOPICS if t not in ("/tmdc/run_info", "/tmdc/events", "/rosout", "/tmdc/gains", "/tmdc/model")]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def request(base: str, path: str, body: dict | None = None) -> bytes:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(base + path, data=data, method="GET" if body is None else "POST")
    req.add_header("Content-Type", "application/json")
    with urllib.request.urlopen(req, timeout=30) as r:
        raw = r.read()
        length = r.headers.get("Content-Length")
        assert length is None or int(length) == len(raw)  # never "longer than Content-Length"
        return raw


def start(logs: Path) -> tuple[subprocess.Popen, str]:
    port = free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "tmdc_console.cli", "serve", "--port", str(port), "--logs-dir", str(logs)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    base = f"http://127.0.0.1:{port}"
    for _ in range(300):
        try:
            request(base, "/api/session")
            return proc, base
        except OSError:
            time.sleep(0.2)
    proc.kill()
    raise RuntimeError("the console did not start")


def state(base: str) -> dict:
    return json.loads(request(base, "/api/session"))


def test_killed_console_recording_is_recovered_up_to_two_seconds_before_the_kill(tmp_path: Path) -> None:
    logs = tmp_path / "logs"
    proc, base = start(logs)
    try:
        request(base, "/api/flight/takeoff", {"z": 0.5})
        deadline = time.monotonic() + 60
        while state(base)["t"] < 6.0 and time.monotonic() < deadline:
            time.sleep(0.2)
        # the live recording downloads as a closed MCAP of everything up to now
        live = [r for r in json.loads(request(base, "/api/recordings")) if r["live"]]
        assert len(live) == 1 and not live[0]["complete"]
        t_ask = state(base)["t"]
        data = request(base, f"/api/recordings/{live[0]['name']}/download")
        got = tmp_path / "live.mcap"
        got.write_bytes(data)
        assert data.endswith(b"\x89MCAP0\r\n")
        with AnyReader([got]) as reader:
            last = {}
            for conn, ts, _ in reader.messages():
                last[conn.topic] = ts / 1e9
        assert set(PER_CALL) <= set(last)
        assert min(last[t] for t in PER_CALL) > t_ask - 1.0  # the open chunk was closed for it
        time.sleep(3.0)
        t_kill = state(base)["t"]
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=15)
    run = next(p for p in logs.iterdir() if (p / "recording").is_dir())
    assert not (run / "recording" / "metadata.yaml").exists()  # killed: never closed
    proc, base = start(logs)  # the next start recovers it
    try:
        listed = {r["name"]: r for r in json.loads(request(base, "/api/recordings"))}
        assert listed[run.name]["recovered"] and listed[run.name]["complete"] and not listed[run.name]["live"]
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=15)
    out = tmp_path / "info.json"
    with out.open("w") as fh:
        import contextlib

        with contextlib.redirect_stdout(fh):
            assert cli(["logs", "info", str(run / "recording"), "--json"]) == 0
    text = out.read_text()
    info = json.loads(text[text.index("{") :])
    rows = {r["topic"]: r for r in info["topics"]}
    assert set(TOPICS) <= set(rows)  # every topic
    for topic in PER_CALL:
        assert rows[topic]["count"] > 0 and rows[topic]["last_s"] > t_kill - 2.0, (topic, rows[topic]["last_s"], t_kill)
    print(
        f"\nkilled at t = {t_kill:.2f} s; the recovered file ends {t_kill - min(rows[t]['last_s'] for t in PER_CALL):.2f} s before"
    )
    assert any(n.startswith("recovered") for n in info["notes"])

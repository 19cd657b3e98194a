"""A real ``tmdc-console serve`` process on a free loopback port, for tests and benchmarks that
need real sockets: its printed lines collected, its REST API one call away."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from collections.abc import Callable
from pathlib import Path


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class ServeProcess:
    """``serve --no-record`` started at once; :meth:`wait_ready` until ``/api/session`` answers.
    ``preexec`` runs in the child before the console starts (resource limits, say)."""

    def __init__(
        self,
        logs_dir: Path,
        env: dict[str, str] | None = None,
        preexec: Callable[[], None] | None = None,
        args: tuple[str, ...] = (),
    ) -> None:
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self.lines: list[str] = []
        cmd = [sys.executable, "-m", "tmdc_console.cli", "serve", "--port", str(self.port), "--logs-dir", str(logs_dir)]
        self.proc = subprocess.Popen(
            [*cmd, "--no-record", *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env={**os.environ, **(env or {})},
            preexec_fn=preexec,
            start_new_session=True,
        )
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:  # type: ignore[union-attr]
            self.lines.append(line.rstrip("\n"))

    def wait_ready(self, timeout: float = 90.0) -> ServeProcess:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            assert self.proc.poll() is None, "serve exited:\n" + "\n".join(self.lines)
            try:
                self.api("/api/session")
                return self
            except OSError:
                time.sleep(0.2)
        raise AssertionError("serve did not answer:\n" + "\n".join(self.lines))

    def api(self, path: str, body: dict | None = None, timeout: float = 10.0) -> dict:
        req = urllib.request.Request(
            self.base + path,
            data=None if body is None else json.dumps(body).encode(),
            method="GET" if body is None else "POST",
            headers={"content-type": "application/json"},
        )
        with urllib.request.urlopen(req, timeout=timeout) as r:
            return json.loads(r.read())

    def fly(self, z: float = 0.5) -> dict:
        """Take off and wait until hovering near ``z`` (m)."""
        self.api("/api/flight/takeoff", {"z": z})
        end = time.monotonic() + 60
        while time.monotonic() < end:
            s = self.api("/api/session")
            if s["flight"] == "flying" and s["armed"] and s["z"] > z * 0.6:
                return s
            time.sleep(0.1)
        raise AssertionError(f"never flying: {s}")

    def stop(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=10)

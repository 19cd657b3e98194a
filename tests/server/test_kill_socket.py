"""``tmdc-console kill``: KILL with no HTTP at all, over the console's Unix socket (mode 0600, in
a per-user runtime folder), against a real ``serve`` process flying the simulated vehicle."""

from __future__ import annotations

import os
import re
import stat
import subprocess
import sys
import time

from .serve_process import ServeProcess, free_port


def cli_kill(port: int, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "tmdc_console.cli", "kill", "--port", str(port)],
        capture_output=True,
        text=True,
        env={**os.environ, **env},
        timeout=60,
    )


def test_kill_over_the_unix_socket_stops_a_flying_vehicle(tmp_path):
    run_dir = tmp_path / "run"
    run_dir.mkdir(mode=0o700)
    env = {"XDG_RUNTIME_DIR": str(run_dir)}
    serve = ServeProcess(tmp_path / "logs", env=env)
    try:
        serve.wait_ready()
        serve.fly()
        # the socket's path is printed at start, and only its owner may use it
        found = [m for line in serve.lines if (m := re.search(r"kill switch: .*socket (\S+)\)", line))]
        assert found, "\n".join(serve.lines)
        path = found[0].group(1)
        assert path.startswith(str(run_dir))
        assert stat.S_ISSOCK(os.stat(path).st_mode) and stat.S_IMODE(os.stat(path).st_mode) == 0o600
        assert stat.S_IMODE(os.stat(os.path.dirname(path)).st_mode) == 0o700

        t0 = time.perf_counter()
        done = cli_kill(serve.port, env)
        print(f"\ntmdc-console kill: {1000 * (time.perf_counter() - t0):.0f} ms (a fresh Python process); {done.stdout.strip()}")
        assert done.returncode == 0, done.stderr
        assert "motors off" in done.stdout
        end = time.monotonic() + 20
        while (s := serve.api("/api/session"))["armed"] and time.monotonic() < end:
            time.sleep(0.05)
        assert not s["armed"] and s["killed"]["reason"] == "KILL from tmdc-console kill"
    finally:
        serve.stop()
    # the console took its socket away when it stopped: a clear error, not a traceback
    assert not os.path.exists(path)
    gone = cli_kill(serve.port, env)
    assert gone.returncode == 2
    assert f"no console is running on port {serve.port}" in gone.stderr and "Traceback" not in gone.stderr


def test_kill_with_no_console_running_says_so(tmp_path):
    run_dir = tmp_path / "run"
    run_dir.mkdir(mode=0o700)
    port = free_port()
    done = cli_kill(port, {"XDG_RUNTIME_DIR": str(run_dir)})
    assert done.returncode == 2
    assert f"no console is running on port {port}" in done.stderr and "Traceback" not in done.stderr

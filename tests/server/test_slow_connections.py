"""Slow clients never starve KILL: a real ``serve`` process started with the usual soft limit of
1,024 file descriptors, flying, and more stalled slow-header connections than that limit.

Before: the stalled connections held every descriptor (uvicorn has no header deadline), the
accept of KILL's connection failed and KILL answered "Server disconnected" while the vehicle flew
on. Latencies are printed (pytest -s), not asserted: the machine is shared.
"""

from __future__ import annotations

import resource
import statistics
import time
from pathlib import Path

import pytest

from .serve_process import ServeProcess
from .slowloris import open_stalled, raise_own_fd_limit, wait_closed

USUAL_SOFT_LIMIT = 1024


def fd_limits(pid: int) -> tuple[int, int]:
    """(soft, hard) RLIMIT_NOFILE of process ``pid``, from /proc."""
    for line in Path(f"/proc/{pid}/limits").read_text().splitlines():
        if line.startswith("Max open files"):
            soft, hard = line.split()[3:5]
            return int(soft), int(hard)
    raise AssertionError("no 'Max open files' line")


def kill(serve: ServeProcess) -> tuple[dict | None, str, float]:
    """POST /api/flight/kill: (answer or None, the error if any, seconds)."""
    t0 = time.perf_counter()
    try:
        answer, error = serve.api("/api/flight/kill", {}, timeout=15), ""
    except OSError as exc:
        answer, error = None, f"{type(exc).__name__}: {exc}"
    return answer, error, time.perf_counter() - t0


@pytest.mark.skipif(not Path("/proc/self/limits").exists(), reason="reads the server's limits from /proc")
def test_kill_stops_the_motors_under_more_slow_connections_than_the_usual_fd_limit(tmp_path):
    hard = raise_own_fd_limit()
    # the server starts with the usual soft limit (or less, if this machine's hard limit is
    # low: the test's own sockets must fit under the same hard limit)
    server_soft = min(USUAL_SOFT_LIMIT, hard - 300)
    if server_soft < 256:
        pytest.skip(f"hard RLIMIT_NOFILE {hard} is too low for the flood")
    n = server_soft + 76  # 1,100 for the usual limit

    def usual_limit() -> None:
        resource.setrlimit(resource.RLIMIT_NOFILE, (server_soft, hard))

    serve = ServeProcess(tmp_path, preexec=usual_limit)
    socks: list = []
    try:
        serve.wait_ready()
        serve.fly()
        t0 = time.monotonic()
        socks, failed = open_stalled(serve.port, n)
        flood_s = time.monotonic() - t0
        answer, error, kill_s = kill(serve)
        print(
            f"\n{len(socks)} stalled connections opened in {flood_s:.2f} s ({failed} could not connect); "
            f"KILL: {'200' if answer else error} in {1000 * kill_s:.1f} ms"
        )
        assert answer is not None, f"KILL failed under {n} slow connections: {error}"
        assert answer["motors"] == "off" and answer["killed"]

        end = time.monotonic() + 20
        while (s := serve.api("/api/session"))["armed"] and time.monotonic() < end:
            time.sleep(0.05)
        assert not s["armed"] and s["killed"]["reason"] == "KILL from the API"

        # every stalled connection is closed by the server: those over the cap at once, the
        # rest once their header deadline passes
        closed = wait_closed(socks, timeout=60)
        socks = []
        shut = [c for c in closed if c is not None]
        print(
            f"closed by the server: {len(shut)} of {len(closed)} "
            f"(median {statistics.median(shut) if shut else float('nan'):.2f} s, last {max(shut, default=float('nan')):.2f} s after KILL)"
        )
        assert len(shut) == len(closed)

        # the console raised its own soft limit to the hard one at start
        assert fd_limits(serve.proc.pid) == (hard, hard)
        # and still answers, REST and KILL alike
        assert serve.api("/api/session")["killed"]
        assert kill(serve)[0] is not None
    finally:
        for s in socks:
            s.close()
        serve.stop()

"""KILL's latency under a slowloris flood: slow-header connections that never finish.

    python tests/benchmarks/bench_kill_under_load.py [--conns 1100] [--kills 20] [--rate 200] [--server-hard N]

Starts `tmdc-console serve` with the usual soft limit of 1,024 file descriptors (the hard limit
as this process has it, or ``--server-hard``: 1024 leaves the console no room to raise it),
takes off, and times ``POST /api/flight/kill`` -- each on a new
connection, as a script or the page would send it after the others broke -- first with no other
client, then while ``--conns`` loopback connections hold a partial request header and
``--rate`` new ones a second keep coming (the flood closes none of its own). Also times the kill socket's round trip (``tmdc-console kill``'s
exchange, without starting a Python process) under the same flood. Prints median, p95 and max
and the KILLs that failed. Target (issue): KILL under the flood < 100 ms.
"""

from __future__ import annotations

import argparse
import collections
import os
import resource
import socket
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from tests.server.serve_process import ServeProcess  # noqa: E402
from tests.server.slowloris import PARTIAL, raise_own_fd_limit  # noqa: E402

USUAL_SOFT_LIMIT = 1024


class Flood(threading.Thread):
    """``n`` stalled connections at once, then ``rate`` new ones a second, up to ``most``."""

    def __init__(self, port: int, n: int, rate: float, most: int) -> None:
        super().__init__(daemon=True)
        self.port, self.n, self.rate, self.most = port, n, rate, most
        self.stop = threading.Event()
        self.ready = threading.Event()
        self.opened = self.failed = 0

    def _one(self, socks: collections.deque) -> None:
        s = socket.socket()
        s.settimeout(2.0)
        try:
            s.connect(("127.0.0.1", self.port))
            s.sendall(PARTIAL)
            self.opened += 1
            socks.append(s)
        except OSError:
            s.close()
            self.failed += 1

    def run(self) -> None:
        socks: collections.deque = collections.deque()
        for _ in range(self.n):
            self._one(socks)
        self.ready.set()
        while not self.stop.wait(1.0 / self.rate):
            if len(socks) < self.most:  # this process's own descriptors
                self._one(socks)
        for s in socks:
            s.close()


def time_kills(serve: ServeProcess, k: int) -> tuple[list[float], list[str]]:
    """``k`` KILLs 0.1 s apart: their latencies (s) and the errors of those that failed."""
    times, errors = [], []
    for _ in range(k):
        t0 = time.perf_counter()
        try:
            answer = serve.api("/api/flight/kill", {}, timeout=15)
            assert answer["motors"] == "off"
            times.append(time.perf_counter() - t0)
        except OSError as exc:
            errors.append(f"{type(exc).__name__}: {exc}")
        time.sleep(0.1)
    return times, errors


def time_socket_kills(port: int, k: int) -> tuple[list[float], list[str]]:
    try:
        from tmdc_console.server.kill_socket import send_kill
    except ImportError:
        return [], ["no kill socket in this version"]
    times, errors = [], []
    for _ in range(k):
        t0 = time.perf_counter()
        try:
            send_kill(port)
            times.append(time.perf_counter() - t0)
        except ValueError as exc:
            errors.append(str(exc))
        time.sleep(0.1)
    return times, errors


def row(label: str, times: list[float], errors: list[str]) -> str:
    ms = sorted(1000 * t for t in times)
    if not ms:
        return f"  {label:34s} {'-':>8s} {'-':>8s} {'-':>8s} {len(errors):>7d}   ({errors[0] if errors else ''})"
    p95 = ms[min(len(ms) - 1, round(0.95 * (len(ms) - 1)))]
    return f"  {label:34s} {statistics.median(ms):8.1f} {p95:8.1f} {ms[-1]:8.1f} {len(errors):>7d}" + (
        f"   ({errors[0]})" if errors else ""
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--conns", type=int, default=1100, help="stalled connections held (default 1100)")
    ap.add_argument("--kills", type=int, default=20, help="KILLs timed per condition (default 20)")
    ap.add_argument("--rate", type=float, default=200.0, help="new stalled connections per second (default 200)")
    ap.add_argument("--server-hard", type=int, default=None, help="the console's hard RLIMIT_NOFILE (default: this process's)")
    args = ap.parse_args()
    hard = raise_own_fd_limit()
    server_hard = min(hard, args.server_hard or hard)
    server_soft = min(USUAL_SOFT_LIMIT, server_hard)
    if hard < args.conns + 200:
        sys.exit(f"this process may open {hard} files: too few for {args.conns} connections")

    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / "run"
        run_dir.mkdir(mode=0o700)
        os.environ["XDG_RUNTIME_DIR"] = str(run_dir)  # the console's kill socket, and this client's
        serve = ServeProcess(
            Path(tmp) / "logs", preexec=lambda: resource.setrlimit(resource.RLIMIT_NOFILE, (server_soft, server_hard))
        )
        try:
            serve.wait_ready()
            serve.fly()
            quiet = time_kills(serve, args.kills)
            flood = Flood(serve.port, args.conns, args.rate, hard - 200)
            flood.start()
            flood.ready.wait()
            loaded = time_kills(serve, args.kills)
            sock = time_socket_kills(serve.port, args.kills)
            flood.stop.set()
            flood.join(timeout=30)
            limits = [ln for ln in Path(f"/proc/{serve.proc.pid}/limits").read_text().splitlines() if "open files" in ln]
        finally:
            serve.stop()

    print(
        f"serve: RLIMIT_NOFILE started at {server_soft} (hard {server_hard}); now: {' '.join(limits[0].split()[3:5]) if limits else '?'}"
    )
    print(
        f"flood: {args.conns} stalled connections, then {args.rate:.0f} new/s; {flood.opened} opened, {flood.failed} failed to connect"
    )
    print(f"\n  {'KILL latency (ms)':34s} {'median':>8s} {'p95':>8s} {'max':>8s} {'failed':>7s}")
    print(row("REST, no other client", *quiet))
    print(row(f"REST, {args.conns} slow connections", *loaded))
    print(row(f"kill socket, {args.conns} slow conns", *sock))


if __name__ == "__main__":
    main()

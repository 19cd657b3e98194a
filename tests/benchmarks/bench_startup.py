"""Start-up of the command line: how long until a command answers, or until a flight's first tick.

    python tests/benchmarks/bench_startup.py [--rounds 5] [--repo CHECKOUT]

Each measurement is a fresh process (warm file cache: one untimed run first), rounds
interleaved so the machine's other load hits every command alike; medians of wall time and of
the process's own CPU time (user + sys, which other load does not inflate) are printed side by
side. "first tick" is process start -> the first call of ``SimRun.begin_step`` in any process of the
command (a sweep flies in its worker processes), written to a file by a hook this benchmark
installs in the child; the command is then stopped. ``serve`` is timed to the line with its URL
and to the first answer of ``GET /api/session``. Targets: help and small commands < 0.5 s,
``run`` / ``sweep`` first tick < 1.5 s. ``--repo`` measures another checkout of the project (an
older commit, say) with the same harness.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

#: run the CLI with a hook: the first SimRun.begin_step (in this process or a forked worker; a
#: single run's step() and a sweep's batch both begin every tick there) writes its wall time to
#: $TMDC_FIRST_TICK and stops the process
HOOKED_CLI = """
import os, sys, time
MAIN = os.getpid()
import tmdc_console.loop.runner as r
def cpu_s(pid):
    f = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")
def step(self, *a, **k):
    cpu = time.process_time() + (cpu_s(MAIN) if os.getpid() != MAIN else 0.0)
    with open(os.environ["TMDC_FIRST_TICK"], "a") as f:
        f.write(f"{time.time()} {cpu}\\n")
    os._exit(0)
r.SimRun.begin_step = step
from tmdc_console.cli import main
sys.exit(main(sys.argv[1:]))
"""


def env(repo: Path) -> dict[str, str]:
    e = dict(os.environ)
    e["PYTHONPATH"] = str(repo) + os.pathsep + e.get("PYTHONPATH", "")
    return e


def timed(repo: Path, cmd: list[str]) -> tuple[float, float]:
    """Wall and CPU (user + sys) seconds of one process run to its end."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env(repo), cwd=repo)
    _, status, ru = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {proc.returncode}")
    return wall, ru.ru_utime + ru.ru_stime


def first_tick(repo: Path, args: list[str]) -> tuple[float, float]:
    """Wall seconds from process start to the first simulated tick, and the CPU seconds the
    command spent until then (its main process, plus the worker's own if a worker ticked)."""
    with tempfile.TemporaryDirectory() as tmp:
        mark = Path(tmp) / "tick"
        e = env(repo) | {"TMDC_FIRST_TICK": str(mark)}
        args = [a.replace("{tmp}", tmp) for a in args]
        t0 = time.time()
        proc = subprocess.Popen(
            [sys.executable, "-c", HOOKED_CLI, *args],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            env=e,
            cwd=repo,
            start_new_session=True,
        )
        try:
            while not mark.exists() or not mark.read_text().strip():
                if proc.poll() is not None and not mark.exists():
                    raise RuntimeError(f"{' '.join(args)} exited {proc.returncode} before a tick")
                if time.time() - t0 > 120:
                    raise RuntimeError(f"{' '.join(args)}: no tick within 120 s")
                time.sleep(0.005)
            wall, cpu = (float(x) for x in mark.read_text().split()[:2])
            return wall - t0, cpu
        finally:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait()


def proc_cpu(pid: int) -> float:
    """CPU seconds (user + sys) a running process has used so far (Linux /proc)."""
    f = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")


def serve_times(repo: Path) -> tuple[float, float, float]:
    """Wall seconds from process start to the printed URL and to the first API answer, and the
    server's CPU seconds when it printed the URL."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.time()
        proc = subprocess.Popen(
            [sys.executable, "-m", "tmdc_console.cli", "serve", "--port", str(port), "--logs-dir", tmp, "--no-record"],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            env=env(repo),
            cwd=repo,
            start_new_session=True,
            text=True,
        )
        try:
            t_url, cpu = None, float("nan")
            for line in proc.stdout:  # type: ignore[union-attr]
                if re.search(r"http://\S+", line):
                    t_url = time.time() - t0
                    cpu = proc_cpu(proc.pid)
                    break
            while True:
                try:
                    urllib.request.urlopen(f"http://127.0.0.1:{port}/api/session", timeout=1).read()
                    break
                except OSError:
                    time.sleep(0.02)
            return (t_url if t_url is not None else float("nan")), time.time() - t0, cpu
        finally:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=20)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--repo", type=Path, action="append", help="a checkout to measure (repeat to compare; default: this one)")
    a = ap.parse_args()
    repos = [r.resolve() for r in (a.repo or [REPO])]
    cli = [sys.executable, "-m", "tmdc_console.cli"]
    small = {
        "tmdc-console --help": cli + ["--help"],
        "tmdc-console run --help": cli + ["run", "--help"],
        "tmdc-console logs --help": cli + ["logs", "--help"],
        "tmdc-console hil keygen": None,  # filled per round (a fresh path)
        "python -c 'import tmdc_console'": [sys.executable, "-c", "import tmdc_console"],
        "python -c pass (the interpreter)": [sys.executable, "-c", "pass"],
    }
    ticks = {
        "run hover_push -> first tick": ["run", "hover_push", "-q", "--out", "{tmp}/run"],
        "sweep alpha_vs_rate -> first tick": ["sweep", "alpha_vs_rate", "-q", "--out", "{tmp}/sweep"],
    }
    names = [*small, *ticks, "serve -> URL printed", "serve -> first API answer"]
    walls = {r: {k: [] for k in names} for r in repos}
    cpus = {r: {k: [] for k in [*small, *ticks, "serve -> URL printed"]} for r in repos}
    for repo in repos:  # warm the file cache
        for cmd in small.values():
            if cmd:
                timed(repo, cmd)
    with tempfile.TemporaryDirectory() as keys:
        for rnd in range(a.rounds):
            for i, repo in enumerate(repos):
                for name, cmd in small.items():
                    w, c = timed(repo, cmd or cli + ["hil", "keygen", f"{keys}/k{rnd}_{i}"])
                    walls[repo][name].append(w)
                    cpus[repo][name].append(c)
                for name, args in ticks.items():
                    w, c = first_tick(repo, args)
                    walls[repo][name].append(w)
                    cpus[repo][name].append(c)
                u, api, c = serve_times(repo)
                walls[repo]["serve -> URL printed"].append(u)
                cpus[repo]["serve -> URL printed"].append(c)
                walls[repo]["serve -> first API answer"].append(api)
    print(f"{a.rounds} rounds, load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; seconds, median (min)")
    for i, repo in enumerate(repos):
        print(f"  [{i}] {repo}")
    head = "".join(f"{f'[{i}] wall':>16s}{f'[{i}] CPU':>9s}" for i in range(len(repos)))
    print(f"{'command':36s}{head}")
    for name in names:
        cells = ""
        for repo in repos:
            w = walls[repo][name]
            c = cpus[repo].get(name)
            cells += f"{statistics.median(w):8.2f} ({min(w):.2f})" + (f"{statistics.median(c):9.2f}" if c else f"{'':9s}")
        print(f"{name:36s}{cells}")


if __name__ == "__main__":
    main()

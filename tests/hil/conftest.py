"""Real peers for the HIL tests: the test-vehicle process, socat pty pairs, MAVProxy in its own
venv. Every process is started in its own session and its whole group is stopped at teardown,
also when a test fails or is interrupted."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from tmdc_console.hil.plant import MavlinkPlant


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    """A port nobody listens on right now (bind to 0, read it back, release)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Proc:
    """A child process in its own process group; output goes to ``log``."""

    def __init__(self, argv: list[str], log: Path, cwd: Path | None = None, env: dict | None = None) -> None:
        self.argv, self.log = argv, log
        self._out = open(log, "ab")  # noqa: SIM115 - closed in stop()
        self.p = subprocess.Popen(argv, stdout=self._out, stderr=subprocess.STDOUT, start_new_session=True, cwd=cwd, env=env)
        self.pgid = self.p.pid  # start_new_session: the child leads its group

    def signal(self, sig: int) -> None:
        try:
            os.killpg(self.pgid, sig)
        except ProcessLookupError:
            pass

    def pause(self) -> None:
        self.signal(signal.SIGSTOP)

    def resume(self) -> None:
        self.signal(signal.SIGCONT)

    def alive(self) -> bool:
        return self.p.poll() is None

    def stop(self, timeout: float = 5.0) -> None:
        if self.p.poll() is None:
            self.signal(signal.SIGCONT)  # a paused group would never see SIGTERM
            self.signal(signal.SIGTERM)
            try:
                self.p.wait(timeout)
            except subprocess.TimeoutExpired:
                self.signal(signal.SIGKILL)
                self.p.wait(timeout)
        self.signal(signal.SIGKILL)  # anything left in the group
        self._out.close()

    def text(self) -> str:
        self._out.flush()
        return self.log.read_text(errors="replace")


@pytest.fixture
def procs(tmp_path):
    """Start processes with ``procs.start(argv, name)``; all are stopped at teardown."""

    class _Procs:
        def __init__(self) -> None:
            self.all: list[Proc] = []

        def start(self, argv: list[str], name: str, **kw) -> Proc:
            pr = Proc(argv, tmp_path / f"{name}.log", **kw)
            self.all.append(pr)
            return pr

        def vehicle(self, link: str, *extra: str, name: str = "vehicle") -> Proc:
            return self.start([sys.executable, "-m", "tmdc_console.testvehicle", "--link", link, *extra], name)

    ps = _Procs()
    yield ps
    for pr in reversed(ps.all):
        pr.stop()


@pytest.fixture
def plants():
    """Make plants with ``plants(profile_or_url, **kw)``; all are closed at teardown."""
    made: list[MavlinkPlant] = []

    def make(src, **kw) -> MavlinkPlant:
        pl = MavlinkPlant.from_profile(src, **kw)
        made.append(pl)
        return pl

    yield make
    for pl in made:
        pl.close()


@pytest.fixture
def pty_pair(procs, tmp_path):
    """Two linked pseudo-terminals (socat), as (path_a, path_b): a serial cable on loopback."""
    if shutil.which("socat") is None:
        pytest.skip("socat is not installed (apt-get install -y socat; tests/run installs it)")
    a, b = tmp_path / "ttyA", tmp_path / "ttyB"
    procs.start(["socat", "-d", "-d", f"pty,raw,echo=0,link={a}", f"pty,raw,echo=0,link={b}"], "socat")
    deadline = time.monotonic() + 10
    while not (a.exists() and b.exists()):
        if time.monotonic() > deadline:
            pytest.fail("socat did not create the pty pair")
        time.sleep(0.05)
    return str(a), str(b)


MAVPROXY_VENV = Path(tempfile.gettempdir()) / "tmdc-hil-mavproxy-venv"


@pytest.fixture(scope="session")
def mavproxy() -> Path:
    """``mavproxy.py`` in its own throwaway venv (never the project's): MAVProxy's full
    dependencies are over 1 GB and a router needs none of them, so ``--no-deps``. Reused
    between runs while it works."""
    exe = MAVPROXY_VENV / "bin" / "mavproxy.py"
    py = MAVPROXY_VENV / "bin" / "python"

    def works() -> bool:
        if not exe.exists():
            return False
        r = subprocess.run([str(py), str(exe), "--version"], capture_output=True, timeout=60)
        return r.returncode == 0

    if not works():
        shutil.rmtree(MAVPROXY_VENV, ignore_errors=True)
        subprocess.run([sys.executable, "-m", "venv", str(MAVPROXY_VENV)], check=True, timeout=120)
        r = subprocess.run(
            [
                str(py),
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
                "--no-deps",
                "MAVProxy",
                "pymavlink",
                "pyserial",
            ],
            capture_output=True,
            text=True,
            timeout=600,
        )
        if r.returncode != 0 or not works():
            pytest.fail(f"could not install MAVProxy into {MAVPROXY_VENV}: {r.stderr.strip()[-300:]}")
    return exe

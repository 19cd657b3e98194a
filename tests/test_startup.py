"""Start-up: the command line answers without loading the heavy libraries, a headless run loads
no plotting before its first tick, and ``serve`` prints its URL only once the URL answers.
(How long each takes is measured by tests/benchmarks/bench_startup.py, not asserted here.)"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import urllib.request
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
HEAVY = ("numpy", "pydantic", "pybullet", "viser", "fastapi", "pymavlink", "rosbags", "matplotlib", "scipy", "yaml")


def modules_after(code: str) -> set[str]:
    """Top-level modules loaded after running ``code`` in a fresh interpreter."""
    out = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys, json; print(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))"],
        capture_output=True,
        text=True,
        cwd=REPO,
        check=True,
    )
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


def test_help_and_small_commands_load_no_heavy_library(tmp_path):
    for argv in (["--help"], ["run", "--help"], ["logs", "--help"], ["hil", "--help"], ["sweep", "--help"]):
        code = (
            "import contextlib, io\nfrom tmdc_console.cli import main\n"
            f"with contextlib.redirect_stdout(io.StringIO()):\n    try: main({argv!r})\n    except SystemExit: pass"
        )
        loaded = modules_after(code) & set(HEAVY)
        assert not loaded, f"tmdc-console {' '.join(argv)} loaded {sorted(loaded)}"
    key = tmp_path / "k.key"
    loaded = modules_after(f"from tmdc_console.cli import main\nmain(['hil', 'keygen', {str(key)!r}])") & set(HEAVY)
    assert key.is_file() and not loaded, loaded
    # the package's public names still work, loaded on first use
    assert "numpy" in modules_after("from tmdc_console import make_controller\nmake_controller('tmdc')")


def test_a_headless_run_loads_no_plotting_before_its_first_tick(tmp_path):
    hook = (
        "import os, sys, json\n"
        "import tmdc_console.loop.runner as r\n"
        "def step(self, *a, **k):\n"
        "    print(json.dumps(sorted({m.split('.')[0] for m in sys.modules})), flush=True)\n"
        "    os._exit(0)\n"
        "r.SimRun.step = step\n"
        "from tmdc_console.cli import main\n"
        f"main(['run', 'hover_push', '-q', '--out', {str(tmp_path / 'out')!r}])\n"
    )
    out = subprocess.run([sys.executable, "-c", hook], capture_output=True, text=True, cwd=REPO, timeout=120)
    loaded = set(json.loads([ln for ln in out.stdout.splitlines() if ln.startswith("[")][-1]))
    assert {"numpy", "pybullet", "rosbags"} <= loaded  # the flight and its recording
    assert "matplotlib" not in loaded and "scipy" not in loaded  # run.png is drawn after the flight


def test_serve_prints_its_url_once_the_url_answers(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen(
        [sys.executable, "-m", "tmdc_console.cli", "serve", "--port", str(port), "--logs-dir", str(tmp_path), "--no-record"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=REPO,
        start_new_session=True,
    )
    try:
        lines = []
        for line in proc.stdout:  # type: ignore[union-attr]
            lines.append(line)
            if "open http" in line:
                break
        url = lines[-1].split("open ", 1)[1].strip()
        # the very first request after the line is printed is answered: no "connection refused"
        with urllib.request.urlopen(url.rstrip("/") + "/api/session", timeout=10) as r:
            assert r.status == 200 and json.loads(r.read())["flight"]
        assert "starting" in lines[0]  # and it said something at once, before the slow part
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=20)

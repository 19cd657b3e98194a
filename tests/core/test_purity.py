"""The core is pure: no heavy imports, no wall clock, same inputs -> same outputs."""

import ast
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from tmdc_console.core import Estimate, Setpoint, make_controller

CORE = Path(__file__).resolve().parents[2] / "tmdc_console" / "core"
HEAVY = ["pybullet", "pymavlink", "viser", "fastapi", "rosbags", "uvicorn", "matplotlib", "yaml"]


def test_importing_the_core_loads_no_heavy_package():
    code = f"import sys, tmdc_console.core, tmdc_console; print(','.join(m for m in {HEAVY!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "", f"core import pulled in: {out}"


def test_core_source_reads_no_clock_and_does_no_io():
    banned_modules = {"time", "datetime", "os", "socket", "threading", "random", "io", "pathlib"}
    for path in CORE.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name.split(".")[0] for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [(node.module or "").split(".")[0]]
            else:
                names = []
            assert not (set(names) & banned_modules), f"{path.name} imports {names}"
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
                assert node.func.id not in {"open", "print", "input"}, f"{path.name} calls {node.func.id}"


def test_same_inputs_give_the_same_outputs_whatever_the_wall_clock(monkeypatch):
    def run():
        ctrl = make_controller("tmdc")
        rng = np.random.default_rng(5)
        out = []
        for k in range(3000):
            est = Estimate(t=k * 0.001, p=rng.normal(0, 0.01, 3) + [0, 0, 0.5], a=rng.normal(0, 0.1, 3))
            c = ctrl.update(est, Setpoint.hover())
            out.append((c.thrust, c.roll, c.pitch, c.yaw_rate))
        return out

    first = run()
    monkeypatch.setattr(time, "time", lambda: 1e9)
    monkeypatch.setattr(time, "monotonic", lambda: -5.0)
    assert run() == first

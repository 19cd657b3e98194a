"""The compiled per-step path and its Python source fly the same flights, bit for bit, and
record the same file, byte for byte.

``pip install`` compiles tmdc_console's per-step modules and the recorder (see
tmdc_console/compiled.py); the rest of the suite flies the compiled ones. Here the same
scenario, and the physics and recording tests, run on the Python sources too
(``TMDC_PURE_PYTHON=1``, in a child process).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tmdc_console import compiled
from tmdc_console.core.frames import euler_to_matrix
from tmdc_console.plants.dynamics import euler_zyx_matrix

REPO = Path(__file__).resolve().parents[2]
FLIGHT = r"""
import hashlib, json, sys, tempfile
from pathlib import Path
import numpy as np
from tmdc_console import compiled
from tmdc_console.loop.runner import SimRun
from tmdc_console.recording import Recorder
from tmdc_console.scenarios import scenario_from_mapping
from tmdc_console.vehicle import load_vehicle
sc = scenario_from_mapping({"name": "eq", "phases": [{"takeoff": {"z": 0.5}}, {"hover": {"duration": 3.0}}],
    "events": [{"at": {"phase": "hover", "after": 1.0}, "push": {"force": [2, 0, -15], "duration": 0.3}},
               {"at": {"phase": "hover", "after": 0.5}, "gusts": {"rms": 1.0}},
               {"at": {"phase": "hover", "after": 0.2}, "sensor": {"vibration": 2.0}}]}, "eq")
# recorded: chunks close on size alone (no wall-clock deadline), so the file's bytes are the flight's
rec = Recorder(Path(tempfile.mkdtemp()) / "rec", {"flight": "eq"}, flush_s=1e9, chunk_bytes=64 * 1024)
# tapped as the live Foxglove stream taps it: the same buffers, whichever recorder wrote them
tapped, n_tapped = hashlib.sha256(), [0]
def sink(ns, records, buf):
    tapped.update(ns.to_bytes(8, "little") + repr(records).encode() + bytes(buf))
    n_tapped[0] += 1
rec.tap(sink)
run = SimRun(sc, load_vehicle("paper_quad"), "tmdc", seed=3, recorder=rec)
res = run.run()
run.close()
tr = res.trace
out = {"compiled": compiled.status(), "t": tr.t.tolist(), "p": tr.p.tolist(), "thrust": tr.thrust.tolist(),
       "est": tr.p_est.tolist(), "ekf": run.plant.ekf.x.tolist(), "motor": run.plant.motor,
       "mcap": hashlib.sha256(rec.mcap_path.read_bytes()).hexdigest(), "chunks": rec.chunks_written,
       "tap": [tapped.hexdigest(), n_tapped[0]]}
# the other thrust and attitude laws, and a switch between them in flight (the bumpless transfer)
short = scenario_from_mapping({"name": "eq2", "phases": [{"takeoff": {"z": 0.5}}, {"hover": {"duration": 1.5}}],
    "events": [{"at": {"phase": "hover", "after": 0.5}, "push": {"force": [3, -2, -10], "duration": 0.2}}]}, "eq2")
for preset, switch in (("tmaf-gt", "da"), ("mi", "tmdc"), ("px4-hte", "mi"), ("da", "px4-hte")):
    run = SimRun(short, load_vehicle("paper_quad"), preset, seed=4)
    while not run.finished:
        run.step()
        if switch and run.plan.phases[-1].kind == "hover":
            run.set_preset(switch)
            switch = None
    tr = run.trace()
    out[preset] = [tr.p.tolist(), tr.thrust.tolist(), tr.gamma.tolist()]
json.dump(out, open(sys.argv[1], "w"))
"""


def fly(tmp_path: Path, pure: bool) -> dict:
    out = tmp_path / f"flight_{pure}.json"
    env = dict(os.environ, PYTHONPATH=str(REPO), TMDC_PURE_PYTHON="1" if pure else "0")
    subprocess.run([sys.executable, "-c", FLIGHT, str(out)], env=env, check=True, cwd=REPO)
    return json.loads(out.read_text())


def built() -> bool:
    return all(compiled.status().values())


@pytest.mark.skipif(not built(), reason="compiled modules not built (pip install -e . builds them)")
def test_compiled_and_python_sources_fly_the_same_flight_bit_for_bit(tmp_path: Path) -> None:
    c, py = fly(tmp_path, pure=False), fly(tmp_path, pure=True)
    assert all(c["compiled"].values()) and not any(py["compiled"].values())
    assert len(c["t"]) > 300
    for key in ("t", "p", "thrust", "est", "ekf", "motor", "tmaf-gt", "mi"):
        assert c[key] == py[key], key  # exact: the C code does the Python source's float operations
    assert c["chunks"] > 3
    assert c["mcap"] == py["mcap"]  # the compiled recorder writes the same file, byte for byte
    assert c["tap"] == py["tap"] and c["tap"][1] > 300  # and hands a tap the same buffers


@pytest.mark.slow
def test_the_physics_and_recording_tests_pass_on_the_python_sources() -> None:
    env = dict(os.environ, PYTHONPATH=str(REPO), TMDC_PURE_PYTHON="1")
    tests = ["tests/sim/test_physics.py", "tests/recording/test_roundtrip.py", "tests/recording/test_interrupted.py"]
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *tests],
        env=env,
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stdout[-3000:]


def test_setup_builds_exactly_the_modules_listed_as_compiled() -> None:
    import ast

    tree = ast.parse((REPO / "setup.py").read_text())
    listed = next(
        ast.literal_eval(n.value) for n in tree.body if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "MODULES"
    )
    assert [p.removesuffix(".py").replace("/", ".") for p in listed] == list(compiled.MODULES)


def test_the_switch_loads_the_sources(tmp_path: Path) -> None:
    code = "from tmdc_console import compiled; import json, sys; print(json.dumps(compiled.status()))"
    env = dict(os.environ, PYTHONPATH=str(REPO), TMDC_PURE_PYTHON="1")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True, cwd=REPO)
    assert not any(json.loads(out.stdout.strip().splitlines()[-1]).values())


def test_the_inlined_rotation_is_the_core_one() -> None:
    rng = np.random.default_rng(0)
    for roll, pitch, yaw in rng.uniform(-3, 3, size=(200, 3)):
        np.testing.assert_allclose(
            np.array(euler_zyx_matrix(roll, pitch, yaw)).reshape(3, 3), euler_to_matrix(roll, pitch, yaw), atol=1e-15
        )


def test_an_extension_older_than_its_source_is_never_run(tmp_path, monkeypatch):
    """After an edit (or a pull) without `pip install -e .`, the old binary would be a second,
    drifted copy of the law: the source runs instead, with a warning to rebuild."""
    import importlib.machinery
    import time

    name = compiled.MODULES[0]
    src = tmp_path / (name.replace(".", "/") + ".py")
    src.parent.mkdir(parents=True)
    built = src.with_suffix(importlib.machinery.EXTENSION_SUFFIXES[0])
    src.write_text("# source\n")
    built.write_bytes(b"")
    monkeypatch.setattr(compiled, "_ROOT", tmp_path)
    assert compiled.stale_extensions() == []  # built after the source
    later = time.time() + 10
    os.utime(src, (later, later))  # the source edited after the build
    assert compiled.stale_extensions() == [name]

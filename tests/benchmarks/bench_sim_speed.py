"""Real-time factor of the whole simulated loop beside PyFlyt and bare PyBullet, and where the time goes.

    python tests/benchmarks/bench_sim_speed.py [--seconds 30] [--rounds 3] [--pyflyt-python PY]
                                               [--before TREE] [--split] [--profile]

Side by side, in interleaved rounds (every contender once per round, each in a fresh process,
so all of them see the machine's load of the same minute), 30 s of hover at 1 kHz physics:

- ours: PyBullet physics at 1 kHz + emulated flight controller (500 Hz) + motors and
  aerodynamics + sensors and EKF (80 / 30 Hz) + the TMDC controller (80 Hz), recording
  (MCAP) on and off;
- PyFlyt's QuadX in position mode (mode 7: x, y, yaw, z), 1 kHz physics, 500 Hz control
  (below 250 Hz control it does not hold 0.5 m); it also runs on PyBullet;
- bare PyBullet: one body, 4 forces, 2 state reads and ``stepSimulation`` per step -- the floor
  of any PyBullet quadrotor.

Time is CPU time of each contender's loop (process_time, set-up excluded), so the machine's other
load counts as little as it can; the real-time factor is simulated s / CPU s. The ratios are
taken within each round, and the median over rounds is printed.

PyFlyt is not a dependency of this project (it pins numpy < 2 and pulls numba, scipy and
gymnasium, ~760 MB): install it in its own virtual environment for this benchmark only,

    python -m venv /tmp/pyflyt && /tmp/pyflyt/bin/pip install PyFlyt

and pass ``--pyflyt-python /tmp/pyflyt/bin/python`` (without it, PyFlyt is used if this
interpreter can import it, and its column is skipped with a message if not).

``--before TREE`` adds our loop from another checkout of the project (e.g. the commit before a
speed change, unpacked with ``git archive``) to the same rounds: a before/after on one machine
in the same minutes. ``--split`` adds the cost split of one physics step (parts switched off one
at a time, in this process; a profiler distorts Python-heavy code), ``--profile`` cProfile's view.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve()
REPO = HERE.parents[2]
HOVER_Z = 0.5


# ---- contenders (each runs in a child process and writes {"cpu_s", "sim_s", ...} to a file) ----
def child_ours(seconds: float, record: bool) -> dict:
    from tmdc_console.loop.runner import SimRun
    from tmdc_console.recording import Recorder
    from tmdc_console.scenarios import scenario_from_mapping
    from tmdc_console.vehicle import load_vehicle

    sc = scenario_from_mapping(
        {"name": "bench", "phases": [{"takeoff": {"z": HOVER_Z}}, {"hover": {"duration": seconds}}]}, "bench"
    )
    with tempfile.TemporaryDirectory() as tmp:
        rec = Recorder(Path(tmp) / "rec", {"bench": True}) if record else None
        run = SimRun(sc, load_vehicle("paper_quad"), "tmdc", recorder=rec)
        c0 = time.process_time()
        run.run()
        run.close()  # the recorder's close (summary, index) is part of recording's cost
        cpu = time.process_time() - c0
        size = sum(f.stat().st_size for f in (Path(tmp) / "rec").rglob("*") if f.is_file()) if record else 0
    z = float(run.plant.p[2])
    return {"cpu_s": cpu, "sim_s": run.plant.time, "steps": run.plant.step_count, "final_z": z, "bytes": size}


def child_rec_share(seconds: float) -> dict:
    """The recording's cost, paired: two identical runs (same seed) stepped call by call in
    turn, one recording and one not, each call's CPU time summed on its side -- the machine's
    load falls on both alike."""
    from tmdc_console.loop.runner import SimRun
    from tmdc_console.recording import Recorder
    from tmdc_console.scenarios import scenario_from_mapping
    from tmdc_console.vehicle import load_vehicle

    sc = scenario_from_mapping(
        {"name": "bench", "phases": [{"takeoff": {"z": HOVER_Z}}, {"hover": {"duration": seconds}}]}, "bench"
    )
    with tempfile.TemporaryDirectory() as tmp:
        on = SimRun(sc, load_vehicle("paper_quad"), "tmdc", recorder=Recorder(Path(tmp) / "rec", {"bench": True}))
        off = SimRun(sc, load_vehicle("paper_quad"), "tmdc")
        cpu = {"on": 0.0, "off": 0.0}
        clock = time.process_time
        while not (on.finished and off.finished):
            for key, run in (("on", on), ("off", off)):
                if not run.finished:
                    c0 = clock()
                    run.step()
                    cpu[key] += clock() - c0
        c0 = clock()
        on.close()
        cpu["on"] += clock() - c0
        off.close()
    return {"cpu_on": cpu["on"], "cpu_off": cpu["off"], "sim_s": on.plant.time, "steps": on.plant.step_count}


def child_pyflyt(seconds: float) -> dict:
    import numpy as np
    from PyFlyt.core import Aviary

    env = Aviary(
        start_pos=np.array([[0.0, 0.0, 0.1]]),
        start_orn=np.zeros((1, 3)),
        drone_type="quadx",
        drone_options={"control_hz": 500},
        physics_hz=1000,
        render=False,
        seed=0,
    )
    env.set_mode(7)  # position: x, y, yaw, z
    env.set_setpoint(0, np.array([0.0, 0.0, 0.0, HOVER_Z]))
    for _ in range(250):  # 0.5 s first: numba compiles PyFlyt's kernels on their first calls
        env.step()
    n = int(round(seconds * 500))  # one Aviary step = one 500 Hz control period = 2 physics steps
    c0 = time.process_time()
    for _ in range(n):
        env.step()
    cpu = time.process_time() - c0
    z = float(env.state(0)[3][2])
    env.disconnect()
    return {"cpu_s": cpu, "sim_s": n / 500.0, "steps": 2 * n, "final_z": z}


def child_bare(seconds: float) -> dict:
    import pybullet as pb

    c = pb.connect(pb.DIRECT)
    pb.setGravity(0, 0, -9.81, physicsClientId=c)
    pb.setTimeStep(0.001, physicsClientId=c)
    plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
    pb.createMultiBody(0, plane, physicsClientId=c)
    box = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[0.2, 0.2, 0.05], physicsClientId=c)
    body = pb.createMultiBody(2.5, box, basePosition=[0, 0, HOVER_Z], physicsClientId=c)
    arms = [(0.2, 0.2, 0.0), (-0.2, 0.2, 0.0), (-0.2, -0.2, 0.0), (0.2, -0.2, 0.0)]
    f = (0.0, 0.0, 2.5 * 9.81 / 4)
    n = int(round(seconds * 1000))
    c0 = time.process_time()
    for _ in range(n):
        for r in arms:
            pb.applyExternalForce(body, -1, f, r, pb.LINK_FRAME, physicsClientId=c)
        pb.getBasePositionAndOrientation(body, physicsClientId=c)
        pb.getBaseVelocity(body, physicsClientId=c)
        pb.stepSimulation(physicsClientId=c)
    cpu = time.process_time() - c0
    z = pb.getBasePositionAndOrientation(body, physicsClientId=c)[0][2]
    pb.disconnect(c)
    return {"cpu_s": cpu, "sim_s": n / 1000.0, "steps": n, "final_z": z}


CHILDREN = {
    "ours_rec": lambda s: child_ours(s, True),
    "ours_norec": lambda s: child_ours(s, False),
    "pyflyt": child_pyflyt,
    "bare": child_bare,
    "rec_share": child_rec_share,
}


# ---- the parent: rounds of child processes ----------------------------------------------------
def spawn(kind: str, seconds: float, python: str, tree: Path) -> dict | None:
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as fh:
        out = Path(fh.name)
    env = dict(os.environ, PYTHONPATH=str(tree))
    # pybullet prints to stdout: results travel through a file, never stdout
    cmd = [python, str(HERE), "--child", kind, "--seconds", str(seconds), "--child-out", str(out)]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=str(tree))
    try:
        if proc.returncode != 0:
            print(f"  {kind} failed (exit {proc.returncode}): {proc.stderr.strip().splitlines()[-1:]}", file=sys.stderr)
            return None
        return json.loads(out.read_text())
    finally:
        out.unlink(missing_ok=True)


def pyflyt_python(arg: str | None) -> str | None:
    if arg:
        return arg
    try:
        import PyFlyt  # noqa: F401
    except ImportError:
        return None
    return sys.executable


def side_by_side(args: argparse.Namespace) -> None:
    contenders: list[tuple[str, str, str, Path]] = [
        ("ours, recording on", "ours_rec", sys.executable, REPO),
        ("ours, recording off", "ours_norec", sys.executable, REPO),
    ]
    if args.before:
        before = Path(args.before).resolve()
        contenders += [
            ("before: ours, recording on", "ours_rec", sys.executable, before),
            ("before: ours, recording off", "ours_norec", sys.executable, before),
        ]
    py = pyflyt_python(args.pyflyt_python)
    if py is None:
        print("PyFlyt: not importable here and no --pyflyt-python given -- its column is skipped", file=sys.stderr)
        print("  (python -m venv /tmp/pyflyt && /tmp/pyflyt/bin/pip install PyFlyt; see this file's docstring)", file=sys.stderr)
    else:
        contenders.append(("PyFlyt QuadX, position mode, 500 Hz", "pyflyt", py, REPO))
    contenders.append(("bare PyBullet: 4 forces, 2 reads, step", "bare", sys.executable, REPO))
    shares = [("recording's share, paired", REPO)] + (
        [("before: recording's share, paired", Path(args.before).resolve())] if args.before else []
    )
    results: dict[str, list[dict]] = {label: [] for label, *_ in contenders}
    share_results: dict[str, list[dict]] = {label: [] for label, _ in shares}
    for r in range(args.rounds):
        order = contenders[r % len(contenders) :] + contenders[: r % len(contenders)]  # rotate who goes first
        for label, kind, python, tree in order:
            res = spawn(kind, args.seconds, python, tree)
            if res is not None:
                results[label].append(res)
        for label, tree in shares:
            res = spawn("rec_share", args.seconds, sys.executable, tree)
            if res is not None:
                share_results[label].append(res)
        print(f"round {r + 1}/{args.rounds} done", file=sys.stderr)

    def rtf(label: str, i: int) -> float | None:
        rs = results.get(label) or []
        return rs[i]["sim_s"] / rs[i]["cpu_s"] if i < len(rs) else None

    def median_ratio(a: str, b: str) -> float | None:
        vals = [x / y for i in range(args.rounds) if (x := rtf(a, i)) and (y := rtf(b, i))]
        return statistics.median(vals) if vals else None

    print(f"\n{args.seconds:.0f} s hover at 1 kHz physics, {args.rounds} interleaved rounds, CPU time, medians\n")
    peer = "PyFlyt QuadX, position mode, 500 Hz" if py else None
    floor = "bare PyBullet: 4 forces, 2 reads, step"
    print(f"{'contender':<40} {'us/step':>8} {'RTF':>7} {'x PyFlyt':>9} {'x floor':>8} {'final z m':>10}")
    for label, *_ in contenders:
        rs = results[label]
        if not rs:
            print(f"{label:<40} {'failed':>8}")
            continue
        us = statistics.median(1e6 * x["cpu_s"] / x["steps"] for x in rs)
        f = statistics.median(x["sim_s"] / x["cpu_s"] for x in rs)
        vs_peer = median_ratio(label, peer) if peer else None
        vs_floor = median_ratio(label, floor)
        z = rs[-1]["final_z"]
        print(
            f"{label:<40} {us:8.1f} {f:6.1f}x "
            + (f"{vs_peer:8.2f}x " if vs_peer else f"{'-':>9} ")
            + f"{vs_floor:7.3f}x {z:10.3f}"
        )
    on, off = results["ours, recording on"], results["ours, recording off"]
    if on and off:
        share = statistics.median(
            1 - (b["cpu_s"] / b["steps"]) / (a["cpu_s"] / a["steps"]) for a, b in zip(on, off, strict=False)
        )
        print(f"\nrecording's share of the loop (1 - off/on, separate processes, median): {100 * share:.1f} %")
    for label, rs in share_results.items():
        if rs:
            med = statistics.median(1 - x["cpu_off"] / x["cpu_on"] for x in rs)
            us = statistics.median(1e6 * (x["cpu_on"] - x["cpu_off"]) / x["steps"] for x in rs)
            print(f"{label} (one process, call by call): {100 * med:.1f} % ({us:.1f} us per physics step)")
        if on[-1].get("bytes"):
            print(f"recording size: {on[-1]['bytes'] / 1e6:.1f} MB for {on[-1]['sim_s']:.0f} s")
    if args.before and on:
        for what in ("recording on", "recording off"):
            ratio = median_ratio(f"ours, {what}", f"before: ours, {what}")
            if ratio:
                print(f"speed-up over --before, {what}: {ratio:.2f}x")


# ---- in-process cost split (this tree only) ---------------------------------------------------
def cpu(fn) -> float:
    t0 = time.process_time()
    fn()
    return time.process_time() - t0


def split(seconds: float, profile: bool) -> None:
    import cProfile
    import pstats

    import numpy as np

    from tmdc_console.core import Estimate, Gains, Setpoint, make_controller
    from tmdc_console.core.gains import GRAVITY
    from tmdc_console.loop.runner import SimRun
    from tmdc_console.plants.pybullet_plant import PyBulletPlant
    from tmdc_console.plants.quiet_pybullet import pb
    from tmdc_console.recording import Recorder
    from tmdc_console.scenarios import scenario_from_mapping
    from tmdc_console.vehicle import load_vehicle

    def loop_run(folder: Path | None) -> SimRun:
        sc = scenario_from_mapping(
            {"name": "bench", "phases": [{"takeoff": {"z": HOVER_Z}}, {"hover": {"duration": seconds}}]}, "bench"
        )
        rec = Recorder(folder / "rec", {"bench": True}) if folder else None
        return SimRun(sc, load_vehicle("paper_quad"), "tmdc", recorder=rec)

    spec = load_vehicle("paper_quad")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, folder in (("whole loop, recording on", Path(tmp)), ("whole loop, recording off", None)):
            run = loop_run(folder)
            sec = cpu(lambda: (run.run(), run.close()))  # noqa: B023
            rows.append((label, sec / run.plant.step_count * 1e6, run.plant.time / sec))
    plant = PyBulletPlant(spec)
    n = int(seconds * spec.physics_hz)
    for label, strip in (("plant: physics + FC + motors + sensors + EKF", False), ("plant without sensors + EKF", True)):
        plant.reset(start=(0.0, 0.0, 1.0))
        if strip:
            plant.sense_enabled = False  # benchmark ablation: no IMU / SLAM / EKF
        plant.fc.set_command(100 * spec.mass * GRAVITY / spec.max_total_thrust, 0.0, 0.0, 0.0)
        sec = cpu(lambda: plant.advance(n / spec.physics_hz))
        rows.append((label, sec / n * 1e6, n / spec.physics_hz / sec))
    plant.sense_enabled = True
    sec = cpu(lambda: [pb.stepSimulation(physicsClientId=plant.client) for _ in range(n)])
    rows.append(("pybullet stepSimulation alone", sec / n * 1e6, n / spec.physics_hz / sec))
    plant.close()
    ctrl = make_controller("tmdc", Gains())
    rng = np.random.default_rng(0)
    ests = [
        Estimate(t=k / 80, p=rng.normal(0, 0.01, 3) + [0, 0, 0.5], v=rng.normal(0, 0.01, 3), a=rng.normal(0, 0.1, 3))
        for k in range(8000)
    ]
    sp = Setpoint.hover()
    sec = cpu(lambda: [ctrl.update(e, sp) for e in ests])
    ctrl_call = sec / len(ests) * 1e6
    print(f"\n{'configuration (this process)':48s} {'us/physics step':>16s} {'real-time factor':>17s}")
    for label, us, f in rows:
        print(f"{label:48s} {us:16.1f} {f:16.1f}x")
    whole, norec = rows[0][1], rows[1][1]
    plant_all, plant_bare, physics = rows[2][1], rows[3][1], rows[4][1]
    print("\ncost split of one physics step (from the rows above):")
    parts = {
        "PyBullet stepSimulation": physics,
        "plant: FC (500 Hz), motors, forces, drag, contacts": plant_bare - physics,
        "sensors + EKF (80 / 30 Hz)": plant_all - plant_bare,
        f"TMDC controller ({ctrl_call:.0f} us per 80 Hz call)": ctrl_call * 80 / spec.physics_hz,
        "loop: estimate, scenario, trace": norec - plant_all - ctrl_call * 80 / spec.physics_hz,
        "recording (MCAP, 12 messages per call)": whole - norec,
    }
    for label, us in parts.items():
        print(f"  {label:58s} {us:6.1f} us  {100 * us / whole:5.1f} %")
    if profile:
        with tempfile.TemporaryDirectory() as tmp:
            run = loop_run(Path(tmp))
            prof = cProfile.Profile()
            prof.runcall(lambda: (run.run(), run.close()))
        pstats.Stats(prof).sort_stats("tottime").print_stats(20)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0, help="simulated hover time per contender (s)")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds (median over them)")
    ap.add_argument("--pyflyt-python", default=None, help="an interpreter with PyFlyt installed (its own venv)")
    ap.add_argument("--before", default=None, metavar="TREE", help="another checkout of the project, run in the same rounds")
    ap.add_argument("--split", action="store_true", help="also print the cost split of one physics step (this process)")
    ap.add_argument("--profile", action="store_true", help="also print cProfile's top functions (implies --split)")
    ap.add_argument("--child", choices=sorted(CHILDREN), help=argparse.SUPPRESS)
    ap.add_argument("--child-out", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        Path(args.child_out).write_text(json.dumps(CHILDREN[args.child](args.seconds)))
        return
    if args.rounds > 0:
        side_by_side(args)
    if args.split or args.profile:
        split(args.seconds, args.profile)


if __name__ == "__main__":
    main()

"""Headless real-time factor of the whole simulated loop, and where the time goes.

    python tests/benchmarks/bench_sim_speed.py [--seconds 60] [--profile]

The whole loop: PyBullet physics at 1 kHz + emulated flight controller (500 Hz) + motors and
aerodynamics + sensors and EKF (80 / 30 Hz) + the TMDC controller (80 Hz) + recording (MCAP),
on one core. Time is CPU time of this process, so other load on the machine does not count.
The cost split comes from switching parts off one at a time (a profiler distorts Python-heavy
code); ``--profile`` adds cProfile's view.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import tempfile
import time
from pathlib import Path

import numpy as np

from tmdc_console.core import Estimate, Gains, Setpoint, make_controller
from tmdc_console.core.gains import GRAVITY
from tmdc_console.loop.runner import SimRun
from tmdc_console.plants.pybullet_plant import PyBulletPlant
from tmdc_console.plants.quiet_pybullet import pb
from tmdc_console.recording import Recorder
from tmdc_console.scenarios import scenario_from_mapping
from tmdc_console.vehicle import load_vehicle


def cpu(fn) -> float:  # noqa: ANN001
    t0 = time.process_time()
    fn()
    return time.process_time() - t0


def loop_run(seconds: float, folder: Path | None) -> SimRun:
    sc = scenario_from_mapping({"name": "bench", "phases": [{"takeoff": {"z": 0.5}}, {"hover": {"duration": seconds}}]}, "bench")
    rec = Recorder(folder / "rec", {"bench": True}) if folder else None
    return SimRun(sc, load_vehicle("paper_quad"), "tmdc", recorder=rec)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated hover time (s)")
    ap.add_argument("--profile", action="store_true", help="also print cProfile's top functions")
    args = ap.parse_args()
    spec = load_vehicle("paper_quad")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, folder in (("whole loop, recording on", Path(tmp)), ("whole loop, recording off", None)):
            run = loop_run(args.seconds, folder)
            sec = cpu(run.run)
            steps = run.plant.step_count
            rows.append((label, sec / steps * 1e6, run.plant.time / sec))
            run.close()
    # the plant alone, open loop (no controller, no recording), with and without its sensors
    plant = PyBulletPlant(spec)
    n = int(args.seconds * spec.physics_hz)
    for label, strip in (("plant: physics + FC + motors + sensors + EKF", False), ("plant without sensors + EKF", True)):
        plant.reset(start=(0.0, 0.0, 1.0))
        plant.open_loop_motors = None
        if strip:
            plant._sense = lambda: None  # noqa: SLF001 - benchmark ablation
        plant.fc.set_command(100 * spec.mass * GRAVITY / spec.max_total_thrust, 0.0, 0.0, 0.0)
        sec = cpu(lambda: plant.advance(n / spec.physics_hz))  # noqa: B023
        rows.append((label, sec / n * 1e6, n / spec.physics_hz / sec))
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
    print(f"{'configuration':48s} {'us/physics step':>16s} {'real-time factor':>17s}")
    for label, us, rtf in rows:
        print(f"{label:48s} {us:16.1f} {rtf:16.1f}x")
    whole, norec = rows[0][1], rows[1][1]
    plant_all, plant_bare, physics = rows[2][1], rows[3][1], rows[4][1]
    print("\ncost split of one physics step (from the rows above):")
    split = {
        "PyBullet stepSimulation": physics,
        "plant Python: FC (500 Hz), motors, forces, drag, contacts": plant_bare - physics,
        "sensors + EKF (80 / 30 Hz)": plant_all - plant_bare,
        f"TMDC controller ({ctrl_call:.0f} us per 80 Hz call)": ctrl_call * 80 / spec.physics_hz,
        "loop: estimate, scenario, trace": norec - plant_all - ctrl_call * 80 / spec.physics_hz,
        "recording (MCAP, 12 messages per call)": whole - norec,
    }
    for label, us in split.items():
        print(f"  {label:58s} {us:6.1f} us  {100 * us / whole:5.1f} %")
    if args.profile:
        run = loop_run(min(args.seconds, 20.0), None)
        prof = cProfile.Profile()
        prof.runcall(run.run)
        run.close()
        pstats.Stats(prof).sort_stats("tottime").print_stats(15)


if __name__ == "__main__":
    main()

"""Recorder write speed on the simulator's message mix (not a pytest module).

Run: ``.venv/bin/python tests/recording/bench_recorder.py [seconds_of_flight]``. One 80 Hz step
writes truth (3 msgs and /tf), estimate (3), imu (1), setpoint (3), command + diagnostics (2).
Inputs are built before timing, so only the Recorder is measured (open to close).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from tmdc_console.core import Command, Estimate, Setpoint
from tmdc_console.core.types import Diagnostics
from tmdc_console.plants.base import TruthState
from tmdc_console.recording import Recorder

RATE = 80.0
MSGS_PER_STEP = 13
REPEATS = 5


def make_inputs(steps: int) -> list[tuple]:
    rng = np.random.default_rng(0)
    out = []
    for i in range(steps):
        t = i / RATE
        v = rng.normal(size=(6, 3))
        truth = TruthState(t, v[0], v[1], v[2], np.array([1.0, 0.0, 0.0, 0.0]), v[3], rotor_thrust=np.full(4, 8.3), mass=3.4)
        est = Estimate(t, p=v[0], v=v[1], a=v[2], roll=0.01, pitch=-0.02, yaw=0.3, omega=v[3])
        diag = Diagnostics(v[4], v[5], v[2], 0.05, 52.0, frozenset({"thrust", "vel"} if i % 2 else {"thrust"}))
        cmd = Command(t, 52.0, 0.01, -0.02, 0.0, diag)
        out.append((t, truth, est, Setpoint.hover(), cmd, v[2], v[3]))
    return out


def bench(inputs: list[tuple], compression: bool) -> tuple[float, int]:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench"
        t0 = time.perf_counter()
        with Recorder(path, {"bench": True}, compression=compression) as rec:
            for t, truth, est, sp, cmd, acc, gyro in inputs:
                rec.truth(truth)
                rec.estimate(est)
                rec.imu(t, acc, gyro)
                rec.setpoint(t, sp)
                rec.command(cmd, "tmdc")
        elapsed = time.perf_counter() - t0
        size = (path / "bench.mcap").stat().st_size
    return elapsed, size


def main() -> None:
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 60.0
    inputs = make_inputs(int(seconds * RATE))
    n = len(inputs) * MSGS_PER_STEP
    runs: dict[bool, list[float]] = {False: [], True: []}
    sizes = {}
    bench(inputs, True)  # warm-up
    for _ in range(REPEATS):  # interleaved, so load from other processes hits both alike
        for compression in runs:
            elapsed, sizes[compression] = bench(inputs, compression)
            runs[compression].append(elapsed)
    for compression, times in runs.items():
        best, median = min(times), float(np.median(times))
        print(
            f"{'zstd' if compression else 'none'}: {n} msgs, best {best / n * 1e6:.2f} us/msg ({n / best:,.0f} msgs/s), "
            f"median {median / n * 1e6:.2f} us/msg ({n / median:,.0f} msgs/s), {sizes[compression] / n:.0f} B/msg on disk; "
            f"recording costs {best / seconds * 100:.2f} % of real time at 1x"
        )


if __name__ == "__main__":
    main()

"""Sweep throughput: cases per minute on 1 and 2 local workers, and what the Ray path adds.

    python tests/benchmarks/bench_sweep.py [--cases 16] [--seconds 6] [--no-ray]

Every case is the same short scenario (take-off, hover, one 15 N push) at a different
``tmaf.alpha_z``, so all cases cost about the same. Printed side by side in one run:

- cases/min on 1 worker (in this process) and on 2 worker processes, and their ratio;
- per-case overhead = wall time per case minus the mean CPU time a case's own flight took,
  for the local pool and for one local Ray instance (``num_cpus=2``), plus Ray's start-up.

Wall time is what a user waits; the machine's other load shows up in it, so compare the
columns of one run, not runs on different days.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from tmdc_console.sweep import sweep_from_mapping
from tmdc_console.sweep.run import run_sweep


def spec_for(scenario: Path, n: int) -> dict:
    return {
        "name": "bench_sweep",
        "scenario": str(scenario),
        "controllers": ["tmdc"],
        "seeds": [0],
        "design": "grid",
        "parameters": {"tmaf.alpha_z": {"values": [round(float(v), 4) for v in np.linspace(0.3, 0.9, n)]}},
        "metrics": {"push_peak_z": "event:push:*:peak_z"},
    }


def timed(spec, out: Path, **kw) -> tuple[float, float]:  # noqa: ANN001
    """(wall s, mean CPU s per case) for one fresh sweep."""
    t0 = time.perf_counter()
    res = run_sweep(spec, out, progress=False, **kw)
    wall = time.perf_counter() - t0
    cpu = float(np.mean([r["cpu_s"] for r in res["table"]]))
    assert res["ran"] == res["total"], "every case must be flown (fresh folder)"
    return wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=16, help="cases per configuration")
    ap.add_argument("--seconds", type=float, default=6.0, help="hover time of each case (s)")
    ap.add_argument("--no-ray", action="store_true", help="skip the Ray column")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmpd = Path(tmp)
        scenario = tmpd / "short_push.yaml"
        scenario.write_text(
            yaml.safe_dump(
                {
                    "name": "short_push",
                    "vehicle": "paper_quad",
                    "phases": [{"takeoff": {"z": 0.5, "vz": 0.4}}, {"hover": {"z": 0.5, "duration": args.seconds}}],
                    "events": [{"at": {"phase": "hover", "after": 2.0}, "push": {"force": [0, 0, -15], "duration": 0.3}}],
                }
            )
        )
        spec = sweep_from_mapping(spec_for(scenario, args.cases))
        rows: list[tuple[str, float, float, float]] = []
        for workers in (1, 2):
            wall, cpu = timed(spec, tmpd / f"local{workers}", workers=workers)
            rows.append((f"local pool, {workers} worker{'s' * (workers > 1)}", wall, cpu, wall / args.cases - cpu / workers))
        ray_start = None
        if not args.no_ray:
            import ray

            from tmdc_console.sweep.ray_runner import ray_runner

            t0 = time.perf_counter()
            ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
            ray_start = time.perf_counter() - t0
            try:
                timed(spec, tmpd / "ray_warm", runner=ray_runner(None))  # workers' first imports
                wall, cpu = timed(spec, tmpd / "ray", runner=ray_runner(None))
            finally:
                ray.shutdown()
            rows.append(("Ray, local instance, 2 CPUs (warm)", wall, cpu, wall / args.cases - cpu / 2))
    one = rows[0][1]
    print(f"{args.cases} cases of {args.seconds:.0f} s hover + push each\n")
    print(f"{'runner':<36} {'wall s':>7} {'cases/min':>10} {'vs 1 worker':>12} {'overhead/case ms':>17}")
    for label, wall, _cpu, over in rows:
        print(f"{label:<36} {wall:7.1f} {60 * args.cases / wall:10.1f} {one / wall:11.2f}x {1e3 * over:17.0f}")
    print(f"\nmean CPU per case: {rows[0][2]:.2f} s; overhead = wall/case - CPU/case / workers")
    if ray_start is not None:
        print(f"Ray start-up (ray.init, once per session): {ray_start:.1f} s")


if __name__ == "__main__":
    main()

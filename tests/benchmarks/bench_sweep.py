"""Sweep throughput: cases per minute on 1 and 2 local workers, and what the Ray path adds.

    python tests/benchmarks/bench_sweep.py [--cases 16] [--seconds 6] [--no-ray]
    python tests/benchmarks/bench_sweep.py --spec alpha_vs_rate [--before TREE] [--rounds 1]

``--spec NAME`` flies a shipped sweep (``sim/sweeps/NAME.yaml``) whole, fresh, on 1 and on 2
local workers, each in its own process, and prints simulated seconds per wall second (the sum
of every case's flown time over the sweep's wall time, pool start and tables included) and per
CPU second. ``--before TREE`` runs another checkout of the project (``git archive`` of an
earlier commit) in the same rounds, interleaved, for a before/after on one machine.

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
import json
import os
import subprocess
import sys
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


def timed(spec, out: Path, **kw) -> tuple[float, float]:
    """(wall s, mean CPU s per case) for one fresh sweep."""
    t0 = time.perf_counter()
    res = run_sweep(spec, out, progress=False, **kw)
    wall = time.perf_counter() - t0
    cpu = float(np.mean([r["cpu_s"] for r in res["table"]]))
    assert res["ran"] == res["total"], "every case must be flown (fresh folder)"
    return wall, cpu


HERE = Path(__file__).resolve()
REPO = HERE.parents[2]


def child_spec(name: str, workers: int, out: Path) -> dict:
    """Fly sweep ``name`` fresh into ``out``; wall and CPU time, simulated seconds."""
    from tmdc_console.sweep.run import run_sweep
    from tmdc_console.sweep.spec import load_sweep

    spec = load_sweep(name)
    t0, c0 = time.perf_counter(), time.process_time()
    res = run_sweep(spec, out, workers=workers, progress=False)
    wall = time.perf_counter() - t0
    rows = [json.loads(line)["row"] for line in (out / "cases.jsonl").read_text().splitlines() if line.strip()]
    sim = sum((r.get("metrics") or {}).get("duration_s") or 0.0 for r in rows)
    # CPU of every case (in the workers) plus this process's own (pool, tables, maps)
    cpu = sum(r.get("cpu_s") or 0.0 for r in rows) + (time.process_time() - c0 if workers > 1 else 0.0)
    return {"wall_s": wall, "sim_s": sim, "cpu_s": cpu, "cases": res["total"], "ran": res["ran"]}


def spec_throughput(args: argparse.Namespace) -> None:
    trees = [("this tree", REPO)] + ([("before", Path(args.before).resolve())] if args.before else [])
    results: dict[tuple[str, int], list[dict]] = {}
    for r in range(args.rounds):
        for workers in (1, 2):
            for label, tree in trees if r % 2 == 0 else trees[::-1]:
                with tempfile.TemporaryDirectory() as tmp:
                    res_file = Path(tmp) / "res.json"
                    cmd = [sys.executable, str(HERE), "--spec", args.spec, "--child-workers", str(workers)]
                    cmd += ["--child-out", str(res_file), "--child-dir", str(Path(tmp) / "sweep")]
                    proc = subprocess.run(cmd, env=dict(os.environ, PYTHONPATH=str(tree)), capture_output=True, text=True)
                    if proc.returncode != 0:
                        print(f"{label}, {workers} workers failed: {proc.stderr[-2000:]}", file=sys.stderr)
                        continue
                    res = json.loads(res_file.read_text())
                res["round"] = r
                results.setdefault((label, workers), []).append(res)
                print(f"round {r + 1}: {label}, {workers} worker(s): {res['wall_s']:.1f} s wall", file=sys.stderr)
    print(f"\nsweep {args.spec}, fresh, {args.rounds} round(s), medians\n")
    print(f"{'tree':<10} {'workers':>7} {'cases':>6} {'sim s':>7} {'wall s':>7} {'sim s / wall s':>15} {'sim s / CPU s':>14}")
    med = {}
    for (label, workers), rs in results.items():
        wall = float(np.median([x["wall_s"] for x in rs]))
        sps = float(np.median([x["sim_s"] / x["wall_s"] for x in rs]))
        spc = float(np.median([x["sim_s"] / x["cpu_s"] for x in rs]))
        med[(label, workers)] = sps
        print(f"{label:<10} {workers:>7} {rs[0]['cases']:>6} {rs[0]['sim_s']:>7.0f} {wall:>7.1f} {sps:>15.2f} {spc:>14.2f}")
    if args.before:
        for workers in (1, 2):
            a, b = med.get(("this tree", workers)), med.get(("before", workers))
            ours, theirs = results.get(("this tree", workers), []), results.get(("before", workers), [])
            if a and b:
                # each round's ratio: the two trees flew it minutes apart, so it carries that hour's load
                by_round = {y["round"]: y["sim_s"] / y["wall_s"] for y in theirs}
                rounds = [x["sim_s"] / x["wall_s"] / by_round[x["round"]] for x in ours if x["round"] in by_round]
                per = ", ".join(f"{r:.2f}x" for r in rounds)
                print(
                    f"speed-up over --before, {workers} worker(s): {a / b:.2f}x (ratio of the medians); "
                    f"by round {per}, median {float(np.median(rounds)):.2f}x"
                )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=16, help="cases per configuration")
    ap.add_argument("--seconds", type=float, default=6.0, help="hover time of each case (s)")
    ap.add_argument("--no-ray", action="store_true", help="skip the Ray column")
    ap.add_argument("--spec", default=None, help="fly this shipped sweep whole on 1 and 2 workers instead")
    ap.add_argument("--before", default=None, metavar="TREE", help="with --spec: another checkout, in the same rounds")
    ap.add_argument("--rounds", type=int, default=1, help="with --spec: interleaved rounds")
    ap.add_argument("--child-workers", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--child-out", help=argparse.SUPPRESS)
    ap.add_argument("--child-dir", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child_workers:
        Path(args.child_out).write_text(json.dumps(child_spec(args.spec, args.child_workers, Path(args.child_dir))))
        return
    if args.spec:
        spec_throughput(args)
        return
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

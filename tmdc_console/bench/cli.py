"""``tmdc-console bench``: the paper's experiments for every controller, tuned with equal effort."""

from __future__ import annotations

import argparse
from pathlib import Path


def _bench(args: argparse.Namespace) -> int:
    from .suite import run_bench

    if args.workers < 1:
        raise ValueError(f"--workers must be at least 1, got {args.workers}")
    doc = run_bench(
        out=args.out,
        quick=args.quick,
        workers=args.workers,
        skip_tuning=args.skip_tuning,
        budget=args.budget,
        progress=not args.quiet,
        niceness=args.nice,
        profiles_dir=args.profiles,
    )
    m = doc["meta"]
    out = Path(m["out_dir"])
    print(
        f"bench{' --quick' if m['quick'] else ''}: {m['runs']} runs ({m['unique_runs']} distinct) + {m.get('tuning_runs', 0)} tuning runs "
        f"in {m['wall_s'] / 60:.1f} min on {m['workers']} workers; {m['n_failures']} crashed or failed (see results.md)"
    )
    for name in ("results.md", "results.json", "readme_table.md", *m["figures"]):
        print(f"  {out / name}")
    for c, p in doc["profiles"].items():
        print(f"  profile {c}: {p}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "bench",
        help="benchmark TMDC, DA, MI, TMAF+GT and PX4-HTE on the paper's experiments, each tuned with the same budget",
        description=(
            "Tune every controller with the same trial budget and chatter limits (seeds 100-101), then fly the paper's "
            "results table, the payloads, take-off/hover/land per workspace (10 seeds) and the ablations for every "
            "controller on the same seeds (0-9), with the paper's gains and the tuned ones. Writes results.md, "
            "results.json, readme_table.md and figures; the tuned profiles go to sim/profiles/ (a full run) or "
            "OUT/profiles/ (--quick)."
        ),
    )
    p.add_argument("--quick", action="store_true", help="the ~2-minute smoke version: seed 0, fewer rows, a 2-trial tuning")
    p.add_argument(
        "--out", "-o", default=None, help="output folder (default: sim/bench/ for a full run, a temporary folder for --quick)"
    )
    p.add_argument("--workers", "-j", type=int, default=2, help="worker processes, one per core (default: 2)")
    p.add_argument(
        "--skip-tuning", action="store_true", help="reuse the shipped profiles sim/profiles/tuned_*.yaml instead of tuning"
    )
    p.add_argument(
        "--profiles",
        default=None,
        help="folder for the tuned profiles (default: sim/profiles/ for a full run, OUT/profiles/ for --quick)",
    )
    p.add_argument("--budget", type=int, default=None, help="tuning trials per controller (default: 24; --quick: 2)")
    p.add_argument("--nice", type=int, default=0, help="add this to the workers' nice value (e.g. 10 on a shared machine)")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bars")
    p.set_defaults(func=_bench)

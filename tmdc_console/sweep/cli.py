"""``tmdc-console sweep SPEC`` and ``tmdc-console autotune SPEC``: many seeded runs, locally or on Ray."""

from __future__ import annotations

import argparse
import os
from pathlib import Path


def _runner(args: argparse.Namespace):  # noqa: ANN202
    if args.ray:
        from .ray_runner import ray_runner

        return ray_runner(args.ray)
    from .run import local_runner

    return local_runner


def _sweep(args: argparse.Namespace) -> int:
    from ..profiles import load_profile
    from .run import run_sweep
    from .spec import load_sweep

    spec = load_sweep(args.spec)
    out = Path(args.out or Path("logs") / spec.folder / spec.name)
    mark = {label: load_profile(path)[0] for label, path in args.mark}
    res = run_sweep(spec, out, workers=args.workers, runner=_runner(args), progress=not args.quiet, mark=mark)
    crashes = sum(1 for r in res["table"] if r["crash"])
    print(f"{spec.name}: {res['total']} cases ({res['ran']} flown now, {res['skipped']} already done), {crashes} crashed")
    for name, path in res["files"].items():
        print(f"{name:>10}: {path}")
    return 0


def _autotune(args: argparse.Namespace) -> int:
    from .autotune import autotune
    from .spec import load_tune

    ts = load_tune(args.spec)
    out = Path(args.out or Path("logs") / ts.folder / ts.name)
    save = Path(args.save_profile) if args.save_profile else None
    rep = autotune(ts, out, workers=args.workers, runner=_runner(args), progress=not args.quiet, save_as=save)
    h = rep["holdout"]
    print(f"{ts.name}: {ts.trials} trials; held-out cost {h['before']:.4g} -> {h['after']:.4g}")
    print(f"best gains: {rep['best']['params']}")
    print(f"   profile: {rep['profile']}" + (f" (and {save})" if save else ""))
    print(f"    report: {out / 'autotune.json'}, {rep['plot']}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    for name, fn, what in (
        (
            "sweep",
            _sweep,
            "a grid / random / one-at-a-time sweep of gains, rates, jitter, payloads, pushes or wind: one table, heat maps",
        ),
        (
            "autotune",
            _autotune,
            "search gains (Optuna) to minimise a cost over a scenario suite; writes a profile, checked on held-out seeds",
        ),
    ):
        p = sub.add_parser(name, help=what)
        p.add_argument("spec", help="a spec file, or a name in sim/sweeps/")
        p.add_argument(
            "--out", default=None, help="result folder (default logs/sweeps/NAME or logs/autotune/NAME; a sweep resumes there)"
        )
        p.add_argument("--workers", type=int, default=os.cpu_count() or 2, help="local processes (default: all cores)")
        p.add_argument("--ray", default=None, metavar="ADDRESS", help="run on Ray instead: a cluster address, 'auto', or 'local'")
        p.add_argument("--quiet", "-q", action="store_true")
        if name == "sweep":
            p.add_argument(
                "--mark",
                nargs=2,
                action="append",
                default=[],
                metavar=("LABEL", "PROFILE"),
                help="also mark a profile's gains on the maps, with this label (repeatable)",
            )
        if name == "autotune":
            p.add_argument("--save-profile", default=None, help="also write the tuned profile here (e.g. sim/profiles/mine.yaml)")
        p.set_defaults(func=fn)

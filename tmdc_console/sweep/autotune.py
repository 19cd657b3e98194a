"""Auto-tune: search gains (Optuna's TPE) to minimise a declared cost over a scenario suite,
then report the best gains as a profile with before/after metrics on held-out seeds.

The spec (:class:`~.spec.TuneSpec`, its YAML in :mod:`.spec`) names the suite, the space, the
cost and the seeds. Every trial is a set of ordinary cases (suite x tuning seeds) flown by the
sweep's runner, so the same spec tunes on the local pool or on a Ray cluster.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..core.gains import round_to_step
from ..flights.case import Case, crashed, metric_value, resolve_gains
from ..jsonio import json_default
from ..profiles import save_profile
from .progress import BEST_SO_FAR, write_progress
from .run import Runner, local_runner
from .spec import Cost, SweepError, TuneSpec


def suite_cost(rows: list[dict[str, Any]], cost: Cost) -> tuple[float, dict[str, Any]]:
    """The cost of one gain set: per seed, the worst (or mean) metric over the suite, a
    crashed run costing ``crash_penalty``; then the mean over seeds."""
    by_seed: dict[int, list[float]] = {}
    detail = {"crashes": 0, "chatter_over": 0, "values": {}}
    for row in rows:
        seed = row["case"]["seed"]
        vals: list[float] = []
        if crashed(row):
            detail["crashes"] += 1
            vals.append(cost.crash_penalty)
        else:
            for m in cost.metrics:
                v = metric_value(row, m)
                if v is not None:
                    vals.append(v)
                    detail["values"].setdefault(f"{row['case']['scenario']}|{m}", []).append(v)
            chatter = (row.get("extra") or {}).get("chatter_thrust_pct")
            if cost.chatter_limit is not None and chatter is not None and chatter > cost.chatter_limit:
                detail["chatter_over"] += 1
                vals = [v + cost.chatter_penalty for v in vals] or [cost.chatter_penalty]
        by_seed.setdefault(seed, []).extend(vals)
    per_seed = [(max(v) if cost.reduce == "max" else float(np.mean(v))) if v else cost.crash_penalty for v in by_seed.values()]
    return float(np.mean(per_seed)) if per_seed else math.inf, detail


def _cases(ts: TuneSpec, overrides: dict[str, float], seeds: list[int]) -> list[Case]:
    return [
        Case(
            scenario=sc,
            controller=ts.controller,
            seed=s,
            gains=ts.base,
            overrides=overrides,
            vehicle=ts.vehicle,
            max_time=ts.max_time,
        )
        for sc in ts.suite
        for s in seeds
    ]


def autotune(
    ts: TuneSpec, out: Path, workers: int = 2, runner: Runner = local_runner, progress: bool = True, save_as: Path | None = None
) -> dict[str, Any]:
    """Search, then evaluate base vs best on the held-out seeds; write the profile and a report."""
    import optuna  # noqa: PLC0415 - optuna loads only when this runs

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    out.mkdir(parents=True, exist_ok=True)
    base = resolve_gains(ts.base)
    space = ts.search_space(base)
    if not space:
        raise SweepError(f"{ts.source or ts.name}: nothing to search (the blocks have no gains this suite can see)")
    study = optuna.create_study(direction="minimize", sampler=optuna.samplers.TPESampler(seed=ts.sampler_seed))
    start = {k: min(max(float(base.get(k)), lo), hi) for k, (lo, hi, _) in space.items()}
    study.enqueue_trial(start)  # trial 0: where the user starts
    history = []
    total, done = ts.runs, 0
    best: dict[str, Any] | None = None
    for n in range(ts.trials):
        write_progress(out, done, total, f"trial {n + 1}/{ts.trials}", best)
        trial = study.ask()
        params = {k: trial.suggest_float(k, lo, hi, log=log) for k, (lo, hi, log) in space.items()}
        overrides = {k: round_to_step(k, v, *space[k][:2]) for k, v in params.items()}
        rows = runner(_cases(ts, overrides, ts.seeds.tune), workers, progress=progress, desc=f"trial {n + 1}/{ts.trials}")
        done += len(rows)
        c, detail = suite_cost(rows, ts.cost)
        study.tell(trial, c)
        history.append(
            {"trial": n, "params": overrides, "cost": c, "crashes": detail["crashes"], "chatter_over": detail["chatter_over"]}
        )
        if best is None or c < best["cost"]:  # a profile to load now, and what is left if the run is cancelled
            best = history[-1]
            save_profile(
                out / BEST_SO_FAR,
                base.with_updates(best["params"]),
                {"name": f"{ts.name} best so far", "preset": ts.controller, "trial": n, "cost": c, "trials_done": n + 1},
            )
    best = min(history, key=lambda h: h["cost"])
    write_progress(out, done, total, "held-out seeds: base")
    before_rows = runner(_cases(ts, {}, ts.seeds.holdout), workers, progress=progress, desc="held-out: base")
    write_progress(out, done + len(before_rows), total, "held-out seeds: best")
    after_rows = runner(_cases(ts, best["params"], ts.seeds.holdout), workers, progress=progress, desc="held-out: best")
    before, bd = suite_cost(before_rows, ts.cost)
    after, ad = suite_cost(after_rows, ts.cost)
    tuned = base.with_updates(best["params"])
    meta = {
        "name": ts.name,
        "controller": ts.controller,
        "tuned_by": "tmdc-console autotune (Optuna TPE)",
        "suite": ts.suite,
        "trials": ts.trials,
        "tuning_seeds": ts.seeds.tune,
        "holdout_seeds": ts.seeds.holdout,
        "cost": ts.cost.model_dump(),
        "holdout_cost_before": before,
        "holdout_cost_after": after,
    }
    profile = save_profile(out / "best_profile.yaml", tuned, meta | {"preset": ts.controller})
    if save_as is not None:
        save_profile(save_as, tuned, meta | {"preset": ts.controller})
    report = {
        "spec": ts.model_dump(mode="json"),
        "space": {k: list(v) for k, v in space.items()},
        "history": history,
        "best": best,
        "holdout": {"before": before, "after": after, "before_detail": bd, "after_detail": ad},
        "profile": str(profile),
    }
    (out / "autotune.json").write_text(json.dumps(report, indent=1, default=json_default), encoding="utf-8")
    report["plot"] = str(_plot(history, before, after, out))
    write_progress(out, total, total, "done")
    return report


def _plot(history: list[dict[str, Any]], before: float, after: float, out: Path) -> Path:
    import matplotlib  # noqa: PLC0415 - matplotlib loads only when this runs

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415 - matplotlib loads only when this runs

    costs = [h["cost"] for h in history]
    fig, ax = plt.subplots(figsize=(7, 3.5), constrained_layout=True)
    ax.plot(range(len(costs)), costs, "o", ms=4, label="trial cost (tuning seeds)")
    ax.plot(range(len(costs)), np.minimum.accumulate(costs), "-", label="best so far")
    ax.axhline(before, color="grey", ls="--", label=f"held-out, start: {before:.3g}")
    ax.axhline(after, color="green", ls="--", label=f"held-out, tuned: {after:.3g}")
    ax.set_xlabel("trial")
    ax.set_ylabel("cost")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    path = out / "autotune.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path

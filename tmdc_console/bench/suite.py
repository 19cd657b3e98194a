"""The whole benchmark: tune every controller with the same budget, fly every row, write the results.

    run_bench(out="sim/bench", workers=2)          # the full run (17-25 min on 2 cores)
    run_bench(out=tmp, quick=True)                  # the 2-minute smoke version

Outputs in ``out``: ``results.json`` (every cell's per-seed values, the cases that produced
them, the gains, the tuning trials, rankings, failures, cost), ``results.md`` (the tables),
``readme_table.md`` (the tables ``docs/benchmark.md`` quotes) and the figures (PNG). The tuned profiles
go to ``sim/profiles/tuned_<controller>.yaml`` on a full run and to ``out/profiles/`` on a
quick one, so a smoke run never overwrites the shipped profiles.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import pickle
import platform
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .. import __version__
from ..core import Gains
from ..flights.case import REPO_ROOT, Case
from ..flights.pool import run_cases
from ..loop.headless import git_commit
from ..profiles import load_profile, save_profile
from . import experiments as X
from . import figures, markdown, results_json, stats
from .readme_table import readme_tables
from .tuner import CHATTER_LIMITS, SPACES, TUNE_SCENARIO, TUNE_SCENARIO_QUICK, ChatterConstrainedRmse, tune_many

FULL_BUDGET = 24  # trials per controller
QUICK_BUDGET = 2
QUICK_TUNING_SEEDS = [100]
DEFAULT_OUT = REPO_ROOT / "sim" / "bench"
PROFILES_DIR = REPO_ROOT / "sim" / "profiles"
RAW_DIR = Path(tempfile.gettempdir())  # raw rows of each run, outside the repository: tmdc-bench-raw-PID.pkl


def profile_path(profiles_dir: Path, controller: str) -> Path:
    return Path(profiles_dir) / f"tuned_{controller}.yaml"


def _rel(p: Path) -> str:
    """A path relative to the repository when it lies inside it (portable results.json)."""
    p = Path(p).resolve()
    try:
        return str(p.relative_to(REPO_ROOT))
    except ValueError:
        return str(p)


def plan_jobs(
    rows: Sequence[dict[str, Any]], quick: bool, profiles: dict[str, str], controllers: Sequence[str] = X.CONTROLLERS
) -> list[dict[str, Any]]:
    """One job per (row, controller, gain set, seed): ``{"row", "controller", "gain_set", "seed", "case"}``."""
    plot_rows = {p["row"] for p in X.PLOTS}
    jobs = []
    for row in rows:
        for ctrl in row["controllers"]:
            if ctrl not in controllers:
                continue
            for gs in X.row_gain_sets(row, quick):
                for seed in X.row_seeds(row, quick):
                    case = Case(
                        scenario=row["scenario"],
                        controller=ctrl,
                        seed=seed,
                        gains=profiles[ctrl] if gs == "tuned" else None,
                        overrides={**X.model_overrides(ctrl, row["scenario"]), **(row.get("overrides") or {})},
                        tag=f"{row['id']}|{ctrl}|{gs}",
                        keep_trace=row["id"] in plot_rows and seed == X.PLOT_SEED,
                    )
                    jobs.append({"row": row["id"], "controller": ctrl, "gain_set": gs, "seed": seed, "case": case})
    return jobs


def _key(case: Case) -> str:
    d = case.to_dict()
    d.pop("tag")
    d.pop("keep_trace")
    return json.dumps(d, sort_keys=True, default=str)


def run_jobs(jobs: Sequence[dict[str, Any]], workers: int, progress: bool, niceness: int) -> list[dict[str, Any]]:
    """Fly the jobs, each distinct case once (e.g. the rate ablation at x1 is the table's push row)."""
    uniq: dict[str, Case] = {}
    for j in jobs:
        k = _key(j["case"])
        c = uniq.get(k)
        if c is None or (j["case"].keep_trace and not c.keep_trace):
            uniq[k] = j["case"]
    keys = list(uniq)
    rows = run_cases([uniq[k] for k in keys], workers, progress=progress, desc="bench", niceness=niceness)
    by = dict(zip(keys, rows, strict=True))
    return [by[_key(j["case"])] for j in jobs]


def gains_table(profiles: dict[str, str]) -> list[dict[str, Any]]:
    """Every searched key: the paper's value and each tuned profile's value."""
    tuned = {c: load_profile(REPO_ROOT / p if not Path(p).is_absolute() else p)[0] for c, p in profiles.items()}
    keys: list[str] = []
    for c in X.CONTROLLERS:
        for prm in SPACES[c]:
            for k in prm["keys"]:
                if k not in keys:
                    keys.append(k)
    paper = Gains()
    out = []
    for k in keys:
        searched = {c for c in X.CONTROLLERS if any(k in prm["keys"] for prm in SPACES[c])}
        out.append(
            {
                "key": k,
                "paper": float(paper.get(k)),
                "tuned": {c: (float(tuned[c].get(k)) if c in searched and c in tuned else None) for c in X.CONTROLLERS},
            }
        )
    return out


def run_bench(
    out: str | Path | None = None,
    quick: bool = False,
    workers: int = 2,
    skip_tuning: bool = False,
    budget: int | None = None,
    progress: bool = True,
    niceness: int = 0,
    profiles_dir: str | Path | None = None,
) -> dict[str, Any]:
    """Run the benchmark and write its outputs; returns the results document (results.json)."""
    t0, c0 = time.perf_counter(), time.process_time()
    out_dir = Path(out) if out else (Path(tempfile.mkdtemp(prefix="tmdc-bench-quick-")) if quick else DEFAULT_OUT)
    out_dir.mkdir(parents=True, exist_ok=True)
    if profiles_dir is None:
        profiles_dir = PROFILES_DIR if (not quick or skip_tuning) else out_dir / "profiles"
    profiles_dir = Path(profiles_dir)
    budget = budget or (QUICK_BUDGET if quick else FULL_BUDGET)
    tuning_seeds = QUICK_TUNING_SEEDS if quick else X.TUNING_SEEDS
    objective = ChatterConstrainedRmse()
    tuning: dict[str, Any] = {}
    tuning_cpu = 0.0
    profiles: dict[str, str] = {}
    t_tune = time.perf_counter()
    if skip_tuning:
        for c in X.CONTROLLERS:
            p = profile_path(profiles_dir, c)
            if not p.is_file():
                raise FileNotFoundError(f"{p}: no tuned profile to reuse; run `tmdc-console bench` without --skip-tuning first")
            _, meta = load_profile(p)
            tuning[c] = {"meta": meta, "reused": _rel(p)}
            profiles[c] = _rel(p)
    else:
        scenario = TUNE_SCENARIO_QUICK if quick else TUNE_SCENARIO
        tune_rows: list[dict[str, Any]] = []

        def runner(cases: Sequence[Case], w: int) -> list[dict[str, Any]]:
            rows = run_cases(cases, w, progress=progress, desc=f"tuning ({len(cases)} runs)", niceness=niceness)
            tune_rows.extend(rows)
            return rows

        results = tune_many(X.CONTROLLERS, budget, tuning_seeds, objective, scenario=scenario, workers=workers, runner=runner)
        tuning_cpu = sum(r["cpu_s"] for r in tune_rows)
        tuning_sim = sum((r.get("metrics") or {}).get("duration_s", 0.0) for r in tune_rows)
        for c, res in results.items():
            meta = res.meta()
            meta["date_utc"] = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d")
            meta["git_commit"] = git_commit()
            p = save_profile(profile_path(profiles_dir, c), res.gains(), meta, only_changes=True)
            profiles[c] = _rel(p)
            d = res.to_dict()
            d.pop("scenario")
            tuning[c] = d
        tuning["_cost"] = {
            "runs": len(tune_rows),
            "cpu_s": tuning_cpu,
            "sim_s": tuning_sim,
            "wall_s": time.perf_counter() - t_tune,
        }
        tuning["_scenario"] = dict(scenario)
    # ---- evaluation ----
    specs = X.rows_for(quick)
    jobs = plan_jobs(specs, quick, profiles)
    t_eval = time.perf_counter()
    rows = run_jobs(jobs, workers, progress, niceness)
    raw = {
        "quick": quick,
        "workers": workers,
        "skip_tuning": skip_tuning,
        "budget": budget,
        "tuning_seeds": list(tuning_seeds),
        "tuning": tuning,
        "tuning_cpu": tuning_cpu,
        "profiles": profiles,
        "jobs": [{**j, "case": j["case"].to_dict()} for j in jobs],
        "rows": rows,
        "eval_wall": time.perf_counter() - t_eval,
        "wall_s_runs": time.perf_counter() - t0,
        "cpu_parent": time.process_time() - c0,
        "git_commit": git_commit(),
        "date_utc": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M"),
    }
    # the raw rows survive a failure of the report (regenerate with write_outputs(load_raw(), out))
    with open(RAW_DIR / f"tmdc-bench-raw-{os.getpid()}.pkl", "wb") as fh:
        pickle.dump(raw, fh)
    return write_outputs(raw, out_dir)


def load_raw(path: str | Path = "") -> dict[str, Any]:
    """The raw rows of a run: ``path``, or the newest ``tmdc-bench-raw-*.pkl`` in :data:`RAW_DIR`."""
    if not path:
        dumps = sorted(RAW_DIR.glob("tmdc-bench-raw-*.pkl"), key=lambda p: p.stat().st_mtime)
        if not dumps:
            raise FileNotFoundError(f"no tmdc-bench-raw-*.pkl in {RAW_DIR}")
        path = dumps[-1]
    with open(path, "rb") as fh:
        return pickle.load(fh)


def write_outputs(raw: dict[str, Any], out_dir: str | Path) -> dict[str, Any]:
    """Cells, rankings, results.json, results.md, readme_table.md and figures from a run's raw rows."""
    t_write = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    quick, tuning, profiles = raw["quick"], raw["tuning"], raw["profiles"]
    jobs = [{**j, "case": Case.from_dict(j["case"])} for j in raw["jobs"]]
    rows = raw["rows"]
    objective = ChatterConstrainedRmse()
    tuning_cpu, eval_wall, workers = raw["tuning_cpu"], raw["eval_wall"], raw["workers"]
    specs = X.rows_for(quick)
    res_rows = stats.assemble(specs, jobs, rows)
    derived = stats.derived_lines(res_rows)
    rank = stats.rankings(res_rows)
    fails = stats.failures(jobs, rows)
    distinct = {id(r): r for r in rows}
    eval_cpu = sum(r["cpu_s"] for r in distinct.values())
    sim_s = sum((r.get("metrics") or {}).get("duration_s", 0.0) for r in distinct.values())
    budget, skip_tuning, tuning_seeds = raw["budget"], raw["skip_tuning"], raw["tuning_seeds"]
    doc: dict[str, Any] = {
        "meta": {
            "project": "tmdc-console",
            "version": __version__,
            "git_commit": raw["git_commit"],
            "date_utc": raw["date_utc"],
            "python": sys.version.split()[0],
            "platform": platform.platform(),
            "quick": quick,
            "workers": workers,
            "controllers": list(X.CONTROLLERS),
            "gain_sets": list(X.GAIN_SETS),
            "seeds": {
                "main": X.SEEDS["quick"] if quick else X.SEEDS["main"],
                "thl": X.SEEDS["quick"] if quick else X.SEEDS["thl"],
                "ablation": X.SEEDS["quick"] if quick else X.SEEDS["ablation"],
                "tuning": list(tuning_seeds),
            },
            "chatter_limits": dict(CHATTER_LIMITS),
            "tuning_budget_trials": budget,
            "skip_tuning": skip_tuning,
            "runs": len(jobs),
            "unique_runs": len(distinct),
            "n_failures": len(fails),
            "eval_wall_s": eval_wall,
            "eval_cpu_s": eval_cpu,
            "sim_s": sim_s,
            "tuning_cpu_s": tuning_cpu,
            "tuning_wall_s": (tuning.get("_cost") or {}).get("wall_s", 0.0),
            "tuning_sim_s": (tuning.get("_cost") or {}).get("sim_s", 0.0),
            "tuning_runs": (tuning.get("_cost") or {}).get("runs", 0),
        },
        "profiles": profiles,
        "gains": {
            "objective": objective.describe(),
            "table": gains_table(profiles),
            "spaces": {c: SPACES[c] for c in X.CONTROLLERS},
        },
        "tuning": tuning,
        "rows": res_rows,
        "derived": derived,
        "rankings": rank,
        "failures": fails,
    }
    # ---- figures and files ----
    traces = {(j["row"], j["controller"], j["gain_set"]): r["trace"] for j, r in zip(jobs, rows, strict=True) if r.get("trace")}
    figs = figures.plot_traces(traces, out_dir, X.GAIN_SETS)
    for f in (
        figures.plot_ablations(res_rows, rank, out_dir),
        figures.plot_summary(res_rows, out_dir, X.GAIN_SETS),
        figures.plot_tuning(tuning, out_dir),
    ):
        if f is not None:
            figs.append(f)
    doc["meta"]["figures"] = [p.name for p in figs]
    doc["meta"]["wall_s"] = raw["wall_s_runs"] + (time.perf_counter() - t_write)
    doc["meta"]["cpu_s"] = raw["cpu_parent"] + eval_cpu + tuning_cpu
    results_json.write_json(doc, out_dir / "results.json")
    markdown.write_markdown(doc, out_dir / "results.md")
    (out_dir / "readme_table.md").write_text(readme_tables(doc), encoding="utf-8")
    doc["meta"]["out_dir"] = str(out_dir)
    return doc

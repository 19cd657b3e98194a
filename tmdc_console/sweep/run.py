"""Run a sweep: every case once, resumable, into one table (CSV + JSON) with maps and plots.

The out folder holds ``cases.jsonl`` -- one finished case per line, appended and flushed as
each run ends -- so an interrupted sweep restarts where it stopped: a case whose key is
already there is never flown again. The table, maps and plots are rebuilt from that file.
"""

from __future__ import annotations

import csv
import importlib
import json
import math
import multiprocessing as mp
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..core import GainError, Gains
from ..flights.batch import world_size
from ..flights.case import Case, crashed, metric_unit, metric_value, resolve_gains
from ..flights.pool import run_cases
from ..jsonio import json_default
from .design import build_cases, case_key
from .progress import write_progress
from .spec import SweepSpec

Runner = Callable[..., list[dict[str, Any]]]


def local_runner(
    cases: Sequence[Case],
    workers: int,
    progress: bool = True,
    desc: str = "sweep",
    on_row: Callable[[int, dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Local processes; cases that share a vehicle and workspace fly several vehicles per
    PyBullet world, each world kept full (:mod:`tmdc_console.flights.batch`: the same rows as one by one). While
    the last cases fly, the core a finished worker leaves warms the plotting for the maps."""

    return run_cases(
        cases, workers=workers, progress=progress, desc=desc, on_row=on_row,
        batch=world_size(len(cases), workers), on_idle=_warm_plotting,
    )  # fmt: skip


def _warm_plotting() -> None:
    """Import matplotlib's Figure in a background thread (half a second of CPU, on a free core)."""
    threading.Thread(target=importlib.import_module, args=("matplotlib.figure",), daemon=True).start()


def _load_done(path: Path) -> dict[str, dict[str, Any]]:
    done: dict[str, dict[str, Any]] = {}
    if not path.exists():
        return done
    with path.open(encoding="utf-8") as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            try:
                item = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut by the interruption: that case simply runs again
            done[item["key"]] = item
    return done


def run_sweep(
    spec: SweepSpec,
    out: Path,
    workers: int = 2,
    runner: Runner = local_runner,
    progress: bool = True,
    limit: int | None = None,
    mark: dict[str, Gains] | None = None,
) -> dict[str, Any]:
    """Fly every case of ``spec`` not already in ``out/cases.jsonl``; write the table.

    limit: fly at most this many new cases (then stop, as an interruption would).
    mark: more gains to mark on the maps, by label (the console marks its own live gains).
    Returns {"table": rows, "ran": n new, "skipped": n resumed, "files": {...}}.
    """
    out.mkdir(parents=True, exist_ok=True)
    (out / "spec.yaml").write_text(yaml.safe_dump(spec.model_dump(mode="json"), sort_keys=False), encoding="utf-8")
    jsonl = out / "cases.jsonl"
    done = _load_done(jsonl)
    planned = build_cases(spec)
    keyed = [(case_key(c), p, c) for p, c in planned]
    todo = [(k, p, c) for k, p, c in keyed if k not in done]
    skipped = len(keyed) - len(todo)
    if limit is not None:
        todo = todo[:limit]
    n_done = skipped
    write_progress(out, n_done, len(keyed), f"{skipped} already done" if skipped else "flying")
    with jsonl.open("a", encoding="utf-8") as f:

        def on_row(i: int, row: dict[str, Any]) -> None:
            nonlocal n_done
            k, p, c = todo[i]
            item = {"key": k, "point": p, "controller": c.controller, "seed": c.seed, "row": _strip(row)}
            f.write(json.dumps(item, default=json_default) + "\n")
            f.flush()
            done[k] = item
            n_done += 1
            write_progress(out, n_done, len(keyed), "flying")

        if todo:
            runner([c for _, _, c in todo], workers, progress=progress, desc=f"sweep {spec.name}", on_row=on_row)
    table = [_table_row(spec, done[k]) for k, _, _ in keyed if k in done]
    files = write_table(spec, table, out)
    files.update(write_maps(spec, table, out, mark))
    if spec.design == "oat":
        plot = plot_oat(spec, table, out)
        if plot is not None:
            files["oat"] = plot
    write_progress(out, n_done, len(keyed), "done" if n_done == len(keyed) else "stopped")
    return {"table": table, "ran": len(todo), "skipped": skipped, "total": len(keyed), "files": files}


def _strip(row: dict[str, Any]) -> dict[str, Any]:
    return {k: row.get(k) for k in ("ok", "error", "metrics", "extra", "cpu_s", "wall_s")}


def _table_row(spec: SweepSpec, item: dict[str, Any]) -> dict[str, Any]:
    row = item["row"]
    out: dict[str, Any] = {"controller": item["controller"], "seed": item["seed"]}
    for name in spec.parameters:
        out[name] = item["point"].get(name)
    for mname, path in spec.metrics.items():
        out[mname] = metric_value(row, path)
    out["crash"] = crashed(row)
    out["crash_reason"] = (
        ((row.get("metrics") or {}).get("crash") or {}).get("reason")
        if row.get("ok")
        else (row.get("error") or "").splitlines()[0]
    )
    out["cpu_s"] = row.get("cpu_s")
    return out


def write_table(spec: SweepSpec, table: list[dict[str, Any]], out: Path) -> dict[str, Path]:
    cols = ["controller", "seed", *spec.parameters, *spec.metrics, "crash", "crash_reason", "cpu_s"]
    csv_path = out / "results.csv"
    with csv_path.open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        for r in table:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in cols})
    json_path = out / "results.json"
    json_path.write_text(
        json.dumps({"spec": spec.model_dump(mode="json"), "rows": table}, indent=1, default=json_default), encoding="utf-8"
    )
    return {"csv": csv_path, "json": json_path}


def _aggregate(values: list[float | None], crashes: list[bool], metric: str) -> float:
    if metric == "crash_rate":
        return float(np.mean(crashes)) if crashes else math.nan
    good = [v for v, c in zip(values, crashes, strict=True) if v is not None and not c]
    return float(np.mean(good)) if good else math.nan


def write_maps(spec: SweepSpec, table: list[dict[str, Any]], out: Path, mark: dict[str, Gains] | None = None) -> dict[str, Path]:
    """One heat map per ``maps`` entry and controller: mean over seeds (crashed runs count in
    crash_rate only), marking the paper's gains, the base profile's and those in ``mark``. With several maps and a fork-capable OS, all but the first are drawn at
    once in forked processes (a map is 0.2-0.4 s of CPU, after the last case); a map whose
    process fails is drawn here instead, so an error still says what went wrong."""
    if not spec.maps:
        return {}
    # a Figure renders to a file on its own: pyplot (and its backend machinery) would add ~0.6 s
    from matplotlib.figure import Figure  # noqa: F401, PLC0415 - imported before forking, the children share it

    (out / "maps").mkdir(exist_ok=True)
    jobs = []  # (file key, path, title, metric, x name, y name, xs, ys, grid)
    for i, m in enumerate(spec.maps):
        for ctrl in [m.controller] if m.controller else spec.controllers:
            rows = [r for r in table if r["controller"] == ctrl]
            xs = sorted({r[m.x] for r in rows if r.get(m.x) is not None})
            ys = sorted({r[m.y] for r in rows if r.get(m.y) is not None})
            if not xs or not ys:
                continue
            grid = np.full((len(ys), len(xs)), np.nan)
            for iy, y in enumerate(ys):
                for ix, x in enumerate(xs):
                    cell = [r for r in rows if r.get(m.x) == x and r.get(m.y) == y]
                    grid[iy, ix] = _aggregate([r.get(m.metric) for r in cell], [r["crash"] for r in cell], m.metric)
            path = out / "maps" / f"map{i}_{m.metric}_{ctrl}.png"
            shown = {"the paper's gains": Gains()}
            if spec.gains.get(ctrl):
                shown["base profile"] = resolve_gains(spec.gains[ctrl])
            marks = _marks(m.x, m.y, xs, ys, shown | (mark or {}))
            label = f"{m.metric} ({metric_unit(spec.metrics.get(m.metric, m.metric))})"
            jobs.append((f"map{i}_{ctrl}", path, f"{spec.name}: {m.metric} [{ctrl}]", label, m.x, m.y, xs, ys, grid, marks))
    forked = []
    if len(jobs) > 1 and "fork" in mp.get_all_start_methods():
        ctx = mp.get_context("fork")
        for job in jobs[1:]:
            proc = ctx.Process(target=_draw_map, args=job[1:], daemon=True)
            proc.start()
            forked.append((proc, job))
    for job in jobs[: 1 if forked else len(jobs)]:
        _draw_map(*job[1:])
    for proc, job in forked:
        proc.join()
        if proc.exitcode != 0:
            _draw_map(*job[1:])
    return {job[0]: job[1] for job in jobs}


#: what a map's axes take when nobody sweeps them: the scenario parameters' nominal values
NOMINAL = {"rates.scale": 1.0, "rates.jitter_ms": 0.0, "battery.factor": 1.0}


def _nominal(key: str, gains: Gains) -> float | None:
    """The value of sweep parameter ``key`` under ``gains`` (a gain), or its nominal value (a
    scenario parameter with one), else None."""
    if key in NOMINAL:
        return NOMINAL[key]
    try:
        return float(gains.get(key))
    except GainError:
        return None


def _marks(x: str, y: str, xs: list, ys: list, shown: dict[str, Gains]) -> list[tuple[str, float, float]]:
    """Where each of ``shown`` (label: gains) falls on a map: (label, x, y) in the map's cell
    coordinates, for each inside it and not on the same spot as one before it."""
    out = []
    for label, gains in shown.items():
        vx, vy = _nominal(x, gains), _nominal(y, gains)
        if vx is None or vy is None or not (xs[0] <= vx <= xs[-1] and ys[0] <= vy <= ys[-1]):
            continue
        cx = float(np.interp(vx, xs, range(len(xs)))) if len(xs) > 1 else 0.0
        cy = float(np.interp(vy, ys, range(len(ys)))) if len(ys) > 1 else 0.0
        if not any(abs(cx - m[1]) < 1e-9 and abs(cy - m[2]) < 1e-9 for m in out):
            out.append((label, cx, cy))
    return out


#: how the marked gains are drawn, in order (the paper's, a base profile's, the console's)
MARKERS = ("*", "o", "s")


def _draw_map(
    path: Path,
    title: str,
    metric: str,
    x_name: str,
    y_name: str,
    xs: list,
    ys: list,
    grid: np.ndarray,
    marks: list[tuple[str, float, float]] = (),
) -> None:
    """One heat map of ``grid`` (rows ys, columns xs), each cell labelled with its value, the
    colour bar with the metric's unit, and ``marks`` (where the paper's gains lie, ...)."""
    from matplotlib.figure import Figure  # noqa: PLC0415 - matplotlib loads only when this runs

    fig = Figure(figsize=(max(6.4, 1.6 + 0.9 * len(xs)), max(4.2, 1.2 + 0.7 * len(ys))), layout="constrained")
    ax = fig.subplots()
    im = ax.imshow(grid, origin="lower", cmap="viridis_r" if not metric.startswith("crash_rate") else "Reds", aspect="auto")
    ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
    ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
    ax.set_xlabel(x_name)
    ax.set_ylabel(y_name)
    for iy in range(len(ys)):
        for ix in range(len(xs)):
            v = grid[iy, ix]
            # dark text on light cells, light on dark (by the cell colour's luminance)
            r, g, b, _ = im.cmap(im.norm(v)) if math.isfinite(v) else (1, 1, 1, 1)
            ink = "k" if 0.3 * r + 0.59 * g + 0.11 * b > 0.5 else "w"
            ax.text(ix, iy, "crash" if not math.isfinite(v) else f"{v:.3g}", ha="center", va="center", color=ink, fontsize=8)
    for (label, cx, cy), marker in zip(marks, MARKERS, strict=False):
        ax.plot(cx, cy, marker, ms=16, mfc="none", mec="#d62728", mew=2.0, label=label)
    if marks:
        ax.legend(loc="upper left", bbox_to_anchor=(0.0, -0.12), ncol=3, fontsize=8, frameon=False)
    fig.colorbar(im, ax=ax, label=metric)
    ax.set_title(title)
    fig.savefig(path, dpi=110)


def plot_oat(spec: SweepSpec, table: list[dict[str, Any]], out: Path) -> Path | None:
    """The paper's ablation figure: each metric against each parameter's values, one line per
    controller (mean over seeds; a crashed run is marked with an x at the top)."""
    from matplotlib.figure import Figure  # noqa: PLC0415 - matplotlib loads only when this runs

    params = list(spec.parameters)
    metrics = list(spec.metrics)
    if not params or not metrics:
        return None
    fig = Figure(figsize=(max(6.4, 3.2 * len(params)), 2.6 * len(metrics)), layout="constrained")
    axes = fig.subplots(len(metrics), len(params), squeeze=False)
    for j, p in enumerate(params):
        rows = [r for r in table if r.get(p) is not None and all(r.get(q) is None for q in params if q != p)]
        xs = sorted({r[p] for r in rows})
        for i, mname in enumerate(metrics):
            ax = axes[i][j]
            for ctrl in spec.controllers:
                ys, xc = [], []
                for x in xs:
                    cell = [r for r in rows if r["controller"] == ctrl and r[p] == x]
                    v = _aggregate([r.get(mname) for r in cell], [r["crash"] for r in cell], mname)
                    ys.append(v)
                    if any(r["crash"] for r in cell):
                        xc.append(x)
                finite = [y for y in ys if math.isfinite(y)]
                if len(xs) > 1 and len(finite) == len(ys) and max(finite) - min(finite) < 1e-12:
                    # bit-identical at every value: the controller does not use this parameter
                    # (DA has no alpha); a flat line would read as "robust"
                    ax.plot([], [], " ", label=f"{ctrl}: not used")
                    continue
                (line,) = ax.plot(xs, ys, "o-", label=ctrl)
                top = np.nanmax([y for y in ys if math.isfinite(y)] or [0.0])
                ax.plot(xc, [top] * len(xc), "x", color=line.get_color(), ms=9)
            ax.set_ylim(0, 1.12 * ax.get_ylim()[1])  # from zero: a 2 % wiggle must not look like a cliff
            ax.set_xlabel(p + (" (x base)" if spec.parameters[p].relative else ""))
            if j == 0:
                ax.set_ylabel(mname)
            ax.grid(alpha=0.3)
            if i == 0:
                ax.legend(fontsize=7)
    # one or two columns are too narrow for the title on one line
    sep = "\n" if len(params) < 3 else " "
    fig.suptitle(f"{spec.name}: one parameter at a time{sep}(mean over seeds {spec.seed_list}; x = a crash)")
    path = out / "ablation.png"
    fig.savefig(path, dpi=100)
    return path
